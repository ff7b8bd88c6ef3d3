// Shader modules from embedded SPIR-V, descriptor set layouts, and compute pipelines.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <vulkan/vulkan.h>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/gpu/frame_graph.h"

namespace mrfs::gpu {

core::Result<VkShaderModule> create_shader_module(Context& ctx, std::span<const uint32_t> spirv);

// One resource bound to a shader: binding i of set 0 is bindings[i].
struct DescriptorBinding {
  VkDescriptorType type;
  VkShaderStageFlags stages;
};
// The compute shaders' bindings.
inline DescriptorBinding storage_image() {
  return {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_SHADER_STAGE_COMPUTE_BIT};
}
inline DescriptorBinding storage_buffer() {
  return {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_SHADER_STAGE_COMPUTE_BIT};
}
inline DescriptorBinding uniform_buffer() {
  return {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_SHADER_STAGE_COMPUTE_BIT};
}
inline DescriptorBinding texel_buffer() {
  return {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_SHADER_STAGE_COMPUTE_BIT};
}
inline DescriptorBinding storage_texel_buffer() {
  return {VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, VK_SHADER_STAGE_COMPUTE_BIT};
}

// A descriptor set layout plus a pool that hands out sets for it (freed all at once).
class DescriptorAllocator {
 public:
  static core::Result<DescriptorAllocator> create(Context& ctx,
                                                  std::span<const DescriptorBinding> bindings,
                                                  uint32_t max_sets);
  DescriptorAllocator() = default;
  DescriptorAllocator(DescriptorAllocator&& o) noexcept { *this = std::move(o); }
  DescriptorAllocator& operator=(DescriptorAllocator&& o) noexcept;
  ~DescriptorAllocator();

  VkDescriptorSetLayout layout() const { return layout_; }
  core::Result<VkDescriptorSet> allocate();
  void reset();

 private:
  void release();
  VkDevice device_ = VK_NULL_HANDLE;
  VkDescriptorSetLayout layout_ = VK_NULL_HANDLE;
  VkDescriptorPool pool_ = VK_NULL_HANDLE;
};

// Writes the descriptors of a set: storage/sampled images (view + layout), buffers.
class DescriptorWriter {
 public:
  DescriptorWriter& image(uint32_t binding, VkDescriptorType type, VkImageView view,
                          VkImageLayout layout, VkSampler sampler = VK_NULL_HANDLE);
  DescriptorWriter& buffer(uint32_t binding, VkDescriptorType type, VkBuffer buffer,
                           VkDeviceSize size = VK_WHOLE_SIZE);
  DescriptorWriter& texel_buffer(uint32_t binding, VkDescriptorType type, VkBufferView view);
  void update(Context& ctx, VkDescriptorSet set);

 private:
  struct Entry {
    uint32_t binding;
    VkDescriptorType type;
    VkDescriptorImageInfo image;
    VkDescriptorBufferInfo buffer;
    VkBufferView texel_buffer;
    bool is_image;
  };
  std::vector<Entry> entries_;
};

class ComputePipeline {
 public:
  // `specialization` gives the shader's int constants with constant_id 0, 1, ... in order.
  static core::Result<ComputePipeline> create(Context& ctx, std::span<const uint32_t> spirv,
                                              std::span<const DescriptorBinding> bindings,
                                              uint32_t push_constant_bytes, uint32_t max_sets = 16,
                                              std::span<const int32_t> specialization = {});
  ComputePipeline() = default;
  ComputePipeline(ComputePipeline&& o) noexcept { *this = std::move(o); }
  ComputePipeline& operator=(ComputePipeline&& o) noexcept;
  ~ComputePipeline();

  VkPipeline handle() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  DescriptorAllocator& descriptors() { return descriptors_; }

  // Binds the pipeline and set, pushes constants, and dispatches enough groups to cover
  // width x height with the shader's local size.
  void dispatch(VkCommandBuffer cmd, VkDescriptorSet set, const void* push_constants,
                uint32_t push_bytes, uint32_t width, uint32_t height, uint32_t local_x,
                uint32_t local_y) const;
  // The same with the group counts read from `args` (VkDispatchIndirectCommand at offset).
  void dispatch_indirect(VkCommandBuffer cmd, VkDescriptorSet set, const void* push_constants,
                         uint32_t push_bytes, VkBuffer args, VkDeviceSize offset) const;

 private:
  void bind(VkCommandBuffer cmd, VkDescriptorSet set, const void* push_constants,
            uint32_t push_bytes) const;
  void release();
  VkDevice device_ = VK_NULL_HANDLE;
  DescriptorAllocator descriptors_;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
  uint32_t push_constant_bytes_ = 0;
};

// A compute pipeline to create, for passes that build several at once.
struct ComputePipelineSpec {
  ComputePipeline* pipeline;
  std::span<const uint32_t> spirv;
  std::span<const DescriptorBinding> bindings;
  uint32_t push_constant_bytes;
  std::span<const int32_t> specialization = {};  // constant_id 0, 1, ...
};
// Creates each spec's pipeline (with max_sets descriptor sets); the first failure is returned.
core::Status create_compute_pipelines(Context& ctx, std::span<const ComputePipelineSpec> specs,
                                      uint32_t max_sets);

// Timestamp queries for per-pass GPU time.
class TimestampQueries {
 public:
  static core::Result<TimestampQueries> create(Context& ctx, uint32_t count);
  TimestampQueries() = default;
  TimestampQueries(TimestampQueries&& o) noexcept { *this = std::move(o); }
  TimestampQueries& operator=(TimestampQueries&& o) noexcept;
  ~TimestampQueries();

  void reset(VkCommandBuffer cmd);
  void write(VkCommandBuffer cmd, uint32_t index, VkPipelineStageFlags2 stage);
  // Milliseconds between timestamps `from` and `to` (after the work has completed).
  core::Result<double> elapsed_ms(uint32_t from, uint32_t to) const;

 private:
  void release();
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueryPool pool_ = VK_NULL_HANDLE;
  uint32_t count_ = 0;
  double period_ns_ = 1.0;
};

// Compiles the graph, records it between two timestamps (queries 0 and 1 of `timestamps`),
// submits it, waits, and returns the device milliseconds it took: the timestamps' span on a GPU,
// the submit's wall time on a CPU device (Context::cpu_device()).
core::Result<double> run_graph_timed(Context& ctx, FrameGraph& graph, TimestampQueries& timestamps);

}  // namespace mrfs::gpu
