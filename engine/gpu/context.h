// The Vulkan device the engine computes and renders on: headless (no surface), one queue
// family with graphics and compute, validation layers on request. Every validation error is
// counted and logged, so tests can fail on any of them.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "engine/core/result.h"

namespace mrfs::gpu {

class Buffer;

struct ContextOptions {
  // Enables VK_LAYER_KHRONOS_validation; creation fails if the layer is missing. Defaults to
  // the environment variable MRFS_VALIDATION=1.
  bool validation = false;
  // Instance extensions a window system needs to make surfaces (platform::
  // vulkan_instance_extensions()); when given, the device is also made with VK_KHR_swapchain.
  std::vector<std::string> window_extensions;
  static ContextOptions from_environment();
};

class Context {
 public:
  static core::Result<std::unique_ptr<Context>> create(const ContextOptions& options);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physical_device() const { return physical_device_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return queue_family_; }
  const std::string& device_name() const { return device_name_; }
  double timestamp_period_ns() const { return timestamp_period_ns_; }
  // A CPU implementation (lavapipe): it runs a submit's work inside the submit, and its
  // timestamps miss some of it (see run_graph_timed).
  bool cpu_device() const { return cpu_device_; }
  bool validation_enabled() const { return validation_; }
  // Whether surfaces and swapchains can be made (ContextOptions::window_extensions was given).
  bool presentation_enabled() const { return presentation_; }

  // Validation errors reported so far (messages with ERROR severity).
  uint32_t validation_error_count() const { return validation_errors_.load(); }
  std::vector<std::string> validation_messages() const;

  // Records commands into a fresh command buffer, submits it and waits on a fence, at most
  // submit_timeout(): work that has not finished by then is an error (a hung or lost device),
  // and the context is lost() from then on.
  core::Status submit_and_wait(const std::function<void(VkCommandBuffer)>& record);
  // Waits for `fence` at most submit_timeout(); a timeout or a lost device is an error naming
  // `what`, after which the context is lost().
  core::Status wait_for_fence(VkFence fence, const char* what);
  // Whether the device stopped finishing work (or reported itself lost): nothing more is
  // submitted, every submit_and_wait fails at once, and the destructor does not wait on it
  // forever.
  bool lost() const { return lost_; }
  std::chrono::nanoseconds submit_timeout() const { return submit_timeout_; }
  void set_submit_timeout(std::chrono::nanoseconds timeout) { submit_timeout_ = timeout; }

  // Index of a memory type allowed by type_bits with all of the properties, or UINT32_MAX.
  uint32_t find_memory_type(uint32_t type_bits, VkMemoryPropertyFlags properties) const;

  // The host-visible buffer that uploads and downloads copy through, at least `bytes` long. It
  // is kept from call to call (and grows): on a CPU device, fresh memory of a focal stack's
  // size costs a page fault per page, every frame. Valid until the next call; like the command
  // pool behind submit_and_wait, for one thread at a time.
  core::Result<Buffer*> staging_buffer(VkDeviceSize bytes);

 private:
  Context() = default;
  static VKAPI_ATTR VkBool32 VKAPI_CALL on_validation_message(
      VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT types,
      const VkDebugUtilsMessengerCallbackDataEXT* data, void* user);

  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_device_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  VkCommandPool command_pool_ = VK_NULL_HANDLE;
  std::chrono::nanoseconds submit_timeout_ = std::chrono::seconds(120);
  std::atomic<bool> lost_ = false;
  VkFence unfinished_ = VK_NULL_HANDLE;  // the submission that timed out (kept until it ends)
  std::unique_ptr<Buffer> staging_;
  VkPhysicalDeviceMemoryProperties memory_properties_{};
  std::string device_name_;
  bool cpu_device_ = false;
  double timestamp_period_ns_ = 1.0;
  bool validation_ = false;
  bool presentation_ = false;
  std::atomic<uint32_t> validation_errors_{0};
  mutable std::mutex messages_mutex_;
  std::vector<std::string> messages_;
};

// Turns a VkResult into a Status naming the call that failed.
core::Status check(VkResult result, const char* what);

}  // namespace mrfs::gpu
