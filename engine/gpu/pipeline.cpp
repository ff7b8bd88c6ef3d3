#include "engine/gpu/pipeline.h"

#include <chrono>
#include <map>
#include <utility>

namespace mrfs::gpu {
using core::make_error;

core::Result<VkShaderModule> create_shader_module(Context& ctx, std::span<const uint32_t> spirv) {
  VkShaderModuleCreateInfo info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  info.codeSize = spirv.size_bytes();
  info.pCode = spirv.data();
  VkShaderModule module = VK_NULL_HANDLE;
  if (auto s = check(vkCreateShaderModule(ctx.device(), &info, nullptr, &module),
                     "vkCreateShaderModule");
      !s)
    return s.error();
  return module;
}

core::Result<DescriptorAllocator> DescriptorAllocator::create(
    Context& ctx, std::span<const DescriptorBinding> bindings, uint32_t max_sets) {
  DescriptorAllocator a;
  a.device_ = ctx.device();
  std::vector<VkDescriptorSetLayoutBinding> layout_bindings;
  std::map<VkDescriptorType, uint32_t> counts;
  for (uint32_t i = 0; i < bindings.size(); ++i) {
    layout_bindings.push_back({i, bindings[i].type, 1, bindings[i].stages, nullptr});
    counts[bindings[i].type] += max_sets;
  }
  VkDescriptorSetLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  layout_info.bindingCount = uint32_t(layout_bindings.size());
  layout_info.pBindings = layout_bindings.data();
  if (auto s = check(vkCreateDescriptorSetLayout(a.device_, &layout_info, nullptr, &a.layout_),
                     "vkCreateDescriptorSetLayout");
      !s)
    return s.error();
  std::vector<VkDescriptorPoolSize> sizes;
  for (auto [type, n] : counts) sizes.push_back({type, n});
  VkDescriptorPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  pool_info.maxSets = max_sets;
  pool_info.poolSizeCount = uint32_t(sizes.size());
  pool_info.pPoolSizes = sizes.data();
  if (!sizes.empty()) {
    if (auto s = check(vkCreateDescriptorPool(a.device_, &pool_info, nullptr, &a.pool_),
                       "vkCreateDescriptorPool");
        !s)
      return s.error();
  }
  return a;
}

DescriptorAllocator& DescriptorAllocator::operator=(DescriptorAllocator&& o) noexcept {
  if (this != &o) {
    release();
    device_ = std::exchange(o.device_, VK_NULL_HANDLE);
    layout_ = std::exchange(o.layout_, VK_NULL_HANDLE);
    pool_ = std::exchange(o.pool_, VK_NULL_HANDLE);
  }
  return *this;
}

DescriptorAllocator::~DescriptorAllocator() {
  release();
}

void DescriptorAllocator::release() {
  if (!device_) return;
  if (pool_) vkDestroyDescriptorPool(device_, pool_, nullptr);
  if (layout_) vkDestroyDescriptorSetLayout(device_, layout_, nullptr);
  device_ = VK_NULL_HANDLE;
}

core::Result<VkDescriptorSet> DescriptorAllocator::allocate() {
  if (!pool_) return make_error("descriptor allocator has no bindings");
  VkDescriptorSetAllocateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  info.descriptorPool = pool_;
  info.descriptorSetCount = 1;
  info.pSetLayouts = &layout_;
  VkDescriptorSet set = VK_NULL_HANDLE;
  if (auto s = check(vkAllocateDescriptorSets(device_, &info, &set), "vkAllocateDescriptorSets");
      !s)
    return s.error();
  return set;
}

void DescriptorAllocator::reset() {
  if (pool_) vkResetDescriptorPool(device_, pool_, 0);
}

DescriptorWriter& DescriptorWriter::image(uint32_t binding, VkDescriptorType type, VkImageView view,
                                          VkImageLayout layout, VkSampler sampler) {
  entries_.push_back({binding, type, {sampler, view, layout}, {}, VK_NULL_HANDLE, true});
  return *this;
}

DescriptorWriter& DescriptorWriter::buffer(uint32_t binding, VkDescriptorType type, VkBuffer buffer,
                                           VkDeviceSize size) {
  entries_.push_back({binding, type, {}, {buffer, 0, size}, VK_NULL_HANDLE, false});
  return *this;
}

DescriptorWriter& DescriptorWriter::texel_buffer(uint32_t binding, VkDescriptorType type,
                                                 VkBufferView view) {
  entries_.push_back({binding, type, {}, {}, view, false});
  return *this;
}

void DescriptorWriter::update(Context& ctx, VkDescriptorSet set) {
  std::vector<VkWriteDescriptorSet> writes;
  for (const Entry& e : entries_) {
    VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    w.dstSet = set;
    w.dstBinding = e.binding;
    w.descriptorCount = 1;
    w.descriptorType = e.type;
    if (e.is_image)
      w.pImageInfo = &e.image;
    else if (e.texel_buffer)
      w.pTexelBufferView = &e.texel_buffer;
    else
      w.pBufferInfo = &e.buffer;
    writes.push_back(w);
  }
  vkUpdateDescriptorSets(ctx.device(), uint32_t(writes.size()), writes.data(), 0, nullptr);
}

core::Result<ComputePipeline> ComputePipeline::create(Context& ctx, std::span<const uint32_t> spirv,
                                                      std::span<const DescriptorBinding> bindings,
                                                      uint32_t push_constant_bytes,
                                                      uint32_t max_sets,
                                                      std::span<const int32_t> specialization) {
  ComputePipeline p;
  p.device_ = ctx.device();
  p.push_constant_bytes_ = push_constant_bytes;
  auto descriptors = DescriptorAllocator::create(ctx, bindings, max_sets);
  if (!descriptors) return descriptors.error();
  p.descriptors_ = std::move(descriptors.value());
  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_constant_bytes};
  VkDescriptorSetLayout set_layout = p.descriptors_.layout();
  VkPipelineLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layout_info.setLayoutCount = 1;
  layout_info.pSetLayouts = &set_layout;
  layout_info.pushConstantRangeCount = push_constant_bytes ? 1 : 0;
  layout_info.pPushConstantRanges = &range;
  if (auto s = check(vkCreatePipelineLayout(p.device_, &layout_info, nullptr, &p.layout_),
                     "vkCreatePipelineLayout");
      !s)
    return s.error();
  auto module = create_shader_module(ctx, spirv);
  if (!module) return module.error();
  VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  info.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  info.stage.module = module.value();
  info.stage.pName = "main";
  std::vector<VkSpecializationMapEntry> entries;
  for (uint32_t id = 0; id < specialization.size(); ++id)
    entries.push_back({id, uint32_t(id * sizeof(int32_t)), sizeof(int32_t)});
  const VkSpecializationInfo constants{uint32_t(entries.size()), entries.data(),
                                       specialization.size_bytes(), specialization.data()};
  if (!specialization.empty()) info.stage.pSpecializationInfo = &constants;
  info.layout = p.layout_;
  auto status =
      check(vkCreateComputePipelines(p.device_, VK_NULL_HANDLE, 1, &info, nullptr, &p.pipeline_),
            "vkCreateComputePipelines");
  vkDestroyShaderModule(p.device_, module.value(), nullptr);
  if (!status) return status.error();
  return p;
}

