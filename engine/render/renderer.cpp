#include "engine/render/renderer.h"

#include <algorithm>
#include <limits>

#include "shaders/composite_comp.h"
#include "shaders/raster_frag.h"
#include "shaders/raster_vert.h"

namespace mrfs::render {
using core::make_error;
using gpu::check;

namespace {
constexpr VkFormat color_format = VK_FORMAT_R32G32B32A32_SFLOAT;
// The depth in r; RG32F rather than R32F because the focal-stack passes read it per pixel, and
// lavapipe loads a 32-bit texel with a vector gather (slow on some CPUs), a 64-bit one lane by
// lane (the MPI warps took a third less time).
constexpr VkFormat linear_depth_format = VK_FORMAT_R32G32_SFLOAT;
// Ids as floats: exact up to 2^24 draws a view, and read back like every other target.
constexpr VkFormat entity_id_format = VK_FORMAT_R32_SFLOAT;
constexpr VkFormat depth_format = VK_FORMAT_D32_SFLOAT;

struct FrameUniforms {
  glm::mat4 projection;
  glm::vec4 light_dir_view;
};

struct DrawConstants {
  glm::mat4 model_view;
  glm::vec4 base_color;
  glm::vec4 params;  // alpha cutoff, unlit, alpha mode (0 opaque, 1 mask, 2 blend), entity id
};

VkPrimitiveTopology vk_topology(scene::Topology t) {
  switch (t) {
    case scene::Topology::points:
      return VK_PRIMITIVE_TOPOLOGY_POINT_LIST;
    case scene::Topology::lines:
      return VK_PRIMITIVE_TOPOLOGY_LINE_LIST;
    case scene::Topology::triangles:
      return VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
  }
  return VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
}

}  // namespace

core::Result<std::unique_ptr<Renderer>> Renderer::create(gpu::Context& ctx) {
  std::unique_ptr<Renderer> r(new Renderer(ctx));
  if (auto s = r->init(); !s) return s.error();
  return r;
}

Renderer::~Renderer() {
  VkDevice d = ctx_.device();
  vkDeviceWaitIdle(d);
  for (auto& [key, p] : raster_pipelines_) vkDestroyPipeline(d, p, nullptr);
  if (raster_layout_) vkDestroyPipelineLayout(d, raster_layout_, nullptr);
  if (sampler_) vkDestroySampler(d, sampler_, nullptr);
}

core::Status Renderer::init() {
  VkSamplerCreateInfo sampler{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
  sampler.magFilter = sampler.minFilter = VK_FILTER_LINEAR;
  sampler.addressModeU = sampler.addressModeV = sampler.addressModeW =
      VK_SAMPLER_ADDRESS_MODE_REPEAT;
  sampler.maxLod = 0.0f;
  if (auto s =
          check(vkCreateSampler(ctx_.device(), &sampler, nullptr, &sampler_), "vkCreateSampler");
      !s)
    return s;

  const gpu::DescriptorBinding frame_binding{
      VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT};
  const gpu::DescriptorBinding texture_binding{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                                               VK_SHADER_STAGE_FRAGMENT_BIT};
  auto frame = gpu::DescriptorAllocator::create(ctx_, {&frame_binding, 1}, 1);
  if (!frame) return frame.error();
  frame_descriptors_ = std::move(frame.value());
  auto textures = gpu::DescriptorAllocator::create(ctx_, {&texture_binding, 1}, 512);
  if (!textures) return textures.error();
  texture_descriptors_ = std::move(textures.value());

  auto uniforms =
      gpu::Buffer::create(ctx_, sizeof(FrameUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT);
  if (!uniforms) return uniforms.error();
  frame_uniforms_ = std::move(uniforms.value());
  auto set = frame_descriptors_.allocate();
  if (!set) return set.error();
  frame_set_ = set.value();
  gpu::DescriptorWriter()
      .buffer(0, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, frame_uniforms_.handle())
      .update(ctx_, frame_set_);

  VkDescriptorSetLayout set_layouts[2] = {frame_descriptors_.layout(),
                                          texture_descriptors_.layout()};
  VkPushConstantRange push{VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                           sizeof(DrawConstants)};
  VkPipelineLayoutCreateInfo layout{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layout.setLayoutCount = 2;
  layout.pSetLayouts = set_layouts;
  layout.pushConstantRangeCount = 1;
  layout.pPushConstantRanges = &push;
  if (auto s = check(vkCreatePipelineLayout(ctx_.device(), &layout, nullptr, &raster_layout_),
                     "vkCreatePipelineLayout");
      !s)
    return s;
  for (auto topology :
       {scene::Topology::points, scene::Topology::lines, scene::Topology::triangles})
    for (auto kind : {DrawKind::phantom, DrawKind::opaque, DrawKind::blend}) {
      auto p = create_raster_pipeline(topology, kind);
      if (!p) return p.error();
      raster_pipelines_[{topology, kind}] = p.value();
    }

  const gpu::DescriptorBinding composite_bindings[3] = {
      {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_SHADER_STAGE_COMPUTE_BIT},
      {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_SHADER_STAGE_COMPUTE_BIT},
      {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_SHADER_STAGE_COMPUTE_BIT}};
  auto composite =
      gpu::ComputePipeline::create(ctx_, shaders::composite_comp, composite_bindings, 0, 64);
  if (!composite) return composite.error();
  composite_ = std::move(composite.value());
  auto timestamps = gpu::TimestampQueries::create(ctx_, 2);
  if (!timestamps) return timestamps.error();
  timestamps_ = std::move(timestamps.value());

  auto w = upload_texture(white_texture_);
  if (!w) return w.error();
  white_ = w.value();
  return core::ok_status();
}

core::Result<VkPipeline> Renderer::create_raster_pipeline(scene::Topology topology, DrawKind kind) {
  auto vert = gpu::create_shader_module(ctx_, shaders::raster_vert);
  if (!vert) return vert.error();
  auto frag = gpu::create_shader_module(ctx_, shaders::raster_frag);
  if (!frag) {
    vkDestroyShaderModule(ctx_.device(), vert.value(), nullptr);
    return frag.error();
  }
  VkPipelineShaderStageCreateInfo stages[2] = {
      {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO},
      {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO}};
  stages[0].stage = VK_SHADER_STAGE_VERTEX_BIT;
  stages[0].module = vert.value();
  stages[0].pName = "main";
  stages[1].stage = VK_SHADER_STAGE_FRAGMENT_BIT;
  stages[1].module = frag.value();
  stages[1].pName = "main";

  VkVertexInputBindingDescription binding{0, sizeof(scene::Vertex), VK_VERTEX_INPUT_RATE_VERTEX};
  VkVertexInputAttributeDescription attributes[4] = {
      {0, 0, VK_FORMAT_R32G32B32_SFLOAT, offsetof(scene::Vertex, position)},
      {1, 0, VK_FORMAT_R32G32B32_SFLOAT, offsetof(scene::Vertex, normal)},
      {2, 0, VK_FORMAT_R32G32_SFLOAT, offsetof(scene::Vertex, uv)},
      {3, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(scene::Vertex, color)}};
  VkPipelineVertexInputStateCreateInfo vertex_input{
      VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
  vertex_input.vertexBindingDescriptionCount = 1;
  vertex_input.pVertexBindingDescriptions = &binding;
  vertex_input.vertexAttributeDescriptionCount = 4;
  vertex_input.pVertexAttributeDescriptions = attributes;
  VkPipelineInputAssemblyStateCreateInfo assembly{
      VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
  assembly.topology = vk_topology(topology);
  VkPipelineViewportStateCreateInfo viewport{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
  viewport.viewportCount = viewport.scissorCount = 1;
  VkPipelineRasterizationStateCreateInfo raster{
      VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
  raster.polygonMode = VK_POLYGON_MODE_FILL;
  raster.frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE;
  raster.lineWidth = 1.0f;
  VkPipelineMultisampleStateCreateInfo multisample{
      VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
  multisample.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
  VkPipelineDepthStencilStateCreateInfo depth{
      VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
  depth.depthTestEnable = VK_TRUE;
  depth.depthWriteEnable = kind == DrawKind::blend ? VK_FALSE : VK_TRUE;
  depth.depthCompareOp = VK_COMPARE_OP_LESS;

  const VkColorComponentFlags all = VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT |
                                    VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
  VkPipelineColorBlendAttachmentState blend[3] = {};
  // Colour: phantoms write none; blended surfaces composite premultiplied "over".
  blend[0].colorWriteMask = kind == DrawKind::phantom ? 0 : all;
  if (kind == DrawKind::blend) {
    blend[0].blendEnable = VK_TRUE;
    blend[0].srcColorBlendFactor = blend[0].srcAlphaBlendFactor = VK_BLEND_FACTOR_ONE;
    blend[0].dstColorBlendFactor = blend[0].dstAlphaBlendFactor =
        VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA;
    blend[0].colorBlendOp = blend[0].alphaBlendOp = VK_BLEND_OP_ADD;
  }
  // Linear depth follows the depth buffer; blended surfaces (which leave the depth buffer alone)
  // keep the nearest surface with a MIN blend, so every pixel with colour has a depth.
  blend[1].colorWriteMask = VK_COLOR_COMPONENT_R_BIT;
  if (kind == DrawKind::blend) {
    blend[1].blendEnable = VK_TRUE;
    blend[1].srcColorBlendFactor = blend[1].dstColorBlendFactor = VK_BLEND_FACTOR_ONE;
    blend[1].colorBlendOp = VK_BLEND_OP_MIN;
    blend[1].srcAlphaBlendFactor = blend[1].dstAlphaBlendFactor = VK_BLEND_FACTOR_ONE;
    blend[1].alphaBlendOp = VK_BLEND_OP_MIN;
  }
  // The entity id of the surface that passed the depth test last: the nearest opaque one, or a
  // blended one in front of it (drawn far to near).
  blend[2].colorWriteMask = VK_COLOR_COMPONENT_R_BIT;
  VkPipelineColorBlendStateCreateInfo color_blend{
      VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
  color_blend.attachmentCount = 3;
  color_blend.pAttachments = blend;
  const VkDynamicState dynamic_states[3] = {VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR,
                                            VK_DYNAMIC_STATE_CULL_MODE};
  VkPipelineDynamicStateCreateInfo dynamic{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
  dynamic.dynamicStateCount = 3;
  dynamic.pDynamicStates = dynamic_states;
  const VkFormat color_formats[3] = {color_format, linear_depth_format, entity_id_format};
  VkPipelineRenderingCreateInfo rendering{VK_STRUCTURE_TYPE_PIPELINE_RENDERING_CREATE_INFO};
  rendering.colorAttachmentCount = 3;
  rendering.pColorAttachmentFormats = color_formats;
  rendering.depthAttachmentFormat = depth_format;

  VkGraphicsPipelineCreateInfo info{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
  info.pNext = &rendering;
  info.stageCount = 2;
  info.pStages = stages;
  info.pVertexInputState = &vertex_input;
  info.pInputAssemblyState = &assembly;
  info.pViewportState = &viewport;
  info.pRasterizationState = &raster;
  info.pMultisampleState = &multisample;
  info.pDepthStencilState = &depth;
  info.pColorBlendState = &color_blend;
  info.pDynamicState = &dynamic;
  info.layout = raster_layout_;
  VkPipeline pipeline = VK_NULL_HANDLE;
  auto status =
      check(vkCreateGraphicsPipelines(ctx_.device(), VK_NULL_HANDLE, 1, &info, nullptr, &pipeline),
            "vkCreateGraphicsPipelines");
  vkDestroyShaderModule(ctx_.device(), vert.value(), nullptr);
  vkDestroyShaderModule(ctx_.device(), frag.value(), nullptr);
  if (!status) return status.error();
  return pipeline;
}

core::Result<const Renderer::GpuPrimitive*> Renderer::upload_primitive(const scene::Primitive& p) {
  auto it = primitives_.find(&p);
  if (it != primitives_.end()) return &it->second;
  GpuPrimitive g;
  g.topology = p.topology;
  g.index_count = uint32_t(p.indices.size());
  if (p.vertices.empty() || p.indices.empty()) return &primitives_[&p];  // nothing to draw
  auto vb = gpu::Buffer::create(ctx_, p.vertices.size() * sizeof(scene::Vertex),
                                VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
  if (!vb) return vb.error();
  vb.value().write(p.vertices.data(), p.vertices.size() * sizeof(scene::Vertex));
  auto ib = gpu::Buffer::create(ctx_, p.indices.size() * sizeof(uint32_t),
                                VK_BUFFER_USAGE_INDEX_BUFFER_BIT);
  if (!ib) return ib.error();
  ib.value().write(p.indices.data(), p.indices.size() * sizeof(uint32_t));
  g.vertices = std::move(vb.value());
  g.indices = std::move(ib.value());
  return &(primitives_[&p] = std::move(g));
}

core::Result<const Renderer::GpuTexture*> Renderer::upload_texture(const scene::Texture& t) {
  auto it = textures_.find(&t);
  if (it != textures_.end()) return &it->second;
  GpuTexture g;
  auto img =
      gpu::Image2D::create(ctx_, uint32_t(t.width), uint32_t(t.height), VK_FORMAT_R8G8B8A8_SRGB,
                           VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT);
  if (!img) return img.error();
  g.image = std::move(img.value());
  if (auto s = gpu::upload_bytes(ctx_, g.image, t.rgba, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
      !s)
    return s.error();
  auto set = texture_descriptors_.allocate();
  if (!set) return set.error();
  g.set = set.value();
  gpu::DescriptorWriter()
      .image(0, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, g.image.view(),
             VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, sampler_)
      .update(ctx_, g.set);
  return &(textures_[&t] = std::move(g));
}

core::Status Renderer::use_asset_cache(const scene::AssetCache& assets) {
  if (assets.id() == asset_cache_id_) return core::ok_status();
  // Every submit has been waited for, so nothing in flight uses these.
  asset_cache_id_ = assets.id();
  primitives_.clear();
  textures_.clear();
  texture_descriptors_.reset();
  auto w = upload_texture(white_texture_);
  if (!w) return w.error();
  white_ = w.value();
  return core::ok_status();
}

core::Result<std::vector<Renderer::Draw>> Renderer::collect_draws(scene::Scene& scene,
                                                                  scene::AssetCache& assets,
                                                                  const ViewCamera& camera,
                                                                  Draws which) {
  if (auto s = use_asset_cache(assets); !s) return s.error();
  std::vector<Draw> draws;
  std::optional<core::Error> failure;
  scene.registry.view<scene::Mesh>().each([&](core::Entity e, scene::Mesh& mesh) {
    if (failure) return;
    const auto* phantom = scene.registry.try_get<scene::PhantomOccluder>(e);
    const auto* content = scene.registry.try_get<scene::VirtualContent>(e);
    const bool is_phantom = phantom && phantom->enabled;
    const bool is_content = !is_phantom && content && content->visible;
    if (!(is_phantom && which != Draws::virtual_only) && !(is_content && which != Draws::phantoms))
      return;
    auto resolved = assets.resolve(scene, mesh);
    if (!resolved) {
      failure = resolved.error();
      return;
    }
    const glm::mat4 model_view = camera.view * scene::world_matrix(scene.registry, e);
    const auto* override_material = scene.registry.try_get<scene::Material>(e);
    for (const scene::Primitive& p : resolved.value().mesh->primitives) {
      auto gp = upload_primitive(p);
      if (!gp) {
        failure = gp.error();
        return;
      }
      if (gp.value()->index_count == 0) continue;
      scene::MaterialData m = p.material;
      const GpuTexture* texture = white_;
      if (override_material) {
        m.base_color = override_material->base_color;
        m.alpha_mode = override_material->alpha_mode;
        m.alpha_cutoff = override_material->alpha_cutoff;
        if (!override_material->base_color_texture.empty()) {
          auto file = assets.texture(scene.resolve(override_material->base_color_texture));
          auto t =
              file ? upload_texture(*file.value()) : core::Result<const GpuTexture*>(file.error());
          if (!t) {
            failure = core::make_error("Material.base_color_texture: " + t.error().message);
            return;
          }
          texture = t.value();
          m.texture = -1;
        }
      }
      if (m.texture >= 0) {
        const auto& textures = *resolved.value().textures;
        auto t = upload_texture(textures[size_t(m.texture)]);
        if (!t) {
          failure = t.error();
          return;
        }
        texture = t.value();
      }
      DrawKind kind = is_phantom ? DrawKind::phantom
                                 : (m.alpha_mode == scene::AlphaMode::blend ? DrawKind::blend
                                                                            : DrawKind::opaque);
      draws.push_back({gp.value(), texture, model_view, m.base_color, m.alpha_cutoff, m.alpha_mode,
                       m.double_sided, kind, -model_view[3].z, e});
    }
  });
  if (failure) return *failure;
  // Phantoms first so virtual content behind them fails the depth test; blended surfaces
  // last, far to near.
  std::stable_sort(draws.begin(), draws.end(), [](const Draw& a, const Draw& b) {
    if (a.kind != b.kind) return int(a.kind) < int(b.kind);
    return a.kind == DrawKind::blend && a.view_depth > b.view_depth;
  });
  return draws;
}

core::Result<Renderer::Targets*> Renderer::targets_for(int width, int height) {
  auto key = std::make_pair(width, height);
  auto it = targets_.find(key);
  if (it != targets_.end()) return &it->second;
  Targets t;
  const auto w = uint32_t(width), h = uint32_t(height);
  const VkImageUsageFlags readback = VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  auto color = gpu::Image2D::create(
      ctx_, w, h, color_format,
      VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_STORAGE_BIT | readback);
  auto linear = gpu::Image2D::create(
      ctx_, w, h, linear_depth_format,
      VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_STORAGE_BIT | readback);
  auto entity_id =
      gpu::Image2D::create(ctx_, w, h, entity_id_format, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | readback);
  auto depth =
      gpu::Image2D::create(ctx_, w, h, depth_format, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT);
  auto background = gpu::Image2D::create(
      ctx_, w, h, color_format, VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT);
  auto composite =
      gpu::Image2D::create(ctx_, w, h, color_format, VK_IMAGE_USAGE_STORAGE_BIT | readback);
  for (auto* r : {&color, &linear, &entity_id, &depth, &background, &composite})
    if (!*r) return r->error();
  t.color = std::move(color.value());
  t.linear_depth = std::move(linear.value());
  t.entity_id = std::move(entity_id.value());
  t.depth = std::move(depth.value());
  t.background = std::move(background.value());
  t.composite = std::move(composite.value());
  auto set = composite_.descriptors().allocate();
  if (!set) return set.error();
  t.composite_set = set.value();
  gpu::DescriptorWriter()
      .image(0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, t.color.view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(1, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, t.background.view(), VK_IMAGE_LAYOUT_GENERAL)
      .image(2, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, t.composite.view(), VK_IMAGE_LAYOUT_GENERAL)
      .update(ctx_, t.composite_set);
  return &(targets_[key] = std::move(t));
}

void Renderer::record_raster(VkCommandBuffer cmd, Targets& t, const ViewCamera& camera,
                             const std::vector<Draw>& draws) {
  VkRenderingAttachmentInfo colors[3] = {{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO},
                                         {VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO},
                                         {VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO}};
  colors[0].imageView = t.color.view();
  colors[0].imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
  colors[0].loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
  colors[0].storeOp = VK_ATTACHMENT_STORE_OP_STORE;
  colors[0].clearValue.color = {{0.0f, 0.0f, 0.0f, 0.0f}};
  colors[1] = colors[0];
  colors[1].imageView = t.linear_depth.view();
  const float inf = std::numeric_limits<float>::infinity();
  colors[1].clearValue.color = {{inf, 0.0f, 0.0f, 0.0f}};
  colors[2] = colors[0];
  colors[2].imageView = t.entity_id.view();
  VkRenderingAttachmentInfo depth{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
  depth.imageView = t.depth.view();
  depth.imageLayout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL;
  depth.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
  depth.storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
  depth.clearValue.depthStencil = {1.0f, 0};
  VkRenderingInfo info{VK_STRUCTURE_TYPE_RENDERING_INFO};
  info.renderArea = {{0, 0}, {t.color.width(), t.color.height()}};
  info.layerCount = 1;
  info.colorAttachmentCount = 3;
  info.pColorAttachments = colors;
  info.pDepthAttachment = &depth;
  vkCmdBeginRendering(cmd, &info);
  const VkViewport viewport{0, 0, float(camera.width_px), float(camera.height_px), 0, 1};
  const VkRect2D scissor{{0, 0}, {uint32_t(camera.width_px), uint32_t(camera.height_px)}};
  vkCmdSetViewport(cmd, 0, 1, &viewport);
  vkCmdSetScissor(cmd, 0, 1, &scissor);
  VkPipeline bound = VK_NULL_HANDLE;
  t.drawn.clear();
  for (const Draw& d : draws) {
    t.drawn.push_back(d.entity);
    VkPipeline p = raster_pipelines_.at({d.primitive->topology, d.kind});
    if (p != bound) {
      vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, p);
      vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, raster_layout_, 0, 1,
                              &frame_set_, 0, nullptr);
      bound = p;
    }
    vkCmdSetCullMode(cmd, d.double_sided || d.primitive->topology != scene::Topology::triangles
                              ? VK_CULL_MODE_NONE
                              : VK_CULL_MODE_BACK_BIT);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, raster_layout_, 1, 1,
                            &d.texture->set, 0, nullptr);
    const DrawConstants c{
        d.model_view, d.base_color,
        glm::vec4(d.alpha_cutoff, d.primitive->topology == scene::Topology::triangles ? 0.0f : 1.0f,
                  float(int(d.alpha_mode)), float(t.drawn.size()))};
    vkCmdPushConstants(cmd, raster_layout_,
                       VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof c, &c);
    const VkDeviceSize offset = 0;
    const VkBuffer vb = d.primitive->vertices.handle();
    vkCmdBindVertexBuffers(cmd, 0, 1, &vb, &offset);
    vkCmdBindIndexBuffer(cmd, d.primitive->indices.handle(), 0, VK_INDEX_TYPE_UINT32);
    vkCmdDrawIndexed(cmd, d.primitive->index_count, 1, 0, 0, 0);
  }
  vkCmdEndRendering(cmd);
}

core::Result<RasterTargets> Renderer::rasterize(scene::Scene& scene, scene::AssetCache& assets,
                                                const ViewCamera& camera, Draws which) {
  auto draws = collect_draws(scene, assets, camera, which);
  if (!draws) return draws.error();
  auto targets = targets_for(camera.width_px, camera.height_px);
  if (!targets) return targets.error();
  Targets& t = *targets.value();
  const FrameUniforms uniforms{
      camera.projection, glm::vec4(glm::mat3(camera.view) * light.direction_world, light.ambient)};
  frame_uniforms_.write(&uniforms, sizeof uniforms);

  gpu::FrameGraph graph;
  const auto color = graph.import_image("color", t.color.handle(), t.color.aspect());
  const auto linear =
      graph.import_image("linear_depth", t.linear_depth.handle(), t.linear_depth.aspect());
  const auto entity_id =
      graph.import_image("entity_id", t.entity_id.handle(), t.entity_id.aspect());
  const auto depth = graph.import_image("depth", t.depth.handle(), t.depth.aspect());
  graph.add_pass("raster",
                 {{color, gpu::Usage::color_attachment},
                  {linear, gpu::Usage::color_attachment},
                  {entity_id, gpu::Usage::color_attachment},
                  {depth, gpu::Usage::depth_attachment}},
                 [&](VkCommandBuffer cmd) { record_raster(cmd, t, camera, draws.value()); });
  graph.mark_output(color, gpu::Usage::compute_read);
  graph.mark_output(linear, gpu::Usage::compute_read);
  graph.mark_output(entity_id, gpu::Usage::transfer_src);
  auto ms = gpu::run_graph_timed(ctx_, graph, timestamps_);
  if (!ms) return ms.error();
  return RasterTargets{&t.color, &t.linear_depth, ms.value()};
}

core::Result<RenderedView> Renderer::render(scene::Scene& scene, scene::AssetCache& assets,
                                            const ViewCamera& camera,
                                            const image::Image* background, Draws draws) {
  auto raster = rasterize(scene, assets, camera, draws);
  if (!raster) return raster.error();
  Targets& t = *targets_for(camera.width_px, camera.height_px).value();
  RenderedView out;
  out.raster_gpu_ms = raster.value().gpu_ms;
  if (background) {
    const image::Image fitted =
        image::to_rgba(image::resize_cover(*background, camera.width_px, camera.height_px));
    if (auto s = gpu::upload(ctx_, t.background, fitted, VK_IMAGE_LAYOUT_GENERAL); !s)
      return s.error();
    gpu::FrameGraph graph;
    const auto color = graph.import_image("color", t.color.handle(), t.color.aspect(),
                                          VK_IMAGE_LAYOUT_GENERAL);
    const auto bg = graph.import_image("background", t.background.handle(), t.background.aspect(),
                                       VK_IMAGE_LAYOUT_GENERAL);
    const auto composite =
        graph.import_image("composite", t.composite.handle(), t.composite.aspect());
    graph.add_pass("composite",
                   {{color, gpu::Usage::compute_read},
                    {bg, gpu::Usage::compute_read},
                    {composite, gpu::Usage::compute_write}},
                   [&](VkCommandBuffer cmd) {
                     composite_.dispatch(cmd, t.composite_set, nullptr, 0, t.composite.width(),
                                         t.composite.height(), 8, 8);
                   });
    graph.mark_output(composite, gpu::Usage::transfer_src);
    auto ms = gpu::run_graph_timed(ctx_, graph, timestamps_);
    if (!ms) return ms.error();
    out.composite_gpu_ms = ms.value();
    auto k = gpu::download(ctx_, t.composite, graph.final_layout(composite));
    if (!k) return k.error();
    out.composite = std::move(k.value());
  }
  auto c = gpu::download(ctx_, t.color, VK_IMAGE_LAYOUT_GENERAL);
  if (!c) return c.error();
  out.color = std::move(c.value());
  // The depth alone, out of the RG32F image's r.
  auto d = gpu::download_atlas(ctx_, t.linear_depth, VK_IMAGE_LAYOUT_GENERAL,
                               {1, 1, camera.width_px, camera.height_px}, 1);
  if (!d) return d.error();
  out.depth = std::move(d.value()[0]);
  return out;
}

core::Result<const Renderer::Targets*> Renderer::rasterized_targets(int width, int height) const {
  auto it = targets_.find({width, height});
  if (it == targets_.end())
    return make_error("no raster pass at " + std::to_string(width) + "x" + std::to_string(height) +
                      " to read back");
  return &it->second;
}

core::Result<image::Image> Renderer::raster_color(int width, int height) {
  auto t = rasterized_targets(width, height);
  if (!t) return t.error();
  return gpu::download(ctx_, t.value()->color, VK_IMAGE_LAYOUT_GENERAL);
}

core::Result<EntityIds> Renderer::entity_ids(int width, int height) {
  auto t = rasterized_targets(width, height);
  if (!t) return t.error();
  auto ids = gpu::download(ctx_, t.value()->entity_id, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
  if (!ids) return ids.error();
  return EntityIds{std::move(ids.value()), t.value()->drawn};
}

core::Entity EntityIds::at(int x, int y) const {
  if (x < 0 || y < 0 || x >= ids.width || y >= ids.height) return core::null_entity;
  const auto k = size_t(ids.at(x, y, 0));
  return k >= 1 && k <= entities.size() ? entities[k - 1] : core::null_entity;
}

}  // namespace mrfs::render
