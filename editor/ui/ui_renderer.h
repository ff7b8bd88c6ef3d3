// Dear ImGui (1.86, GLFW and Vulkan backends) drawn into a platform::Window, with one image
// beneath it: the viewport's picture is copied into its rectangle of the swapchain image and
// the UI is drawn over it (ImGui 1.86's Vulkan backend cannot show user textures), so the
// viewport pane is drawn without a background.
#pragma once

#include <memory>
#include <vector>

#include <vulkan/vulkan.h>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/gpu/resources.h"
#include "engine/image/image.h"
#include "engine/platform/window.h"

namespace mrfs::editor {

struct PixelRect {
  int x = 0, y = 0, width = 0, height = 0;
};

class UiRenderer {
 public:
  // Starts ImGui on the window (one UiRenderer per process: ImGui's backends are global).
  static core::Result<std::unique_ptr<UiRenderer>> create(gpu::Context& ctx,
                                                          platform::Window& window);
  ~UiRenderer();
  UiRenderer(const UiRenderer&) = delete;
  UiRenderer& operator=(const UiRenderer&) = delete;

  // Starts an ImGui frame (between this and draw(), build the UI).
  void new_frame();
  // Renders the UI built since new_frame() over `picture` (linear RGB), fitted into `where`
  // (window pixels), and presents it. A minimised window draws nothing. `picture_version`
  // changes whenever the picture does: an unchanged one is not fitted again.
  core::Status draw(const image::Image& picture, uint64_t picture_version, PixelRect where);

 private:
  UiRenderer(gpu::Context& ctx, platform::Window& window) : ctx_(ctx), window_(window) {}
  core::Status make_render_pass(VkFormat format);
  core::Status ensure_framebuffers(const platform::Window::Target& target);
  void destroy_framebuffers();

  gpu::Context& ctx_;
  platform::Window& window_;
  VkRenderPass render_pass_ = VK_NULL_HANDLE;
  VkFormat format_ = VK_FORMAT_UNDEFINED;
  VkDescriptorPool descriptor_pool_ = VK_NULL_HANDLE;
  std::vector<VkFramebuffer> framebuffers_;  // per swapchain image
  uint64_t framebuffer_generation_ = 0;
  gpu::Buffer staging_;  // the viewport's picture, fitted, on its way into the window
  uint64_t staged_version_ = UINT64_MAX;  // what the staging buffer holds
  PixelRect staged_rect_;
  bool imgui_started_ = false, glfw_started_ = false, vulkan_started_ = false;
};

}  // namespace mrfs::editor
