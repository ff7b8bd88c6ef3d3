// Focal stack rendering of virtual content (paper section 5.1): given a scene, an eye and the
// focus distances of the captured focal stack, the rendered focal stack J_r (premultiplied
// colour and alpha per focal image) whose defocus matches what the rig camera would capture.
//
// Methods (scene::FocalStackSettings):
// - five / stereo: views (the camera centre, plus the aperture rim's four diagonal points or the
//   other eye's centre) fill a multi-plane image; edge dilation; each plane blurred with its
//   circle of confusion per focal image and composited back to front ("spans" sums each disk
//   row by row from the plane's row prefix sums, O(r) a pixel; "sorted", the paper's, reuses
//   the smaller kernels' sums; "naive" blurs every plane for every focal image on its own).
// - ddc: the centre view, every pixel gathered with a disk of its own CoC (the fast fallback).
// - accum: the ground truth, an accumulation buffer over a grid of views across the aperture,
//   each with its projection sheared so that the focus plane stays fixed.
//
// All passes are Vulkan compute (shaders/mpi_*.comp, coc_filter*.comp, ddc.comp,
// accumulate.comp), scheduled through the frame graph, with GPU times from timestamp queries.
#pragma once

#include <memory>
#include <span>
#include <vector>

#include <glm/vec2.hpp>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/gpu/pipeline.h"
#include "engine/gpu/resources.h"
#include "engine/image/image.h"
#include "engine/optics/lens.h"
#include "engine/render/renderer.h"
#include "engine/scene/components.h"

namespace mrfs::render {

// GPU milliseconds per stage (timestamp queries), summed over the stage's dispatches.
struct FocalStackTimings {
  int views = 0;         // rasterized views
  double views_ms = 0;   // rasterizing them (accum: plus accumulating)
  double mpi_ms = 0;     // writing the primary view and warping the secondary views into the MPI
  double dilate_ms = 0;  // edge dilation
  double filter_ms = 0;  // tile occupancy + CoC filtering and compositing (ddc: its gather)
  double stack_ms() const { return mpi_ms + dilate_ms + filter_ms; }
};

struct RenderedFocalStack {
  image::FocalStack stack;  // RGBA premultiplied, linear light, one image per focus distance
  // MPI methods: per focal image, the alpha-weighted diopters of the virtual content composited
  // there, premultiplied like the colour (divide by alpha for the depth); empty for ddc/accum.
  std::vector<image::Image> depth_D;
  FocalStackTimings gpu;
  std::vector<image::Image> mpi;  // the planes after dilation, far to near (if asked for)
  // With mpi: per plane, 16x16 tile by tile in rows, 1 where the passes marked colour.
  std::vector<uint32_t> occupancy;
};

// One view for the MPI methods, given as host images: for tests and tools that bring their own.
struct HostView {
  image::Image color;     // RGBA premultiplied
  image::Image depth;     // metres, +inf where empty
  glm::vec2 offset_m{0};  // camera-space position relative to the primary view
};

// Everything about the camera and the stack that the passes need.
struct FocalStackSetup {
  int width_px = 1024;
  int height_px = 602;
  optics::LensModel lens;       // aperture, field of view, height_px = height_px
  std::vector<double> focus_D;  // one per focal image
  scene::FocalStackSettings settings;
  bool keep_mpi = false;  // download the dilated MPI into RenderedFocalStack::mpi
  // The MPI methods' alpha-weighted diopters (RenderedFocalStack::depth_D), which mixing
  // needs in every mode but `over`; without them the filter writes only the colour.
  bool keep_depth = true;
  // The real world's depth in diopters (1 channel, width x height; 0 = far), for the mixing:
  // MPI methods composite no plane at a pixel where the real surface is nearer than the plane
  // by more than half a plane spacing. Empty: nothing real occludes.
  image::Image real_depth_D;
};

// A real depth map must be one channel of width x height with finite depths >= 0 D (0 = far);
// the message names the first pixel that is not.
core::Status check_real_depth(const image::Image& depth_D, int width_px, int height_px);

// The margin of the occlusion test: half the MPI plane spacing, so that a virtual surface on
// a real one (in the same plane) is not hidden by it.
double occlusion_tolerance_D(const scene::FocalStackSettings& settings);

// The setup for an eye of the scene: its RigCamera's lens and resolution (or width/height when
// given), the scene's FocalStackSettings (or the defaults), and the focus distances.
core::Result<FocalStackSetup> focal_stack_setup(scene::Scene& scene, scene::Eye eye,
                                                std::span<const double> focus_D, int width_px = 0,
                                                int height_px = 0);

// Checks a setup against the rules below; the message names the offending value.
// - focus distances inside the MPI range [mpi_far_D, mpi_near_D], at least one;
// - aperture > 0 (a pinhole has no focal stack), resolution >= 1;
// - settings in range (planes >= 2, near > far >= 0, odd dilation size, grid >= 1);
// - a real depth map, if given, of the stack's size with finite depths >= 0 D, and only with
//   an MPI method (five or stereo).
core::Status validate(const FocalStackSetup& setup);

// Whether the scene has any visible VirtualContent with a Mesh (else there is nothing to render).
bool has_visible_content(scene::Scene& scene);

// Diopters of MPI plane i (0 = far) and the CoC radius in pixels of a plane for a focal image.
double mpi_plane_D(const scene::FocalStackSettings& s, int plane);
double coc_radius_px(const optics::LensModel& lens, double focus_D, double object_D);

// Camera-space points of a grid x grid raster over the aperture's bounding square that lie in
// the aperture (cell centres); one point, the centre, for grid 1.
std::vector<glm::vec2> aperture_grid(double aperture_m, int grid);

// Disk kernels (shaders/mpi_common.glsl): a disk of radius r covers disk_area_px(r) =
// max(1, pi r^2) pixels: whole rings of equally distant taps while they fit, then the ring that
// straddles the area with the fraction left, spread evenly over the ring. Rotationally
// symmetric, and the blur grows continuously with r.
float disk_area_px(float radius_px);

// The taps of disks of up to max_radius_px (with a margin of whole rings), ordered by distance
// (then row, column): (dx, dy, distance, index one past the last tap of the same distance).
// The same list drives the MPI filter and DDC.
std::vector<glm::vec4> disk_taps(double max_radius_px);

class FocalStackRenderer {
 public:
  static core::Result<std::unique_ptr<FocalStackRenderer>> create(gpu::Context& ctx,
                                                                  Renderer& renderer);
  ~FocalStackRenderer();

