#include "engine/gpu/context.h"

#include <cstdlib>
#include <cstring>

#include "engine/core/log.h"
#include "engine/gpu/resources.h"

namespace mrfs::gpu {
using core::make_error;

core::Status check(VkResult result, const char* what) {
  if (result == VK_SUCCESS) return core::ok_status();
  return make_error(std::string(what) + " failed with VkResult " + std::to_string(int(result)));
}

ContextOptions ContextOptions::from_environment() {
  ContextOptions o;
  const char* v = std::getenv("MRFS_VALIDATION");
  o.validation = v && std::strcmp(v, "1") == 0;
  return o;
}

VKAPI_ATTR VkBool32 VKAPI_CALL Context::on_validation_message(
    VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT,
    const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  auto* self = static_cast<Context*>(user);
  if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) {
    ++self->validation_errors_;
    core::log_error(std::string("Vulkan validation: ") + data->pMessage);
    std::lock_guard lock(self->messages_mutex_);
    self->messages_.push_back(data->pMessage);
  } else if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    core::log_warning(std::string("Vulkan validation: ") + data->pMessage);
  }
  return VK_FALSE;
}

std::vector<std::string> Context::validation_messages() const {
  std::lock_guard lock(messages_mutex_);
  return messages_;
}

namespace {
bool has_layer(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceLayerProperties(&n, nullptr);
  std::vector<VkLayerProperties> layers(n);
  vkEnumerateInstanceLayerProperties(&n, layers.data());
  for (const auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

bool has_device_extension(VkPhysicalDevice device, const char* name) {
  uint32_t n = 0;
  vkEnumerateDeviceExtensionProperties(device, nullptr, &n, nullptr);
  std::vector<VkExtensionProperties> extensions(n);
  vkEnumerateDeviceExtensionProperties(device, nullptr, &n, extensions.data());
  for (const auto& e : extensions)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

// Prefers a discrete GPU, then integrated, then anything (lavapipe is a CPU device).
int device_rank(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      return 3;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      return 2;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
      return 1;
    default:
      return 0;
  }
}
}  // namespace

core::Result<std::unique_ptr<Context>> Context::create(const ContextOptions& options) {
  std::unique_ptr<Context> ctx(new Context());
  constexpr const char* validation_layer = "VK_LAYER_KHRONOS_validation";
  ctx->validation_ = options.validation;
  if (options.validation && !has_layer(validation_layer))
    return make_error(
        "Vulkan validation requested but VK_LAYER_KHRONOS_validation is not "
        "installed (Debian package vulkan-validationlayers)");

  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "mrfs";
  app.apiVersion = VK_API_VERSION_1_3;
  std::vector<const char*> layers, extensions;
  if (options.validation) {
    layers.push_back(validation_layer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  for (const std::string& e : options.window_extensions) extensions.push_back(e.c_str());
  ctx->presentation_ = !options.window_extensions.empty();
  VkDebugUtilsMessengerCreateInfoEXT messenger_info{
      VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  messenger_info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                                   VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messenger_info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  messenger_info.pfnUserCallback = &Context::on_validation_message;
  messenger_info.pUserData = ctx.get();

  VkInstanceCreateInfo instance_info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  instance_info.pApplicationInfo = &app;
  instance_info.enabledLayerCount = uint32_t(layers.size());
  instance_info.ppEnabledLayerNames = layers.data();
  instance_info.enabledExtensionCount = uint32_t(extensions.size());
  instance_info.ppEnabledExtensionNames = extensions.data();
  if (options.validation) instance_info.pNext = &messenger_info;  // also covers create/destroy
  if (auto s =
          check(vkCreateInstance(&instance_info, nullptr, &ctx->instance_), "vkCreateInstance");
      !s)
    return s.error();
  if (options.validation) {
    auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(ctx->instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (!create_messenger) return make_error("vkCreateDebugUtilsMessengerEXT is unavailable");
    if (auto s = check(create_messenger(ctx->instance_, &messenger_info, nullptr, &ctx->messenger_),
                       "vkCreateDebugUtilsMessengerEXT");
        !s)
      return s.error();
  }

  uint32_t count = 0;
  vkEnumeratePhysicalDevices(ctx->instance_, &count, nullptr);
  if (count == 0) return make_error("no Vulkan device found (is mesa-vulkan-drivers installed?)");
  std::vector<VkPhysicalDevice> devices(count);
  vkEnumeratePhysicalDevices(ctx->instance_, &count, devices.data());
  int best_rank = -1;
  for (VkPhysicalDevice d : devices) {
    VkPhysicalDeviceProperties p;
    vkGetPhysicalDeviceProperties(d, &p);
    if (p.apiVersion < VK_API_VERSION_1_3) continue;
    uint32_t families = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(d, &families, nullptr);
    std::vector<VkQueueFamilyProperties> props(families);
    vkGetPhysicalDeviceQueueFamilyProperties(d, &families, props.data());
    for (uint32_t f = 0; f < families; ++f) {
      const bool usable = (props[f].queueFlags & VK_QUEUE_GRAPHICS_BIT) &&
                          (props[f].queueFlags & VK_QUEUE_COMPUTE_BIT) &&
                          props[f].timestampValidBits > 0;
      if (usable && device_rank(p.deviceType) > best_rank) {
        best_rank = device_rank(p.deviceType);
        ctx->physical_device_ = d;
        ctx->queue_family_ = f;
        ctx->device_name_ = p.deviceName;
        ctx->timestamp_period_ns_ = p.limits.timestampPeriod;
        ctx->cpu_device_ = p.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
      }
    }
  }
  if (!ctx->physical_device_)
    return make_error("no Vulkan 1.3 device with a graphics+compute queue and timestamps");
  std::vector<const char*> device_extensions;
  if (ctx->presentation_) {
    if (!has_device_extension(ctx->physical_device_, VK_KHR_SWAPCHAIN_EXTENSION_NAME))
      return make_error(ctx->device_name_ + " cannot present to windows (no VK_KHR_swapchain)");
    device_extensions.push_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
  }
  vkGetPhysicalDeviceMemoryProperties(ctx->physical_device_, &ctx->memory_properties_);

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo queue_info{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queue_info.queueFamilyIndex = ctx->queue_family_;
  queue_info.queueCount = 1;
  queue_info.pQueuePriorities = &priority;
  VkPhysicalDeviceVulkan13Features features13{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  features13.dynamicRendering = VK_TRUE;
  features13.synchronization2 = VK_TRUE;
  VkPhysicalDeviceVulkan12Features features12{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
  features12.hostQueryReset = VK_TRUE;
  features12.pNext = &features13;
  VkPhysicalDeviceFeatures2 features{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  features.features.independentBlend = VK_TRUE;  // colour written, linear depth kept apart
  // The focal-stack passes declare RG32F storage images (SPIR-V StorageImageExtendedFormats,
  // which Vulkan allows without the feature; R32G32_SFLOAT storage is required of every
  // device). Enabled where offered, for drivers that still tie the capability to it.
  VkPhysicalDeviceFeatures supported{};
  vkGetPhysicalDeviceFeatures(ctx->physical_device_, &supported);
  features.features.shaderStorageImageExtendedFormats = supported.shaderStorageImageExtendedFormats;
  features.pNext = &features12;
  VkDeviceCreateInfo device_info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  device_info.pNext = &features;
  device_info.queueCreateInfoCount = 1;
  device_info.pQueueCreateInfos = &queue_info;
  device_info.enabledExtensionCount = uint32_t(device_extensions.size());
  device_info.ppEnabledExtensionNames = device_extensions.data();
  if (auto s = check(vkCreateDevice(ctx->physical_device_, &device_info, nullptr, &ctx->device_),
                     "vkCreateDevice");
      !s)
    return s.error();
  vkGetDeviceQueue(ctx->device_, ctx->queue_family_, 0, &ctx->queue_);

  VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pool_info.queueFamilyIndex = ctx->queue_family_;
  if (auto s = check(vkCreateCommandPool(ctx->device_, &pool_info, nullptr, &ctx->command_pool_),
                     "vkCreateCommandPool");
      !s)
    return s.error();
  return ctx;
}

Context::~Context() {
  if (device_ && lost_ &&
      (!unfinished_ || vkWaitForFences(device_, 1, &unfinished_, VK_TRUE,
                                       uint64_t(submit_timeout_.count())) != VK_SUCCESS)) {
    // Destroying a device with work in flight is undefined, and waiting may never end: the
    // device is left to the process's exit.
    core::log_warning(device_name_ + ": the lost device still has unfinished work; not destroyed");
    (void)staging_.release();  // the unfinished work may still copy through it
    return;
  }
  if (device_) {
    vkDeviceWaitIdle(device_);
    staging_.reset();
    if (unfinished_) vkDestroyFence(device_, unfinished_, nullptr);
    if (command_pool_) vkDestroyCommandPool(device_, command_pool_, nullptr);
    vkDestroyDevice(device_, nullptr);
  }
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

core::Status Context::wait_for_fence(VkFence fence, const char* what) {
  const VkResult r = vkWaitForFences(device_, 1, &fence, VK_TRUE, uint64_t(submit_timeout_.count()));
  if (r == VK_SUCCESS) return core::ok_status();
  lost_ = true;
  const double ms = std::chrono::duration<double, std::milli>(submit_timeout_).count();
  if (r == VK_TIMEOUT)
    return make_error(device_name_ + ": " + what + ": the GPU did not finish within " +
                      std::to_string(ms) + " ms; the device is treated as lost, nothing more is " +
                      "submitted to it");
  if (r == VK_ERROR_DEVICE_LOST)
    return make_error(device_name_ + ": " + what + ": the device was lost (driver reset or crash)");
  return check(r, what);
}

core::Status Context::submit_and_wait(const std::function<void(VkCommandBuffer)>& record) {
  if (lost_)
    return make_error(device_name_ + ": the device was lost earlier; nothing can be submitted");
  VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  alloc.commandPool = command_pool_;
  alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  alloc.commandBufferCount = 1;
  VkCommandBuffer cmd = VK_NULL_HANDLE;
  if (auto s = check(vkAllocateCommandBuffers(device_, &alloc, &cmd), "vkAllocateCommandBuffers");
      !s)
    return s;
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  vkBeginCommandBuffer(cmd, &begin);
  record(cmd);
  core::Status status = check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
  VkFence fence = VK_NULL_HANDLE;
  if (status) {
    VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    status = check(vkCreateFence(device_, &fence_info, nullptr, &fence), "vkCreateFence");
  }
  if (status) {
    VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd;
    status = check(vkQueueSubmit(queue_, 1, &submit, fence), "vkQueueSubmit");
  }
  bool submitted = false;
  if (status) {
    submitted = true;
    // A bounded wait: a hung device is reported instead of hanging the program.
    status = wait_for_fence(fence, "submit_and_wait");
  }
  if (submitted && !status) {
    // Still in flight (or lost): its fence and command buffer must outlive it.
    unfinished_ = fence;
    return status;
  }
  if (fence) vkDestroyFence(device_, fence, nullptr);
  vkFreeCommandBuffers(device_, command_pool_, 1, &cmd);
  return status;
}

uint32_t Context::find_memory_type(uint32_t type_bits, VkMemoryPropertyFlags properties) const {
  for (uint32_t i = 0; i < memory_properties_.memoryTypeCount; ++i)
    if ((type_bits & (1u << i)) &&
        (memory_properties_.memoryTypes[i].propertyFlags & properties) == properties)
      return i;
  return UINT32_MAX;
}

}  // namespace mrfs::gpu
