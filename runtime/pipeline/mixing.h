// The mixing stage of the product path (paper section 5.2): which real depth and mix mode a
// scene asks for, the real depth map of an eye from that source, and the MR focal stack made
// from a captured stack and the scene's virtual content.
#pragma once

#include <optional>
#include <span>
#include <string>

#include "engine/core/result.h"
#include "engine/image/image.h"
#include "engine/render/depth_from_focus.h"
#include "engine/render/focal_stack.h"
#include "engine/render/mixer.h"
#include "engine/render/renderer.h"
#include "engine/scene/assets.h"
#include "engine/scene/scene.h"

namespace mrfs::pipeline {

// The scene's RealDepth component; without one, `paper` mixing with phantom depth if the scene
// has enabled PhantomOccluder geometry, else plain `over`.
scene::RealDepth scene_mix_settings(scene::Scene& scene);
const char* real_depth_source_name(scene::RealDepthSource source);

// Depth in metres (+inf, 0 or NaN where unknown) as diopters (0 = far), one channel.
image::Image diopters_of(const image::Image& depth_m);

// A depth map cover-fitted to width x height like image::resize_cover, but by nearest samples:
// depths are not blended across an object's edge (and +inf stays +inf).
image::Image fit_depth(const image::Image& depth, int width, int height);

// The GPU passes the mixing stage drives.
struct MixPasses {
  render::Renderer* raster = nullptr;
  render::FocalStackRenderer* focal = nullptr;
  render::Mixer* mixer = nullptr;
  render::DepthFromFocus* depth_from_focus = nullptr;
};

struct RealDepthMap {
  image::Image depth_D;  // 1 channel, diopters, 0 = far (nothing real known nearer)
  std::optional<render::DepthFromFocusResult> focus;  // the estimate, for the focus source
  double gpu_ms = 0;
};

// The real depth of `eye` at width x height from `settings.source`:
// - phantom: the scene's PhantomOccluder geometry rasterized from the eye's RigCamera;
// - capture: capture_depth_m (metres, +inf or 0 where unknown), which the capture must have;
// - focus: depth from focus of `captured` (its own focus distances, fitted to the size).
// A source the scene cannot supply is an error that names it.
core::Result<RealDepthMap> real_depth_map(const MixPasses& passes, scene::Scene& scene,
                                          scene::AssetCache& assets, scene::Eye eye,
                                          const scene::RealDepth& settings,
                                          const image::FocalStack& captured,
                                          const image::Image* capture_depth_m, int width,
                                          int height);

struct MrStack {
  image::FocalStack stack;     // J_mr, linear RGB at the asked focus distances
  image::FocalStack rendered;  // J_r, RGBA premultiplied (occluded by the real depth)
  scene::RealDepth settings;
  RealDepthMap real;        // empty depth for `over`
  double render_gpu_ms = 0;  // the rendered focal stack: views + MPI + filter
  double mix_gpu_ms = 0;
};

// J_mr of `eye`: `captured` (its own focus distances) interpolated to focus_D, the virtual
// content rendered there with the real depth occluding it, and the two mixed by the mode.
// `known_real`: the eye's real depth map at this size from an earlier call, used instead of
// making it again (the same capture gives the same map at every set of focus distances).
core::Result<MrStack> mix_mr_stack(const MixPasses& passes, scene::Scene& scene,
                                   scene::AssetCache& assets, scene::Eye eye,
                                   const image::FocalStack& captured,
                                   std::span<const double> focus_D, int width, int height,
                                   const image::Image* capture_depth_m = nullptr,
                                   const RealDepthMap* known_real = nullptr);

}  // namespace mrfs::pipeline
