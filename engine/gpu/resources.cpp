#include "engine/gpu/resources.h"

#include <glm/gtc/packing.hpp>

#include <atomic>
#include <cmath>
#include <cstring>
#include <utility>
#include <vector>

namespace mrfs::gpu {
using core::make_error;

namespace {
std::atomic<uint64_t> allocated_bytes{0};
std::atomic<uint64_t> peak_allocated_bytes{0};

void count_allocation(VkDeviceSize bytes) {
  const uint64_t now = allocated_bytes += bytes;
  uint64_t peak = peak_allocated_bytes.load();
  while (now > peak && !peak_allocated_bytes.compare_exchange_weak(peak, now)) {
  }
}

core::Result<VkDeviceMemory> allocate(Context& ctx, VkMemoryRequirements req,
                                      VkMemoryPropertyFlags props) {
  const uint32_t type = ctx.find_memory_type(req.memoryTypeBits, props);
  if (type == UINT32_MAX) return make_error("no Vulkan memory type with the needed properties");
  VkMemoryAllocateInfo info{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  info.allocationSize = req.size;
  info.memoryTypeIndex = type;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  if (auto s = check(vkAllocateMemory(ctx.device(), &info, nullptr, &memory), "vkAllocateMemory");
      !s)
    return s.error();
  count_allocation(req.size);
  return memory;
}
}  // namespace

MemoryStats memory_stats() { return {allocated_bytes.load(), peak_allocated_bytes.load()}; }

void reset_peak_memory() { peak_allocated_bytes = allocated_bytes.load(); }

core::Result<Buffer> Buffer::create(Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage) {
  Buffer b;
  b.device_ = ctx.device();
  b.size_ = size;
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = size;
  info.usage = usage;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  if (auto s = check(vkCreateBuffer(b.device_, &info, nullptr, &b.buffer_), "vkCreateBuffer"); !s)
    return s.error();
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(b.device_, b.buffer_, &req);
  auto memory = allocate(
      ctx, req, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
  if (!memory) return memory.error();
  b.memory_ = memory.value();
  b.allocated_ = req.size;
  vkBindBufferMemory(b.device_, b.buffer_, b.memory_, 0);
  if (auto s =
          check(vkMapMemory(b.device_, b.memory_, 0, VK_WHOLE_SIZE, 0, &b.mapped_), "vkMapMemory");
      !s)
    return s.error();
  return b;
}

Buffer& Buffer::operator=(Buffer&& o) noexcept {
  if (this != &o) {
    release();
    device_ = std::exchange(o.device_, VK_NULL_HANDLE);
    buffer_ = std::exchange(o.buffer_, VK_NULL_HANDLE);
    memory_ = std::exchange(o.memory_, VK_NULL_HANDLE);
    size_ = std::exchange(o.size_, 0);
    allocated_ = std::exchange(o.allocated_, 0);
    mapped_ = std::exchange(o.mapped_, nullptr);
  }
  return *this;
}

Buffer::~Buffer() {
  release();
}

void Buffer::release() {
  if (!device_) return;
  if (buffer_) vkDestroyBuffer(device_, buffer_, nullptr);
  if (memory_) vkFreeMemory(device_, memory_, nullptr);
  allocated_bytes -= std::exchange(allocated_, 0);
  device_ = VK_NULL_HANDLE;
}

void Buffer::write(const void* data, size_t bytes, size_t offset) {
  MRFS_ASSERT(offset + bytes <= size_, "buffer write out of range");
  std::memcpy(static_cast<char*>(mapped_) + offset, data, bytes);
}

core::Result<BufferView> BufferView::create(Context& ctx, const Buffer& buffer, VkFormat format) {
  BufferView v;
  v.device_ = ctx.device();
  VkBufferViewCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
  info.buffer = buffer.handle();
  info.format = format;
  info.range = VK_WHOLE_SIZE;
  if (auto s = check(vkCreateBufferView(v.device_, &info, nullptr, &v.view_), "vkCreateBufferView");
      !s)
    return s.error();
  return v;
}

BufferView& BufferView::operator=(BufferView&& o) noexcept {
  if (this != &o) {
    release();
    device_ = std::exchange(o.device_, VK_NULL_HANDLE);
    view_ = std::exchange(o.view_, VK_NULL_HANDLE);
  }
  return *this;
}

BufferView::~BufferView() {
  release();
}

void BufferView::release() {
  if (!device_) return;
  if (view_) vkDestroyBufferView(device_, view_, nullptr);
  device_ = VK_NULL_HANDLE;
}

core::Result<Image2D> Image2D::create(Context& ctx, uint32_t width, uint32_t height,
                                      VkFormat format, VkImageUsageFlags usage) {
  Image2D img;
  img.device_ = ctx.device();
  img.format_ = format;
  img.width_ = width;
  img.height_ = height;
  const bool depth = format == VK_FORMAT_D32_SFLOAT;
  img.aspect_ = depth ? VK_IMAGE_ASPECT_DEPTH_BIT : VK_IMAGE_ASPECT_COLOR_BIT;
  VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
  info.imageType = VK_IMAGE_TYPE_2D;
  info.format = format;
  info.extent = {width, height, 1};
  info.mipLevels = 1;
  info.arrayLayers = 1;
  info.samples = VK_SAMPLE_COUNT_1_BIT;
  info.tiling = VK_IMAGE_TILING_OPTIMAL;
  info.usage = usage;
  info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  if (auto s = check(vkCreateImage(img.device_, &info, nullptr, &img.image_), "vkCreateImage"); !s)
    return s.error();
  VkMemoryRequirements req;
  vkGetImageMemoryRequirements(img.device_, img.image_, &req);
  auto memory = allocate(ctx, req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
  if (!memory) return memory.error();
  img.memory_ = memory.value();
  img.allocated_ = req.size;
  vkBindImageMemory(img.device_, img.image_, img.memory_, 0);
  // Images used only for transfers (staging targets) have no view.
  const VkImageUsageFlags viewable = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT |
                                     VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT |
                                     VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT;
  if (!(usage & viewable)) return img;
  VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
  view.image = img.image_;
  view.viewType = VK_IMAGE_VIEW_TYPE_2D;
  view.format = format;
  view.subresourceRange = {img.aspect_, 0, 1, 0, 1};
  if (auto s =
          check(vkCreateImageView(img.device_, &view, nullptr, &img.view_), "vkCreateImageView");
      !s)
    return s.error();
  return img;
}

Image2D& Image2D::operator=(Image2D&& o) noexcept {
  if (this != &o) {
    release();
    device_ = std::exchange(o.device_, VK_NULL_HANDLE);
    image_ = std::exchange(o.image_, VK_NULL_HANDLE);
    view_ = std::exchange(o.view_, VK_NULL_HANDLE);
    memory_ = std::exchange(o.memory_, VK_NULL_HANDLE);
    format_ = o.format_;
    aspect_ = o.aspect_;
    width_ = o.width_;
    height_ = o.height_;
    allocated_ = std::exchange(o.allocated_, 0);
  }
  return *this;
}

Image2D::~Image2D() {
  release();
}

void Image2D::release() {
  if (!device_) return;
  if (view_) vkDestroyImageView(device_, view_, nullptr);
  if (image_) vkDestroyImage(device_, image_, nullptr);
  if (memory_) vkFreeMemory(device_, memory_, nullptr);
  allocated_bytes -= std::exchange(allocated_, 0);
  device_ = VK_NULL_HANDLE;
}

int channels_of(VkFormat format) {
  switch (format) {
    case VK_FORMAT_R32_SFLOAT:
      return 1;
    case VK_FORMAT_D32_SFLOAT:
      return 1;
    case VK_FORMAT_R32G32_SFLOAT:
      return 2;
    case VK_FORMAT_R32G32B32A32_SFLOAT:
      return 4;
    case VK_FORMAT_R16G16B16A16_SFLOAT:
      return 4;
    case VK_FORMAT_R8G8B8A8_UNORM:
      return 4;
    case VK_FORMAT_R8G8B8A8_SRGB:
      return 4;
    default:
      return 0;
  }
}

namespace {
bool is_8bit(VkFormat f) {
  return f == VK_FORMAT_R8G8B8A8_UNORM || f == VK_FORMAT_R8G8B8A8_SRGB;
}

bool is_half(VkFormat f) { return f == VK_FORMAT_R16G16B16A16_SFLOAT; }

size_t texel_bytes(VkFormat f) {
  return is_8bit(f) ? 4 : (is_half(f) ? 2 : sizeof(float)) * channels_of(f);
}

}  // namespace

VkBufferImageCopy whole_image_copy(const Image2D& img) {
  VkBufferImageCopy region{};
  region.imageSubresource = {img.aspect(), 0, 0, 1};
  region.imageExtent = {img.width(), img.height(), 1};
  return region;
}

void transition(VkCommandBuffer cmd, const Image2D& image, VkImageLayout from, VkImageLayout to) {
  VkImageMemoryBarrier2 barrier{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
  barrier.srcStageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
  barrier.srcAccessMask = VK_ACCESS_2_MEMORY_WRITE_BIT;
  barrier.dstStageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
  barrier.dstAccessMask = VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT;
  barrier.oldLayout = from;
  barrier.newLayout = to;
  barrier.srcQueueFamilyIndex = barrier.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  barrier.image = image.handle();
  barrier.subresourceRange = {image.aspect(), 0, 1, 0, 1};
  VkDependencyInfo dep{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  dep.imageMemoryBarrierCount = 1;
  dep.pImageMemoryBarriers = &barrier;
  vkCmdPipelineBarrier2(cmd, &dep);
}

core::Status upload_bytes(Context& ctx, Image2D& target, std::span<const uint8_t> bytes,
                          VkImageLayout final_layout) {
  const size_t expected = size_t(target.width()) * target.height() * texel_bytes(target.format());
  if (channels_of(target.format()) == 0 || bytes.size() != expected)
    return make_error("upload: " + std::to_string(bytes.size()) + " bytes for a GPU image of " +
                      std::to_string(expected));
  auto staging = Buffer::create(ctx, bytes.size(), VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
  if (!staging) return staging.error();
  staging.value().write(bytes.data(), bytes.size());
  const VkBufferImageCopy region = whole_image_copy(target);
  return ctx.submit_and_wait([&](VkCommandBuffer cmd) {
    transition(cmd, target, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL);
    vkCmdCopyBufferToImage(cmd, staging.value().handle(), target.handle(),
                           VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    transition(cmd, target, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, final_layout);
  });
}

core::Status upload(Context& ctx, Image2D& target, const image::Image& pixels,
                    VkImageLayout final_layout) {
  const int channels = channels_of(target.format());
  if (channels == 0 || pixels.channels != channels || pixels.width != int(target.width()) ||
      pixels.height != int(target.height()))
    return make_error("upload: host image shape does not match the GPU image");
  if (is_8bit(target.format())) {
    std::vector<uint8_t> bytes(pixels.pixels.size());
    for (size_t i = 0; i < bytes.size(); ++i)
      bytes[i] = uint8_t(std::lround(std::clamp(pixels.pixels[i], 0.0f, 1.0f) * 255.0f));
    return upload_bytes(ctx, target, bytes, final_layout);
  }
  if (is_half(target.format())) {
    std::vector<uint16_t> halves(pixels.pixels.size());
    for (size_t i = 0; i < halves.size(); ++i) halves[i] = glm::packHalf1x16(pixels.pixels[i]);
    const auto* bytes = reinterpret_cast<const uint8_t*>(halves.data());
    return upload_bytes(ctx, target, {bytes, halves.size() * sizeof(uint16_t)}, final_layout);
  }
  const auto* first = reinterpret_cast<const uint8_t*>(pixels.pixels.data());
  return upload_bytes(ctx, target, {first, pixels.pixels.size() * sizeof(float)}, final_layout);
}

core::Result<image::Image> download(Context& ctx, const Image2D& source, VkImageLayout layout) {
  const int channels = channels_of(source.format());
  if (channels == 0 || is_8bit(source.format()))
    return make_error("download: only float images can be read back");
  image::Image out(int(source.width()), int(source.height()), channels);
  const size_t bytes = size_t(source.width()) * source.height() * texel_bytes(source.format());
  auto staging = Buffer::create(ctx, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  if (!staging) return staging.error();
  const VkBufferImageCopy region = whole_image_copy(source);
  auto status = ctx.submit_and_wait([&](VkCommandBuffer cmd) {
    if (layout != VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL)
      transition(cmd, source, layout, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
    vkCmdCopyImageToBuffer(cmd, source.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                           staging.value().handle(), 1, &region);
    if (layout != VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL)
      transition(cmd, source, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, layout);
  });
  if (!status) return status.error();
  if (is_half(source.format())) {
    const auto* halves = static_cast<const uint16_t*>(staging.value().mapped());
    for (size_t i = 0; i < out.pixels.size(); ++i) out.pixels[i] = glm::unpackHalf1x16(halves[i]);
  } else {
    std::memcpy(out.pixels.data(), staging.value().mapped(), bytes);
  }
  return out;
}

}  // namespace mrfs::gpu
