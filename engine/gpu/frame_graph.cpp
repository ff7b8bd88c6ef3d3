#include "engine/gpu/frame_graph.h"

#include <algorithm>
#include <optional>
#include <queue>

namespace mrfs::gpu {

bool is_write(Usage u) {
  return u == Usage::compute_write || u == Usage::compute_read_write ||
         u == Usage::color_attachment || u == Usage::depth_attachment || u == Usage::transfer_dst;
}

UsageInfo usage_info(Usage u) {
  switch (u) {
    case Usage::compute_read:
      return {VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT,
              VK_IMAGE_LAYOUT_GENERAL};
    case Usage::compute_write:
      return {VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
              VK_IMAGE_LAYOUT_GENERAL};
    case Usage::compute_read_write:
      return {VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
              VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
              VK_IMAGE_LAYOUT_GENERAL};
    case Usage::compute_sampled:
      return {VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT,
              VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    case Usage::fragment_sampled:
      return {VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT,
              VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    case Usage::color_attachment:
      return {VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
              VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
              VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    case Usage::depth_attachment:
      return {VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT |
                  VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT,
              VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT |
                  VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
              VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
    case Usage::indirect_read:
      return {VK_PIPELINE_STAGE_2_DRAW_INDIRECT_BIT, VK_ACCESS_2_INDIRECT_COMMAND_READ_BIT,
              VK_IMAGE_LAYOUT_UNDEFINED};
    case Usage::host_read:
      return {VK_PIPELINE_STAGE_2_HOST_BIT, VK_ACCESS_2_HOST_READ_BIT, VK_IMAGE_LAYOUT_GENERAL};
    case Usage::vertex_buffer:
      return {VK_PIPELINE_STAGE_2_VERTEX_ATTRIBUTE_INPUT_BIT, VK_ACCESS_2_VERTEX_ATTRIBUTE_READ_BIT,
              VK_IMAGE_LAYOUT_UNDEFINED};
    case Usage::transfer_src:
      return {VK_PIPELINE_STAGE_2_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_READ_BIT,
              VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL};
    case Usage::transfer_dst:
      return {VK_PIPELINE_STAGE_2_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
              VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL};
  }
  return {};
}

ResourceId FrameGraph::import_image(std::string name, VkImage image, VkImageAspectFlags aspect,
                                    VkImageLayout layout) {
  Resource r{std::move(name), true};
  r.image = image;
  r.aspect = aspect;
  r.initial_layout = r.final_layout = layout;
  resources_.push_back(std::move(r));
  compiled_ = false;
  return ResourceId(resources_.size() - 1);
}

ResourceId FrameGraph::import_buffer(std::string name, VkBuffer buffer) {
  Resource r{std::move(name), false};
  r.buffer = buffer;
  resources_.push_back(std::move(r));
  compiled_ = false;
  return ResourceId(resources_.size() - 1);
}

PassId FrameGraph::add_pass(std::string name, std::vector<Access> accesses,
                            std::function<void(VkCommandBuffer)> record) {
  for (const Access& a : accesses) MRFS_ASSERT(a.resource < resources_.size(), "unknown resource");
  passes_.push_back({std::move(name), std::move(accesses), std::move(record), {}, {}});
  compiled_ = false;
  return PassId(passes_.size() - 1);
}

void FrameGraph::mark_output(ResourceId resource, Usage final_usage) {
  MRFS_ASSERT(resource < resources_.size(), "unknown resource");
  resources_[resource].is_output = true;
  resources_[resource].output_usage = final_usage;
  compiled_ = false;
}

void FrameGraph::find_dependencies() {
  // Walk passes in declaration order, remembering per resource its last writer and the readers
  // since that write.
  std::vector<std::optional<PassId>> last_writer(resources_.size());
  std::vector<std::vector<PassId>> readers_since(resources_.size());
  for (PassId p = 0; p < passes_.size(); ++p) {
    auto& deps = passes_[p].depends_on;
    deps.clear();
    for (const Access& a : passes_[p].accesses) {
      if (last_writer[a.resource]) deps.push_back(*last_writer[a.resource]);
      if (is_write(a.usage))
        deps.insert(deps.end(), readers_since[a.resource].begin(), readers_since[a.resource].end());
    }
    for (const Access& a : passes_[p].accesses) {
      if (is_write(a.usage)) {
        last_writer[a.resource] = p;
        readers_since[a.resource].clear();
      } else {
        readers_since[a.resource].push_back(p);
      }
    }
    std::sort(deps.begin(), deps.end());
    deps.erase(std::unique(deps.begin(), deps.end()), deps.end());
    deps.erase(std::remove(deps.begin(), deps.end(), p), deps.end());
  }
}

void FrameGraph::cull(std::vector<bool>& live) const {
  // A pass lives if it writes an output's final version or a later live pass depends on it.
  live.assign(passes_.size(), false);
  std::vector<bool> final_write_seen(resources_.size(), false);
  for (PassId p = PassId(passes_.size()); p-- > 0;) {
    for (const Access& a : passes_[p].accesses)
      if (is_write(a.usage) && resources_[a.resource].is_output && !final_write_seen[a.resource])
        live[p] = true;
    for (const Access& a : passes_[p].accesses)
      if (is_write(a.usage)) final_write_seen[a.resource] = true;
  }
  // Dependencies point to earlier passes only, so one backward sweep propagates liveness.
  for (PassId p = PassId(passes_.size()); p-- > 0;)
    if (live[p])
      for (PassId d : passes_[p].depends_on) live[d] = true;
}

core::Status FrameGraph::sort(const std::vector<bool>& live) {
  std::vector<int> pending(passes_.size(), 0);
  std::vector<std::vector<PassId>> dependents(passes_.size());
  for (PassId p = 0; p < passes_.size(); ++p) {
    if (!live[p]) continue;
    for (PassId d : passes_[p].depends_on) {
      ++pending[p];
      dependents[d].push_back(p);
    }
  }
  std::priority_queue<PassId, std::vector<PassId>, std::greater<>> ready;
  for (PassId p = 0; p < passes_.size(); ++p)
    if (live[p] && pending[p] == 0) ready.push(p);
  order_.clear();
  while (!ready.empty()) {
    const PassId p = ready.top();
    ready.pop();
    order_.push_back(p);
    for (PassId q : dependents[p])
      if (--pending[q] == 0) ready.push(q);
  }
  if (order_.size() != size_t(std::count(live.begin(), live.end(), true)))
    return core::make_error("frame graph has a dependency cycle");
  return core::ok_status();
}

void FrameGraph::place_barriers() {
  struct State {
    VkImageLayout layout;
    VkPipelineStageFlags2 write_stage = VK_PIPELINE_STAGE_2_NONE;  // the last write
    VkAccessFlags2 write_access = VK_ACCESS_2_NONE;
    VkPipelineStageFlags2 visible_to = VK_PIPELINE_STAGE_2_NONE;   // stages that waited on it
    VkPipelineStageFlags2 read_stages = VK_PIPELINE_STAGE_2_NONE;  // reads since the last write
  };
  std::vector<State> state(resources_.size());
  for (size_t r = 0; r < resources_.size(); ++r) state[r].layout = resources_[r].initial_layout;
  constexpr VkAccessFlags2 write_bits =
      VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT |
      VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_TRANSFER_WRITE_BIT;

  auto barrier_for = [&](ResourceId r, Usage usage) -> std::optional<Barrier> {
    const UsageInfo need = usage_info(usage);
    State& s = state[r];
    const VkImageLayout new_layout = resources_[r].is_image ? need.layout : s.layout;
    const bool transition = new_layout != s.layout;
    Barrier b{
        r,         VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE, need.stage, need.access, s.layout,
        new_layout};
    bool needed = transition;
    if (transition) {
      // A layout change waits for every earlier access and makes the last write available.
      b.src_stage = s.write_stage | s.read_stages;
      b.src_access = s.write_access;
    } else if (is_write(usage) && s.read_stages) {
      // Write after read: the reads (which already waited on the write before them) finish first.
      b.src_stage = s.read_stages;
      needed = true;
    } else if (s.write_stage && (is_write(usage) || (need.stage & ~s.visible_to))) {
      // Write after write, or a read by a stage the last write is not yet visible to.
      b.src_stage = s.write_stage;
      b.src_access = s.write_access;
      needed = true;
    }
    if (is_write(usage)) {
      s.write_stage = need.stage;
      s.write_access = need.access & write_bits;
      s.visible_to = VK_PIPELINE_STAGE_2_NONE;
      s.read_stages = VK_PIPELINE_STAGE_2_NONE;
    } else if (transition) {
      // The transition is complete (and visible) only for this reader's stage: later readers in
      // other stages chain after it like after a write.
      s.write_stage = need.stage;
      s.write_access = VK_ACCESS_2_NONE;
      s.visible_to = need.stage;
      s.read_stages = need.stage;
    } else {
      if (needed) s.visible_to |= need.stage;
      s.read_stages |= need.stage;
    }
    s.layout = new_layout;
    return needed ? std::optional<Barrier>(b) : std::nullopt;
  };

  for (PassId p : order_) {
    auto& barriers = passes_[p].barriers;
    barriers.clear();
    for (const Access& a : passes_[p].accesses)
      if (auto b = barrier_for(a.resource, a.usage)) barriers.push_back(*b);
  }
  final_barriers_.clear();
  for (ResourceId r = 0; r < resources_.size(); ++r) {
    if (resources_[r].is_output)
      if (auto b = barrier_for(r, resources_[r].output_usage)) final_barriers_.push_back(*b);
    resources_[r].final_layout = state[r].layout;
  }
}

core::Status FrameGraph::compile() {
  find_dependencies();
  std::vector<bool> live;
  cull(live);
  if (auto s = sort(live); !s) return s;
  place_barriers();
  compiled_ = true;
  return core::ok_status();
}

void FrameGraph::record_barriers(VkCommandBuffer cmd, const std::vector<Barrier>& barriers) const {
  if (barriers.empty()) return;
  std::vector<VkImageMemoryBarrier2> images;
  std::vector<VkBufferMemoryBarrier2> buffers;
  for (const Barrier& b : barriers) {
    const Resource& r = resources_[b.resource];
    if (r.is_image) {
      VkImageMemoryBarrier2 ib{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
      ib.srcStageMask = b.src_stage;
      ib.srcAccessMask = b.src_access;
      ib.dstStageMask = b.dst_stage;
      ib.dstAccessMask = b.dst_access;
      ib.oldLayout = b.old_layout;
      ib.newLayout = b.new_layout;
      ib.srcQueueFamilyIndex = ib.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
      ib.image = r.image;
      ib.subresourceRange = {r.aspect, 0, 1, 0, 1};
      images.push_back(ib);
    } else {
      VkBufferMemoryBarrier2 bb{VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER_2};
      bb.srcStageMask = b.src_stage;
      bb.srcAccessMask = b.src_access;
      bb.dstStageMask = b.dst_stage;
      bb.dstAccessMask = b.dst_access;
      bb.srcQueueFamilyIndex = bb.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
      bb.buffer = r.buffer;
      bb.size = VK_WHOLE_SIZE;
      buffers.push_back(bb);
    }
  }
  VkDependencyInfo dep{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  dep.imageMemoryBarrierCount = uint32_t(images.size());
  dep.pImageMemoryBarriers = images.data();
  dep.bufferMemoryBarrierCount = uint32_t(buffers.size());
  dep.pBufferMemoryBarriers = buffers.data();
  vkCmdPipelineBarrier2(cmd, &dep);
}

void FrameGraph::execute(VkCommandBuffer cmd) const {
  MRFS_ASSERT(compiled_, "frame graph executed before compile()");
  for (PassId p : order_) {
    record_barriers(cmd, passes_[p].barriers);
    passes_[p].record(cmd);
  }
  record_barriers(cmd, final_barriers_);
}

}  // namespace mrfs::gpu
