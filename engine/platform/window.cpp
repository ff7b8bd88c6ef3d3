#include "engine/platform/window.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <utility>

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>

#include "engine/core/log.h"

namespace mrfs::platform {
using core::make_error;

namespace {
std::string glfw_error() {
  const char* text = nullptr;
  glfwGetError(&text);
  return text ? text : "no reason given";
}

bool windowing_started = false;
}  // namespace

// ---- Windowing ----

core::Result<std::unique_ptr<Windowing>> Windowing::create() {
  if (windowing_started) return make_error("windowing is already started in this process");
  if (!glfwInit()) {
    const char* display = std::getenv("DISPLAY");
    return make_error("cannot open windows: GLFW did not start (" + glfw_error() +
                      "); DISPLAY is " + (display ? std::string("\"") + display + "\"" : "unset") +
                      " (run under xvfb-run for a virtual screen)");
  }
  if (!glfwVulkanSupported()) {
    glfwTerminate();
    return make_error("cannot open windows: GLFW finds no Vulkan loader with surface support");
  }
  windowing_started = true;
  return std::unique_ptr<Windowing>(new Windowing());
}

Windowing::~Windowing() {
  glfwTerminate();
  windowing_started = false;
}

std::vector<std::string> Windowing::vulkan_extensions() const {
  uint32_t n = 0;
  const char** names = glfwGetRequiredInstanceExtensions(&n);
  return std::vector<std::string>(names, names + n);
}

std::vector<Monitor> Windowing::monitors() const {
  int n = 0;
  GLFWmonitor** list = glfwGetMonitors(&n);
  std::vector<Monitor> out;
  for (int i = 0; i < n; ++i) {
    Monitor m;
    m.name = glfwGetMonitorName(list[i]);
    glfwGetMonitorPos(list[i], &m.x, &m.y);
    const GLFWvidmode* mode = glfwGetVideoMode(list[i]);
    m.width = mode->width;
    m.height = mode->height;
    out.push_back(m);
  }
  return out;
}

void Windowing::poll_events() const { glfwPollEvents(); }

// ---- fitting an image to a window ----

std::vector<uint32_t> fit_to_area(const image::Image& linear, int width, int height) {
  std::vector<uint32_t> out(size_t(width) * height, 0xFF000000u);
  if (linear.empty() || width <= 0 || height <= 0) return out;
  const double scale = std::min(double(width) / linear.width, double(height) / linear.height);
  const int w = std::clamp(int(std::lround(linear.width * scale)), 1, width);
  const int h = std::clamp(int(std::lround(linear.height * scale)), 1, height);
  const image::Image rgb = image::to_rgb(linear);
  const image::Image fitted =
      (w == rgb.width && h == rgb.height) ? rgb : image::resize_bilinear(rgb, w, h);
  const int x0 = (width - w) / 2, y0 = (height - h) / 2;
  auto byte = [](float v) {
    return uint32_t(std::lround(image::linear_to_srgb(std::clamp(v, 0.0f, 1.0f)) * 255.0f));
  };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      out[size_t(y0 + y) * width + x0 + x] = 0xFF000000u | byte(fitted.at(x, y, 0)) << 16 |
                                             byte(fitted.at(x, y, 1)) << 8 |
                                             byte(fitted.at(x, y, 2));
  return out;
}

core::Status stage_fitted(gpu::Context& ctx, gpu::Buffer& staging, const image::Image& linear,
                          int width, int height, VkFormat format) {
  std::vector<uint32_t> pixels = fit_to_area(linear, width, height);
  if (format == VK_FORMAT_R8G8B8A8_UNORM || format == VK_FORMAT_R8G8B8A8_SRGB)
    for (uint32_t& p : pixels)  // 0xAARRGGBB in memory is B, G, R, A: swap red and blue
      p = (p & 0xFF00FF00u) | (p & 0xFFu) << 16 | (p >> 16 & 0xFFu);
  const VkDeviceSize bytes = VkDeviceSize(pixels.size()) * 4;
  if (staging.size() < bytes) {
    auto b = gpu::Buffer::create(ctx, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
    if (!b) return b.error();
    staging = std::move(b.value());
  }
  staging.write(pixels.data(), bytes);
  return core::ok_status();
}

// ---- Window ----

core::Result<std::unique_ptr<Window>> Window::create(gpu::Context& ctx,
                                                     const WindowOptions& options) {
  if (!ctx.presentation_enabled())
    return make_error("window \"" + options.title +
                      "\": the Vulkan context was made without window extensions");
  std::unique_ptr<Window> w(new Window(ctx));
  w->render_target_ = options.render_target;
  glfwDefaultWindowHints();
  glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
  int width = options.width, height = options.height;
  GLFWmonitor* monitor = nullptr;
  if (options.monitor >= 0) {
    int n = 0;
    GLFWmonitor** list = glfwGetMonitors(&n);
    if (options.monitor >= n)
      return make_error("window \"" + options.title + "\": monitor " +
                        std::to_string(options.monitor) + " asked for, " + std::to_string(n) +
                        " connected");
    monitor = list[options.monitor];
    const GLFWvidmode* mode = glfwGetVideoMode(monitor);
    width = mode->width;
    height = mode->height;
    glfwWindowHint(GLFW_DECORATED, GLFW_FALSE);
  }
  if (width <= 0 || height <= 0)
    return make_error("window \"" + options.title + "\": size " + std::to_string(width) + "x" +
                      std::to_string(height) + " is empty");
  w->window_ = glfwCreateWindow(width, height, options.title.c_str(), nullptr, nullptr);
  if (!w->window_)
    return make_error("window \"" + options.title + "\" could not be made: " + glfw_error());
  glfwSetWindowUserPointer(w->window_, w.get());
  glfwSetDropCallback(w->window_, &Window::on_drop);
  // Installed before any UI library's own (ImGui's GLFW backend calls it on).
  glfwSetKeyCallback(w->window_, &Window::on_key);
  if (monitor) {
    int x = 0, y = 0;
    glfwGetMonitorPos(monitor, &x, &y);
    glfwSetWindowPos(w->window_, x, y);
  }
  VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pool_info.queueFamilyIndex = ctx.queue_family();
  if (auto s = gpu::check(vkCreateCommandPool(ctx.device(), &pool_info, nullptr, &w->pool_),
                          "vkCreateCommandPool");
      !s)
    return s.error();
  VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  alloc.commandPool = w->pool_;
  alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  alloc.commandBufferCount = 1;
  if (auto s = gpu::check(vkAllocateCommandBuffers(ctx.device(), &alloc, &w->commands_),
                          "vkAllocateCommandBuffers");
      !s)
    return s.error();
  VkSemaphoreCreateInfo semaphore_info{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
  VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  if (auto s = gpu::check(vkCreateSemaphore(ctx.device(), &semaphore_info, nullptr, &w->acquired_),
                          "vkCreateSemaphore");
      !s)
    return s.error();
  if (auto s = gpu::check(vkCreateFence(ctx.device(), &fence_info, nullptr, &w->copied_),
                          "vkCreateFence");
      !s)
    return s.error();
  if (auto s = w->make_surface(); !s) return s.error();
  if (auto s = w->make_swapchain(); !s) return s.error();
  return w;
}

Window::~Window() {
  VkDevice device = ctx_.device();
  vkQueueWaitIdle(ctx_.queue());
  destroy_swapchain();
  if (surface_) vkDestroySurfaceKHR(ctx_.instance(), surface_, nullptr);
  staging_ = gpu::Buffer();
  if (copied_) vkDestroyFence(device, copied_, nullptr);
  if (acquired_) vkDestroySemaphore(device, acquired_, nullptr);
  if (pool_) vkDestroyCommandPool(device, pool_, nullptr);
  if (window_) glfwDestroyWindow(window_);
}

core::Status Window::make_surface() {
  if (auto s = gpu::check(glfwCreateWindowSurface(ctx_.instance(), window_, nullptr, &surface_),
                          "glfwCreateWindowSurface");
      !s)
    return s;
  VkBool32 supported = VK_FALSE;
  vkGetPhysicalDeviceSurfaceSupportKHR(ctx_.physical_device(), ctx_.queue_family(), surface_,
                                       &supported);
  if (!supported)
    return make_error(ctx_.device_name() + " cannot present to this window from its queue");
  return core::ok_status();
}

void Window::destroy_swapchain() {
  for (VkImageView v : views_) vkDestroyImageView(ctx_.device(), v, nullptr);
  views_.clear();
  for (VkSemaphore s : image_done_) vkDestroySemaphore(ctx_.device(), s, nullptr);
  image_done_.clear();
  images_.clear();
  if (swapchain_) vkDestroySwapchainKHR(ctx_.device(), swapchain_, nullptr);
  swapchain_ = VK_NULL_HANDLE;
}

// Rebuilt after resizes; stays empty (no swapchain) while the window has no area.
core::Status Window::make_swapchain() {
  VkPhysicalDevice gpu = ctx_.physical_device();
  VkSurfaceCapabilitiesKHR caps;
  if (auto s = gpu::check(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(gpu, surface_, &caps),
                          "vkGetPhysicalDeviceSurfaceCapabilitiesKHR");
      !s)
    return s;
  int fb_w = 0, fb_h = 0;
  glfwGetFramebufferSize(window_, &fb_w, &fb_h);
  VkExtent2D extent = caps.currentExtent;
  if (extent.width == UINT32_MAX)  // the surface takes the swapchain's size
    extent = {std::clamp(uint32_t(fb_w), caps.minImageExtent.width, caps.maxImageExtent.width),
              std::clamp(uint32_t(fb_h), caps.minImageExtent.height, caps.maxImageExtent.height)};
  vkQueueWaitIdle(ctx_.queue());
  destroy_swapchain();
  if (extent.width == 0 || extent.height == 0) return core::ok_status();  // minimised
  if (!(caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_DST_BIT))
    return make_error("this window's swapchain images cannot be copied into");

  uint32_t n = 0;
  vkGetPhysicalDeviceSurfaceFormatsKHR(gpu, surface_, &n, nullptr);
  std::vector<VkSurfaceFormatKHR> formats(n);
  vkGetPhysicalDeviceSurfaceFormatsKHR(gpu, surface_, &n, formats.data());
  // 8-bit formats only: show() writes sRGB-encoded bytes and copies them in unchanged.
  format_ = VK_FORMAT_UNDEFINED;
  VkColorSpaceKHR colour_space = VK_COLOR_SPACE_SRGB_NONLINEAR_KHR;
  for (VkFormat wanted : {VK_FORMAT_B8G8R8A8_UNORM, VK_FORMAT_R8G8B8A8_UNORM,
                          VK_FORMAT_B8G8R8A8_SRGB, VK_FORMAT_R8G8B8A8_SRGB})
    for (const auto& f : formats)
      if (format_ == VK_FORMAT_UNDEFINED && f.format == wanted) {
        format_ = f.format;
        colour_space = f.colorSpace;
      }
  if (format_ == VK_FORMAT_UNDEFINED)
    return make_error("this window offers no 8-bit RGBA or BGRA swapchain format");

  VkSwapchainCreateInfoKHR info{VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR};
  info.surface = surface_;
  info.minImageCount = caps.maxImageCount == 0
                           ? caps.minImageCount + 1
                           : std::min(caps.minImageCount + 1, caps.maxImageCount);
  info.imageFormat = format_;
  info.imageColorSpace = colour_space;
  info.imageExtent = extent;
  info.imageArrayLayers = 1;
  info.imageUsage = VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  if (render_target_) {
    if (!(caps.supportedUsageFlags & VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT))
      return make_error("this window's swapchain images cannot be drawn into");
    info.imageUsage |= VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT;
  }
  info.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
  info.preTransform = caps.currentTransform;
  info.compositeAlpha = VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR;
  info.presentMode = VK_PRESENT_MODE_FIFO_KHR;  // always offered; paced by the display
  info.clipped = VK_TRUE;
  if (auto s = gpu::check(vkCreateSwapchainKHR(ctx_.device(), &info, nullptr, &swapchain_),
                          "vkCreateSwapchainKHR");
      !s)
    return s;
  extent_ = extent;
  vkGetSwapchainImagesKHR(ctx_.device(), swapchain_, &n, nullptr);
  images_.resize(n);
  vkGetSwapchainImagesKHR(ctx_.device(), swapchain_, &n, images_.data());
  if (render_target_)
    for (VkImage image : images_) {
      VkImageViewCreateInfo view_info{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
      view_info.image = image;
      view_info.viewType = VK_IMAGE_VIEW_TYPE_2D;
      view_info.format = format_;
      view_info.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
      VkImageView view = VK_NULL_HANDLE;
      if (auto r = gpu::check(vkCreateImageView(ctx_.device(), &view_info, nullptr, &view),
                              "vkCreateImageView");
          !r)
        return r;
      views_.push_back(view);
    }
  ++generation_;
  VkSemaphoreCreateInfo semaphore_info{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
  image_done_.assign(n, VK_NULL_HANDLE);
  for (auto& s : image_done_)
    if (auto r = gpu::check(vkCreateSemaphore(ctx_.device(), &semaphore_info, nullptr, &s),
                            "vkCreateSemaphore");
        !r)
      return r;
  rebuild_ = false;
  return core::ok_status();
}

core::Status Window::prepare() {
  if (surface_lost_) {
    vkQueueWaitIdle(ctx_.queue());
    destroy_swapchain();
    vkDestroySurfaceKHR(ctx_.instance(), surface_, nullptr);
    surface_ = VK_NULL_HANDLE;
    if (auto s = make_surface(); !s) return s;
    surface_lost_ = false;
    rebuild_ = true;
    ++counters_.surface_losses;
  }
  if (framebuffer_width() > 0 && framebuffer_height() > 0 &&
      (rebuild_ || !swapchain_ || uint32_t(framebuffer_width()) != extent_.width ||
       uint32_t(framebuffer_height()) != extent_.height)) {
    if (auto s = make_swapchain(); !s) return s;
    ++counters_.swapchain_rebuilds;
  }
  return core::ok_status();
}

core::Result<std::optional<Window::Target>> Window::acquire() {
  if (auto s = prepare(); !s) return s.error();
  if (framebuffer_width() == 0 || framebuffer_height() == 0 || !swapchain_) {
    ++counters_.skipped_minimised;
    return std::optional<Target>();
  }
  uint32_t index = 0;
  const VkResult acquired = vkAcquireNextImageKHR(ctx_.device(), swapchain_, 2'000'000'000ull,
                                                  acquired_, VK_NULL_HANDLE, &index);
  if (acquired == VK_ERROR_OUT_OF_DATE_KHR) {  // resized between the check and now
    rebuild_ = true;
    return std::optional<Target>();
  }
  if (acquired == VK_ERROR_SURFACE_LOST_KHR) {
    surface_lost_ = true;
    return std::optional<Target>();
  }
  if (acquired != VK_SUCCESS && acquired != VK_SUBOPTIMAL_KHR)
    return gpu::check(acquired, "vkAcquireNextImageKHR").error();
  if (acquired == VK_SUBOPTIMAL_KHR) rebuild_ = true;
  Target t;
  t.index = index;
  t.image = images_[index];
  t.view = render_target_ ? views_[index] : VK_NULL_HANDLE;
  t.extent = extent_;
  t.format = format_;
  t.generation = generation_;
  return std::optional<Target>(t);
}

core::Status Window::present(const Target& target,
                             const std::function<void(VkCommandBuffer)>& draw) {
  VkDevice device = ctx_.device();
  vkResetCommandBuffer(commands_, 0);
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  vkBeginCommandBuffer(commands_, &begin);
  draw(commands_);
  vkEndCommandBuffer(commands_);
  // The acquire semaphore is waited before anything touches the image.
  const VkPipelineStageFlags wait_stage =
      VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.waitSemaphoreCount = 1;
  submit.pWaitSemaphores = &acquired_;
  submit.pWaitDstStageMask = &wait_stage;
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &commands_;
  submit.signalSemaphoreCount = 1;
  submit.pSignalSemaphores = &image_done_[target.index];
  vkResetFences(device, 1, &copied_);
  if (auto s = gpu::check(vkQueueSubmit(ctx_.queue(), 1, &submit, copied_), "vkQueueSubmit"); !s)
    return s;
  VkPresentInfoKHR present{VK_STRUCTURE_TYPE_PRESENT_INFO_KHR};
  present.waitSemaphoreCount = 1;
  present.pWaitSemaphores = &image_done_[target.index];
  present.swapchainCount = 1;
  present.pSwapchains = &swapchain_;
  present.pImageIndices = &target.index;
  const VkResult presented = vkQueuePresentKHR(ctx_.queue(), &present);
  // One image in flight: the staging buffer and the acquire semaphore are free again after it.
  if (auto s = ctx_.wait_for_fence(copied_, "present"); !s) return s;
  if (presented == VK_SUCCESS || presented == VK_SUBOPTIMAL_KHR) ++counters_.presented;
  if (presented == VK_ERROR_OUT_OF_DATE_KHR || presented == VK_SUBOPTIMAL_KHR) {
    rebuild_ = true;
  } else if (presented == VK_ERROR_SURFACE_LOST_KHR) {
    surface_lost_ = true;
  } else if (presented != VK_SUCCESS) {
    return gpu::check(presented, "vkQueuePresentKHR");
  }
  return core::ok_status();
}

core::Status Window::show(const image::Image& linear) {
  auto target = acquire();
  if (!target) return target.error();
  if (!target.value()) return core::ok_status();  // minimised, or remade: the next one shows
  const Target& t = *target.value();
  if (auto s = stage_fitted(ctx_, staging_, linear, int(t.extent.width), int(t.extent.height),
                           t.format);
      !s)
    return s;
  return present(t, [&](VkCommandBuffer cmd) {
    VkImageMemoryBarrier to_copy{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
    to_copy.srcAccessMask = 0;
    to_copy.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    to_copy.oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    to_copy.newLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
    to_copy.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    to_copy.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    to_copy.image = t.image;
    to_copy.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0,
                         0, nullptr, 0, nullptr, 1, &to_copy);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {t.extent.width, t.extent.height, 1};
    vkCmdCopyBufferToImage(cmd, staging_.handle(), t.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1,
                           &region);
    VkImageMemoryBarrier to_present = to_copy;
    to_present.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    to_present.dstAccessMask = 0;
    to_present.oldLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
    to_present.newLayout = VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0, 0, nullptr, 0, nullptr, 1,
                         &to_present);
  });
}

bool Window::close_requested() const { return glfwWindowShouldClose(window_); }

void Window::cancel_close() { glfwSetWindowShouldClose(window_, GLFW_FALSE); }

void Window::on_drop(GLFWwindow* window, int count, const char** paths) {
  auto* self = static_cast<Window*>(glfwGetWindowUserPointer(window));
  for (int i = 0; self && i < count; ++i) self->dropped_.push_back(paths[i]);
}

std::vector<std::string> Window::take_dropped_paths() { return std::exchange(dropped_, {}); }

void Window::on_key(GLFWwindow* window, int key, int, int action, int mods) {
  auto* self = static_cast<Window*>(glfwGetWindowUserPointer(window));
  if (self && action == GLFW_PRESS) self->key_presses_.push_back({key, mods});
}

std::vector<Window::KeyPress> Window::take_key_presses() {
  return std::exchange(key_presses_, {});
}

int Window::framebuffer_width() const {
  int w = 0, h = 0;
  glfwGetFramebufferSize(window_, &w, &h);
  return w;
}

int Window::framebuffer_height() const {
  int w = 0, h = 0;
  glfwGetFramebufferSize(window_, &w, &h);
  return h;
}

void Window::position(int& x, int& y) const { glfwGetWindowPos(window_, &x, &y); }

void Window::request_size(int width, int height) { glfwSetWindowSize(window_, width, height); }

}  // namespace mrfs::platform
