#include "editor/ui/ui_renderer.h"

#include <algorithm>
#include <cstring>

#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_vulkan.h>
#include <imgui.h>

namespace mrfs::editor {
using core::make_error;

core::Result<std::unique_ptr<UiRenderer>> UiRenderer::create(gpu::Context& ctx,
                                                             platform::Window& window) {
  std::unique_ptr<UiRenderer> r(new UiRenderer(ctx, window));
  if (window.format() == VK_FORMAT_UNDEFINED)
    return make_error("the editor window has no swapchain yet (is it minimised?)");
  if (auto s = r->make_render_pass(window.format()); !s) return s.error();
  const VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 16}};
  VkDescriptorPoolCreateInfo pool{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  pool.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
  pool.maxSets = 16;
  pool.poolSizeCount = 1;
  pool.pPoolSizes = sizes;
  if (auto s = gpu::check(vkCreateDescriptorPool(ctx.device(), &pool, nullptr, &r->descriptor_pool_),
                          "vkCreateDescriptorPool");
      !s)
    return s.error();

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  r->imgui_started_ = true;
  ImGui::GetIO().IniFilename = nullptr;  // the layout is fixed: nothing to remember
  ImGui::StyleColorsDark();
  if (!ImGui_ImplGlfw_InitForVulkan(window.handle(), true))
    return make_error("ImGui's GLFW backend did not start");
  r->glfw_started_ = true;
  ImGui_ImplVulkan_InitInfo info{};
  info.Instance = ctx.instance();
  info.PhysicalDevice = ctx.physical_device();
  info.Device = ctx.device();
  info.QueueFamily = ctx.queue_family();
  info.Queue = ctx.queue();
  info.DescriptorPool = r->descriptor_pool_;
  info.Subpass = 0;
  info.MinImageCount = 2;
  info.ImageCount = std::max(2u, window.image_count());
  info.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
  if (!ImGui_ImplVulkan_Init(&info, r->render_pass_))
    return make_error("ImGui's Vulkan backend did not start");
  r->vulkan_started_ = true;
  if (auto s = ctx.submit_and_wait([](VkCommandBuffer cmd) { ImGui_ImplVulkan_CreateFontsTexture(cmd); });
      !s)
    return s.error();
  ImGui_ImplVulkan_DestroyFontUploadObjects();
  return r;
}

UiRenderer::~UiRenderer() {
  vkQueueWaitIdle(ctx_.queue());
  if (vulkan_started_) ImGui_ImplVulkan_Shutdown();
  if (glfw_started_) ImGui_ImplGlfw_Shutdown();
  if (imgui_started_) ImGui::DestroyContext();
  destroy_framebuffers();
  VkDevice device = ctx_.device();
  if (render_pass_) vkDestroyRenderPass(device, render_pass_, nullptr);
  if (descriptor_pool_) vkDestroyDescriptorPool(device, descriptor_pool_, nullptr);
}

