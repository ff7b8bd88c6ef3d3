// The first render path: rasterizes a scene's virtual content for a rig camera into colour
// (premultiplied RGBA), alpha and linear depth, with phantom occluders writing depth only, and
// optionally composites the result over a captured background frame (compute pass). Passes are
// scheduled through the frame graph; their GPU times come from timestamp queries.
#pragma once

#include <map>
#include <memory>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/gpu/frame_graph.h"
#include "engine/gpu/pipeline.h"
#include "engine/gpu/resources.h"
#include "engine/image/image.h"
#include "engine/render/view.h"
#include "engine/scene/assets.h"
#include "engine/scene/scene.h"

namespace mrfs::render {

struct RenderedView {
  image::Image color;      // premultiplied RGBA, linear light; alpha 0 where nothing virtual
  image::Image depth;      // 1 channel, metres to the nearest surface drawn (blended ones too);
                           // +inf where nothing was drawn
  image::Image composite;  // RGBA over the background (alpha 1); empty without a background
  double raster_gpu_ms = 0;
  double composite_gpu_ms = 0;
};

struct Light {
  glm::vec3 direction_world{-0.35f, -1.0f, -0.55f};  // the direction the light travels
  float ambient = 0.35f;
};

// The raster targets of the last rasterize() call, on the GPU in VK_IMAGE_LAYOUT_GENERAL so that
// compute passes read them as storage images. Valid until the next rasterize() at that size.
struct RasterTargets {
  const gpu::Image2D* color;         // RGBA32F premultiplied
  const gpu::Image2D* linear_depth;  // RG32F: r in metres, +inf where nothing was drawn
  double gpu_ms = 0;
};

// Which entity drew each pixel of the last raster pass: `ids` holds 0 where nothing was drawn,
// else k for entities[k - 1] (phantoms included: they hide what is behind them). For picking.
struct EntityIds {
  image::Image ids;  // 1 channel, at the view's size
  std::vector<core::Entity> entities;
  core::Entity at(int x, int y) const;  // null outside the image or where nothing was drawn
};

// What a raster pass draws.
enum class Draws {
  all,          // virtual content, with phantom occluders hiding what is behind them
  virtual_only, // virtual content alone (the focal stack: real depth occludes in the mixing)
  phantoms,     // phantom occluders alone, into depth (the real depth of the phantom source)
};

class Renderer {
 public:
  static core::Result<std::unique_ptr<Renderer>> create(gpu::Context& ctx);
  ~Renderer();

  // Renders the view; `background` (any size, linear RGB(A)) is fitted to the view by
  // cover-cropping, then composited under the render.
  core::Result<RenderedView> render(scene::Scene& scene, scene::AssetCache& assets,
                                    const ViewCamera& camera, const image::Image* background,
                                    Draws draws = Draws::all);

  // Rasterizes the view and leaves the result on the GPU (for passes that consume it there).
  core::Result<RasterTargets> rasterize(scene::Scene& scene, scene::AssetCache& assets,
                                        const ViewCamera& camera, Draws draws = Draws::all);

  // The entity ids of the last rasterize() or render() at this size.
  core::Result<EntityIds> entity_ids(int width, int height);
  // The colour (premultiplied RGBA) of the last rasterize() or render() at this size: for
  // callers that need nothing else read back (each read of a target costs a transfer).
  core::Result<image::Image> raster_color(int width, int height);

  Light light;

 private:
  struct GpuPrimitive {
    gpu::Buffer vertices;
    gpu::Buffer indices;
    uint32_t index_count = 0;
    scene::Topology topology = scene::Topology::triangles;
  };
  struct GpuTexture {
    gpu::Image2D image;
    VkDescriptorSet set = VK_NULL_HANDLE;
  };
  enum class DrawKind { phantom, opaque, blend };
  struct Draw {
    const GpuPrimitive* primitive;
    const GpuTexture* texture;
    glm::mat4 model_view;
    glm::vec4 base_color;
    float alpha_cutoff;
    scene::AlphaMode alpha_mode;
    bool double_sided;
    DrawKind kind;
    float view_depth;  // for sorting blended draws back to front
    core::Entity entity;
  };
  struct Targets {
    gpu::Image2D color, linear_depth, entity_id, depth, background, composite;
    std::vector<core::Entity> drawn;  // by the last raster pass: entity_id k is drawn[k - 1]
    VkDescriptorSet composite_set = VK_NULL_HANDLE;
  };

  explicit Renderer(gpu::Context& ctx) : ctx_(ctx) {}
  core::Status init();
  core::Result<VkPipeline> create_raster_pipeline(scene::Topology topology, DrawKind kind);
  core::Result<const GpuPrimitive*> upload_primitive(const scene::Primitive& p);
  // Uploads once per texture (keyed by its address, stable in the asset cache).
  core::Result<const GpuTexture*> upload_texture(const scene::Texture& t);
  // Frees the GPU copies of another asset cache's data (see AssetCache::id).
  core::Status use_asset_cache(const scene::AssetCache& assets);
  core::Result<std::vector<Draw>> collect_draws(scene::Scene& scene, scene::AssetCache& assets,
                                                const ViewCamera& camera, Draws which);
  core::Result<Targets*> targets_for(int width, int height);
  // The targets of an earlier raster pass at this size, to read back from.
  core::Result<const Targets*> rasterized_targets(int width, int height) const;
  void record_raster(VkCommandBuffer cmd, Targets& t, const ViewCamera& camera,
                     const std::vector<Draw>& draws);

  gpu::Context& ctx_;
  VkSampler sampler_ = VK_NULL_HANDLE;
  gpu::DescriptorAllocator frame_descriptors_;
  gpu::DescriptorAllocator texture_descriptors_;
  VkDescriptorSet frame_set_ = VK_NULL_HANDLE;
  gpu::Buffer frame_uniforms_;
  VkPipelineLayout raster_layout_ = VK_NULL_HANDLE;
  std::map<std::pair<scene::Topology, DrawKind>, VkPipeline> raster_pipelines_;
  gpu::ComputePipeline composite_;
  gpu::TimestampQueries timestamps_;
  uint64_t asset_cache_id_ = 0;  // whose data primitives_ and textures_ hold copies of
  std::map<const void*, GpuPrimitive> primitives_;
  std::map<const void*, GpuTexture> textures_;
  // Untextured materials sample this 1x1 white texture.
  const scene::Texture white_texture_{1, 1, {255, 255, 255, 255}};
  const GpuTexture* white_ = nullptr;
  std::map<std::pair<int, int>, Targets> targets_;
};

}  // namespace mrfs::render