  // The call the pipeline and the editor share: the eye's RigCamera sets the lens, the scene's
  // FocalStackSettings (or the defaults) the method; width/height override the camera's.
  core::Result<RenderedFocalStack> render(scene::Scene& scene, scene::AssetCache& assets,
                                          scene::Eye eye, std::span<const double> focus_D,
                                          int width_px = 0, int height_px = 0,
                                          bool keep_mpi = false);

  // The same with an explicit setup (settings from the caller, not the scene).
  core::Result<RenderedFocalStack> render(scene::Scene& scene, scene::AssetCache& assets,
                                          scene::Eye eye, const FocalStackSetup& setup);

  // The MPI path (five/stereo) on given views; views[0] is the primary.
  core::Result<RenderedFocalStack> render_views(std::span<const HostView> views,
                                                const FocalStackSetup& setup);
  // DDC of one given view.
  core::Result<RenderedFocalStack> render_ddc(const HostView& view, const FocalStackSetup& setup);

 private:
  struct ViewImages {
    const gpu::Image2D* color;
    const gpu::Image2D* depth;
  };
  struct Frame;  // atlases and buffers for one resolution / plane count / focal image count

  FocalStackRenderer(gpu::Context& ctx, Renderer& renderer);
  core::Status init();
  core::Result<Frame*> frame_for(const FocalStackSetup& setup);
  core::Result<ViewImages> upload_view(size_t slot, const HostView& view, Frame& f);

  // Stages; each records its passes into a frame graph and submits them.
  core::Status begin_mpi(Frame& f, ViewImages primary, FocalStackTimings& t);
  core::Status warp_into_mpi(Frame& f, ViewImages secondary, glm::vec2 offset_m,
                             FocalStackTimings& t);
  core::Status dilate_and_filter(Frame& f, FocalStackTimings& t);
  core::Status ddc(Frame& f, ViewImages view, FocalStackTimings& t);
  // Downloads the focal images from `atlas` (the focal atlas, or the ground truth's
  // accumulation).
  core::Result<RenderedFocalStack> finish(Frame& f, const gpu::Image2D& atlas,
                                          FocalStackTimings t);

  core::Result<RenderedFocalStack> render_mpi(scene::Scene& scene, scene::AssetCache& assets,
                                              const ViewCamera& camera,
                                              std::span<const glm::vec2> secondary_offsets,
                                              Frame& f);
  core::Result<RenderedFocalStack> render_accum(scene::Scene& scene, scene::AssetCache& assets,
                                                const ViewCamera& camera, Frame& f);
  VkDescriptorSet view_set(gpu::ComputePipeline& pipeline, ViewImages view, Frame& f);

  gpu::Context& ctx_;
  Renderer& renderer_;
  gpu::ComputePipeline primary_, warp_, dilate_, tile_reach_, clear_tiles_, filter_,
      row_prefix_, spans_filter_, ddc_, accumulate_;
  // The filters without the depth (FocalStackSetup::keep_depth false), on the same sets.
  gpu::ComputePipeline filter_without_depth_, spans_filter_without_depth_;
  gpu::TimestampQueries timestamps_;
  std::unique_ptr<Frame> frame_;
  gpu::Image2D host_color_[8], host_depth_[8];  // render_views / render_ddc inputs
};

}  // namespace mrfs::render