// The UI is drawn over what the frame's copies left in the image (the viewport's picture).
core::Status UiRenderer::make_render_pass(VkFormat format) {
  format_ = format;
  VkAttachmentDescription colour{};
  colour.format = format;
  colour.samples = VK_SAMPLE_COUNT_1_BIT;
  colour.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
  colour.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
  colour.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
  colour.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
  colour.initialLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
  colour.finalLayout = VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
  VkAttachmentReference ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
  VkSubpassDescription subpass{};
  subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
  subpass.colorAttachmentCount = 1;
  subpass.pColorAttachments = &ref;
  VkSubpassDependency after_copies{};
  after_copies.srcSubpass = VK_SUBPASS_EXTERNAL;
  after_copies.dstSubpass = 0;
  after_copies.srcStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
  after_copies.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  after_copies.dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
  after_copies.dstAccessMask =
      VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
  VkRenderPassCreateInfo info{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
  info.attachmentCount = 1;
  info.pAttachments = &colour;
  info.subpassCount = 1;
  info.pSubpasses = &subpass;
  info.dependencyCount = 1;
  info.pDependencies = &after_copies;
  return gpu::check(vkCreateRenderPass(ctx_.device(), &info, nullptr, &render_pass_),
                    "vkCreateRenderPass");
}

void UiRenderer::destroy_framebuffers() {
  for (VkFramebuffer f : framebuffers_)
    if (f) vkDestroyFramebuffer(ctx_.device(), f, nullptr);
  framebuffers_.clear();
}

core::Status UiRenderer::ensure_framebuffers(const platform::Window::Target& target) {
  if (target.generation != framebuffer_generation_) {  // the swapchain was remade
    vkQueueWaitIdle(ctx_.queue());
    destroy_framebuffers();
    framebuffer_generation_ = target.generation;
  }
  if (target.format != format_)
    return make_error("the editor window's swapchain changed its format");
  if (framebuffers_.size() <= target.index) framebuffers_.resize(target.index + 1, VK_NULL_HANDLE);
  if (framebuffers_[target.index]) return core::ok_status();
  VkFramebufferCreateInfo info{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
  info.renderPass = render_pass_;
  info.attachmentCount = 1;
  info.pAttachments = &target.view;
  info.width = target.extent.width;
  info.height = target.extent.height;
  info.layers = 1;
  return gpu::check(
      vkCreateFramebuffer(ctx_.device(), &info, nullptr, &framebuffers_[target.index]),
      "vkCreateFramebuffer");
}

void UiRenderer::new_frame() {
  ImGui_ImplVulkan_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
}

core::Status UiRenderer::draw(const image::Image& picture, uint64_t picture_version,
                              PixelRect where) {
  ImGui::Render();
  ImDrawData* draw_data = ImGui::GetDrawData();
  auto acquired = window_.acquire();
  if (!acquired) return acquired.error();
  if (!acquired.value()) return core::ok_status();  // minimised or remade: the next frame draws
  const platform::Window::Target target = *acquired.value();
  if (auto s = ensure_framebuffers(target); !s) return s;
  // The viewport's rectangle, inside the window.
  where.width = std::clamp(where.width, 0, int(target.extent.width) - std::max(where.x, 0));
  where.height = std::clamp(where.height, 0, int(target.extent.height) - std::max(where.y, 0));
  where.x = std::max(where.x, 0);
  where.y = std::max(where.y, 0);
  const bool has_picture = where.width > 0 && where.height > 0 && !picture.empty();
  const bool staged = picture_version == staged_version_ && where.x == staged_rect_.x &&
                      where.y == staged_rect_.y && where.width == staged_rect_.width &&
                      where.height == staged_rect_.height;
  if (has_picture && !staged) {
    staged_version_ = picture_version;
    staged_rect_ = where;
    // The staging buffer is free: the last frame's present waited for its copy.
    if (auto s = platform::stage_fitted(ctx_, staging_, picture, where.width, where.height,
                                        target.format);
        !s)
      return s;
  }
  return window_.present(target, [&](VkCommandBuffer cmd) {
    VkImageMemoryBarrier barrier{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
    barrier.srcAccessMask = 0;
    barrier.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    barrier.oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    barrier.newLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
    barrier.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    barrier.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    barrier.image = target.image;
    barrier.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0,
                         nullptr, 0, nullptr, 1, &barrier);
    const VkClearColorValue background = {{0.06f, 0.06f, 0.07f, 1.0f}};
    vkCmdClearColorImage(cmd, target.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, &background, 1,
                         &barrier.subresourceRange);
    if (has_picture) {
      VkImageMemoryBarrier cleared = barrier;  // the clear before the copy over it
      cleared.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
      cleared.oldLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
      vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0,
                           0, nullptr, 0, nullptr, 1, &cleared);
      VkBufferImageCopy region{};
      region.bufferRowLength = uint32_t(where.width);
      region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
      region.imageOffset = {where.x, where.y, 0};
      region.imageExtent = {uint32_t(where.width), uint32_t(where.height), 1};
      vkCmdCopyBufferToImage(cmd, staging_.handle(), target.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1,
                             &region);
    }
    VkRenderPassBeginInfo begin{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
    begin.renderPass = render_pass_;
    begin.framebuffer = framebuffers_[target.index];
    begin.renderArea = {{0, 0}, target.extent};
    vkCmdBeginRenderPass(cmd, &begin, VK_SUBPASS_CONTENTS_INLINE);
    ImGui_ImplVulkan_RenderDrawData(draw_data, cmd);
    vkCmdEndRenderPass(cmd);
  });
}

}  // namespace mrfs::editor
