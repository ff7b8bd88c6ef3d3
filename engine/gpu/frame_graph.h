// A small frame graph. Passes declare, by name, the resources they read and write and how
// (compute storage, colour attachment, sampled, transfer...). Compiling the graph
//   1. versions each resource in declaration order (a reader sees the latest earlier write),
//   2. culls passes whose writes nobody reads and that write no graph output,
//   3. orders the rest topologically (ties keep declaration order),
//   4. derives, before each pass, the barriers its accesses need: layout transitions,
//      read-after-write and write-after-write memory dependencies, write-after-read execution
//      dependencies; a read in the same layout needs none when its stage already waited on
//      the last write.
// Compiling needs no device, so ordering and barriers are testable without one.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "engine/core/result.h"

namespace mrfs::gpu {

enum class Usage {
  compute_read,   // storage image / buffer read in a compute shader
  compute_write,  // storage image / buffer written in a compute shader
  compute_read_write,
  compute_sampled,   // sampled image in a compute shader
  fragment_sampled,  // sampled image in a fragment shader
  color_attachment,
  depth_attachment,
  vertex_buffer,
  indirect_read,  // dispatch/draw arguments read by vkCmd*Indirect
  transfer_src,
  transfer_dst,
  host_read,  // read by the host through a mapped buffer after the submit's fence
};

bool is_write(Usage usage);

struct UsageInfo {
  VkPipelineStageFlags2 stage;
  VkAccessFlags2 access;
  VkImageLayout layout;  // for images
};
UsageInfo usage_info(Usage usage);

using ResourceId = uint32_t;
using PassId = uint32_t;

struct Access {
  ResourceId resource;
  Usage usage;
};

struct Barrier {
  ResourceId resource;
  VkPipelineStageFlags2 src_stage;
  VkAccessFlags2 src_access;
  VkPipelineStageFlags2 dst_stage;
  VkAccessFlags2 dst_access;
  VkImageLayout old_layout;  // equal to new_layout for buffers and for no transition
  VkImageLayout new_layout;
};

class FrameGraph {
 public:
  // An image the graph does not own; `layout` is the layout it is in when the graph starts.
  ResourceId import_image(std::string name, VkImage image, VkImageAspectFlags aspect,
                          VkImageLayout layout = VK_IMAGE_LAYOUT_UNDEFINED);
  ResourceId import_buffer(std::string name, VkBuffer buffer);

  PassId add_pass(std::string name, std::vector<Access> accesses,
                  std::function<void(VkCommandBuffer)> record);

  // A result the frame delivers, left ready for final_usage (e.g. transfer_src for readback).
  void mark_output(ResourceId resource, Usage final_usage);

  core::Status compile();

  // The compiled order (culled passes absent) and the barriers before each pass / at the end.
  const std::vector<PassId>& order() const { return order_; }
  const std::vector<Barrier>& barriers_before(PassId pass) const { return passes_[pass].barriers; }
  const std::vector<Barrier>& final_barriers() const { return final_barriers_; }
  const std::string& pass_name(PassId pass) const { return passes_[pass].name; }
  const std::string& resource_name(ResourceId r) const { return resources_[r].name; }
  // Layout a resource is left in after the graph has run.
  VkImageLayout final_layout(ResourceId r) const { return resources_[r].final_layout; }

  // Records barriers and passes, in order, into cmd. The graph must be compiled.
  void execute(VkCommandBuffer cmd) const;

 private:
  struct Resource {
    std::string name;
    bool is_image;
    VkImage image = VK_NULL_HANDLE;
    VkBuffer buffer = VK_NULL_HANDLE;
    VkImageAspectFlags aspect = 0;
    VkImageLayout initial_layout = VK_IMAGE_LAYOUT_UNDEFINED;
    VkImageLayout final_layout = VK_IMAGE_LAYOUT_UNDEFINED;
    bool is_output = false;
    Usage output_usage = Usage::transfer_src;
  };
  struct Pass {
    std::string name;
    std::vector<Access> accesses;
    std::function<void(VkCommandBuffer)> record;
    std::vector<PassId> depends_on;
    std::vector<Barrier> barriers;
  };

  void find_dependencies();
  void cull(std::vector<bool>& live) const;
  core::Status sort(const std::vector<bool>& live);
  void place_barriers();
  void record_barriers(VkCommandBuffer cmd, const std::vector<Barrier>& barriers) const;

  std::vector<Resource> resources_;
  std::vector<Pass> passes_;
  std::vector<PassId> order_;
  std::vector<Barrier> final_barriers_;
  bool compiled_ = false;
};

}  // namespace mrfs::gpu