ComputePipeline& ComputePipeline::operator=(ComputePipeline&& o) noexcept {
  if (this != &o) {
    release();
    device_ = std::exchange(o.device_, VK_NULL_HANDLE);
    descriptors_ = std::move(o.descriptors_);
    layout_ = std::exchange(o.layout_, VK_NULL_HANDLE);
    pipeline_ = std::exchange(o.pipeline_, VK_NULL_HANDLE);
    push_constant_bytes_ = o.push_constant_bytes_;
  }
  return *this;
}

ComputePipeline::~ComputePipeline() {
  release();
}

void ComputePipeline::release() {
  if (!device_) return;
  if (pipeline_) vkDestroyPipeline(device_, pipeline_, nullptr);
  if (layout_) vkDestroyPipelineLayout(device_, layout_, nullptr);
  device_ = VK_NULL_HANDLE;
}

void ComputePipeline::bind(VkCommandBuffer cmd, VkDescriptorSet set, const void* push_constants,
                           uint32_t push_bytes) const {
  MRFS_ASSERT(push_bytes == push_constant_bytes_, "push constant size does not match");
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_);
  vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, layout_, 0, 1, &set, 0, nullptr);
  if (push_bytes)
    vkCmdPushConstants(cmd, layout_, VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes, push_constants);
}

