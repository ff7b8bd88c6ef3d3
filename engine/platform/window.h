// Windows on the screen and what they show: GLFW windows with a Vulkan surface and a FIFO
// swapchain (presentation paced by the display), monitors, and the events that close a window.
// The one place that knows about windows: the runtime's display windows and the editor use it.
//
//   platform::Windowing windowing;                          // GLFW, once per process
//   auto ctx = gpu::Context::create({.window_extensions = windowing.vulkan_extensions()});
//   auto window = platform::Window::create(*ctx, {.title = "panels", .width = 640, .height = 360});
//   window->show(linear_rgb_image);                         // waits for the display's vsync
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/gpu/resources.h"
#include "engine/image/image.h"

struct GLFWwindow;

namespace mrfs::platform {

struct Monitor {
  std::string name;
  int x = 0, y = 0;           // top-left corner on the virtual desktop
  int width = 0, height = 0;  // current video mode
};

// GLFW, started for the lifetime of this object (one at a time per process). Creation fails
// with a message naming $DISPLAY when there is no screen to open windows on.
class Windowing {
 public:
  static core::Result<std::unique_ptr<Windowing>> create();
  ~Windowing();
  Windowing(const Windowing&) = delete;
  Windowing& operator=(const Windowing&) = delete;

  // The instance extensions a gpu::Context needs to make surfaces here.
  std::vector<std::string> vulkan_extensions() const;
  std::vector<Monitor> monitors() const;
  // Handles pending window events (close buttons, resizes, minimising); call once per frame.
  void poll_events() const;

 private:
  Windowing() = default;
};

struct WindowOptions {
  std::string title = "mrfs";
  int width = 640, height = 360;  // client area, in screen pixels
  // -1: an ordinary decorated window. Otherwise the window covers that monitor (borderless, at
  // the monitor's position and size): a panel of a layered display is a monitor.
  int monitor = -1;
  // The swapchain images are also drawn into (colour attachments with image views): for a
  // renderer such as the editor's UI, through acquire() and present().
  bool render_target = false;
};

// What happened to a window's presentation over its life.
struct WindowCounters {
  int presented = 0;           // images shown
  int skipped_minimised = 0;   // images not shown because the window had no area
  int swapchain_rebuilds = 0;  // after a resize or an out-of-date swapchain
  int surface_losses = 0;      // the surface was lost and made again
};

class Window {
 public:
  static core::Result<std::unique_ptr<Window>> create(gpu::Context& ctx,
                                                      const WindowOptions& options);
  ~Window();
  Window(const Window&) = delete;
  Window& operator=(const Window&) = delete;

  // Shows a linear-light image (grey, RGB or RGBA; alpha ignored): scaled to fit the window
  // with its aspect ratio kept (black bars), sRGB-encoded, 8 bits per channel. Blocks until the
  // swapchain takes it (FIFO: paced by the display). A minimised window skips the image.
  core::Status show(const image::Image& linear);

  // For renderers that draw into the window (WindowOptions::render_target).
  struct Target {
    uint32_t index = 0;
    VkImage image = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;  // with render_target
    VkExtent2D extent{};
    VkFormat format = VK_FORMAT_UNDEFINED;
    uint64_t generation = 0;  // changes whenever the swapchain is remade
  };
  // The next swapchain image to draw into; nothing while the window has no area, or when the
  // swapchain had to be remade (skip the frame).
  core::Result<std::optional<Target>> acquire();
  // Records `draw` into the frame's commands (it must leave the image in PRESENT_SRC_KHR
  // layout), submits them and presents the image (FIFO), waiting until the copy or drawing
  // is done.
  core::Status present(const Target& target, const std::function<void(VkCommandBuffer)>& draw);
  GLFWwindow* handle() const { return window_; }
  VkFormat format() const { return format_; }  // of the swapchain images
  uint32_t image_count() const { return uint32_t(images_.size()); }

  bool close_requested() const;
  // The application asked the user first (unsaved changes) and goes on: the window stays.
  void cancel_close();
  // Paths of files dropped onto the window since the last call.
  std::vector<std::string> take_dropped_paths();
  // Keys pressed since the last call (GLFW key codes and modifier bits), none lost however
  // short the press or slow the frame.
  struct KeyPress {
    int key = 0;
    int mods = 0;
  };
  std::vector<KeyPress> take_key_presses();
  // The drawable area in pixels (0 x 0 while minimised) and the client area's position.
  int framebuffer_width() const;
  int framebuffer_height() const;
  void position(int& x, int& y) const;
  // Asks the window system for a new client-area size (the user may resize it too).
  void request_size(int width, int height);
  const WindowCounters& counters() const { return counters_; }
  // Tests and tools: pretends the surface was lost, as when a display is unplugged.
  void simulate_surface_loss() { surface_lost_ = true; }

 private:
  explicit Window(gpu::Context& ctx) : ctx_(ctx) {}
  static void on_drop(GLFWwindow* window, int count, const char** paths);
  static void on_key(GLFWwindow* window, int key, int scancode, int action, int mods);
  core::Status make_surface();
  core::Status make_swapchain();
  void destroy_swapchain();
  core::Status prepare();  // remakes a lost surface or an outdated swapchain

  gpu::Context& ctx_;
  GLFWwindow* window_ = nullptr;
  VkSurfaceKHR surface_ = VK_NULL_HANDLE;
  VkSwapchainKHR swapchain_ = VK_NULL_HANDLE;
  VkFormat format_ = VK_FORMAT_UNDEFINED;
  VkExtent2D extent_{};
  std::vector<VkImage> images_;
  std::vector<VkImageView> views_;  // render_target only
  bool render_target_ = false;
  uint64_t generation_ = 0;
  std::vector<VkSemaphore> image_done_;  // one per swapchain image: the copy into it finished
  VkSemaphore acquired_ = VK_NULL_HANDLE;
  VkFence copied_ = VK_NULL_HANDLE;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer commands_ = VK_NULL_HANDLE;
  gpu::Buffer staging_;  // show()'s pixels on their way into the swapchain image
  bool surface_lost_ = false;
  bool rebuild_ = false;
  std::vector<std::string> dropped_;
  std::vector<KeyPress> key_presses_;
  WindowCounters counters_;
};

// The image as the window would show it in a w x h area: fitted with its aspect ratio kept,
// centred on black, sRGB-encoded, packed as 0xAARRGGBB. Exposed so tests can compare a
// screenshot with it.
std::vector<uint32_t> fit_to_area(const image::Image& linear, int width, int height);

// fit_to_area's pixels in the byte order of a swapchain image of `format`, written into
// `staging` (made larger when it is too small; it must not be in use).
core::Status stage_fitted(gpu::Context& ctx, gpu::Buffer& staging, const image::Image& linear,
                          int width, int height, VkFormat format);

}  // namespace mrfs::platform