void ComputePipeline::dispatch(VkCommandBuffer cmd, VkDescriptorSet set, const void* push_constants,
                               uint32_t push_bytes, uint32_t width, uint32_t height,
                               uint32_t local_x, uint32_t local_y) const {
  bind(cmd, set, push_constants, push_bytes);
  vkCmdDispatch(cmd, (width + local_x - 1) / local_x, (height + local_y - 1) / local_y, 1);
}

void ComputePipeline::dispatch_indirect(VkCommandBuffer cmd, VkDescriptorSet set,
                                        const void* push_constants, uint32_t push_bytes,
                                        VkBuffer args, VkDeviceSize offset) const {
  bind(cmd, set, push_constants, push_bytes);
  vkCmdDispatchIndirect(cmd, args, offset);
}

core::Result<TimestampQueries> TimestampQueries::create(Context& ctx, uint32_t count) {
  TimestampQueries q;
  q.device_ = ctx.device();
  q.count_ = count;
  q.period_ns_ = ctx.timestamp_period_ns();
  VkQueryPoolCreateInfo info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  info.queryType = VK_QUERY_TYPE_TIMESTAMP;
  info.queryCount = count;
  if (auto s = check(vkCreateQueryPool(q.device_, &info, nullptr, &q.pool_), "vkCreateQueryPool");
      !s)
    return s.error();
  return q;
}

TimestampQueries& TimestampQueries::operator=(TimestampQueries&& o) noexcept {
  if (this != &o) {
    release();
    device_ = std::exchange(o.device_, VK_NULL_HANDLE);
    pool_ = std::exchange(o.pool_, VK_NULL_HANDLE);
    count_ = o.count_;
    period_ns_ = o.period_ns_;
  }
  return *this;
}

TimestampQueries::~TimestampQueries() {
  release();
}

void TimestampQueries::release() {
  if (device_ && pool_) vkDestroyQueryPool(device_, pool_, nullptr);
  device_ = VK_NULL_HANDLE;
}

void TimestampQueries::reset(VkCommandBuffer cmd) {
  vkCmdResetQueryPool(cmd, pool_, 0, count_);
}

void TimestampQueries::write(VkCommandBuffer cmd, uint32_t index, VkPipelineStageFlags2 stage) {
  MRFS_ASSERT(index < count_, "timestamp index out of range");
  vkCmdWriteTimestamp2(cmd, stage, pool_, index);
}

core::Result<double> TimestampQueries::elapsed_ms(uint32_t from, uint32_t to) const {
  MRFS_ASSERT(from < count_ && to < count_, "timestamp index out of range");
  uint64_t values[2] = {};
  for (int i = 0; i < 2; ++i) {
    const uint32_t index = i == 0 ? from : to;
    if (auto s = check(vkGetQueryPoolResults(device_, pool_, index, 1, sizeof(uint64_t), &values[i],
                                             sizeof(uint64_t),
                                             VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
                       "vkGetQueryPoolResults");
        !s)
      return s.error();
  }
  return double(values[1] - values[0]) * period_ns_ * 1e-6;
}

core::Result<double> run_graph_timed(Context& ctx, FrameGraph& graph,
                                     TimestampQueries& timestamps) {
  if (auto s = graph.compile(); !s) return s.error();
  const auto start = std::chrono::steady_clock::now();
  if (auto s = ctx.submit_and_wait([&](VkCommandBuffer cmd) {
        timestamps.reset(cmd);
        timestamps.write(cmd, 0, VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT);
        graph.execute(cmd);
        timestamps.write(cmd, 1, VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT);
      });
      !s)
    return s.error();
  // lavapipe runs the work inside the submit, and its timestamps can leave some of it out
  // (measured: the focal stack's tile-occupancy pass, 125 ms at 1024x602, timed as under 2 ms),
  // so there the submit's wall time is the device time. On a GPU the timestamps are exact and
  // the wall time would add the host's.
  if (ctx.cpu_device())
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
        .count();
  return timestamps.elapsed_ms(0, 1);
}

core::Status create_compute_pipelines(Context& ctx, std::span<const ComputePipelineSpec> specs,
                                      uint32_t max_sets) {
  for (const ComputePipelineSpec& s : specs) {
    auto p = ComputePipeline::create(ctx, s.spirv, s.bindings, s.push_constant_bytes, max_sets,
                                     s.specialization);
    if (!p) return p.error();
    *s.pipeline = std::move(p.value());
  }
  return core::ok_status();
}

}  // namespace mrfs::gpu
