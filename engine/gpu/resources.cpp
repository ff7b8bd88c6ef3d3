#include "engine/gpu/resources.h"

#include <glm/gtc/packing.hpp>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include <algorithm>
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
  auto staging = ctx.staging_buffer(bytes.size());
  if (!staging) return staging.error();
  staging.value()->write(bytes.data(), bytes.size());
  const VkBufferImageCopy region = whole_image_copy(target);
  return ctx.submit_and_wait([&](VkCommandBuffer cmd) {
    transition(cmd, target, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL);
    vkCmdCopyBufferToImage(cmd, staging.value()->handle(), target.handle(),
                           VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    transition(cmd, target, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, final_layout);
  });
}

core::Result<Buffer*> Context::staging_buffer(VkDeviceSize bytes) {
  if (!staging_ || staging_->size() < bytes) {
    staging_.reset();  // freed before its successor is made: both can be a stack's size
    auto buffer = Buffer::create(
        *this, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    if (!buffer) return buffer.error();
    staging_ = std::make_unique<Buffer>(std::move(buffer.value()));
  }
  return staging_.get();
}

namespace {
// Writes `count` values as texels of `format` (floats, halves or 8-bit) at `texels`.
void encode_texels(VkFormat format, const float* values, size_t count, uint8_t* texels) {
  if (is_8bit(format)) {
    for (size_t i = 0; i < count; ++i)
      texels[i] = uint8_t(std::lround(std::clamp(values[i], 0.0f, 1.0f) * 255.0f));
  } else if (is_half(format)) {
    auto* halves = reinterpret_cast<uint16_t*>(texels);
    for (size_t i = 0; i < count; ++i) halves[i] = glm::packHalf1x16(values[i]);
  } else {
    std::memcpy(texels, values, count * sizeof(float));
  }
}

// Half floats to floats with the CPU's F16C instructions, eight at a time: exact, as the
// software conversion is, and an order of magnitude faster (a 7-image stack at 1024x602 is
// 17 M halves).
#if defined(__x86_64__)
__attribute__((target("avx,f16c"))) void halves_to_floats_f16c(const uint16_t* halves,
                                                               size_t count, float* values) {
  size_t i = 0;
  for (; i + 8 <= count; i += 8) {
    const __m128i eight = _mm_loadu_si128(reinterpret_cast<const __m128i*>(halves + i));
    _mm256_storeu_ps(values + i, _mm256_cvtph_ps(eight));
  }
  for (; i < count; ++i) values[i] = glm::unpackHalf1x16(halves[i]);
}
#endif

// Reads `count` values from texels of a float or half `format`.
void decode_texels(VkFormat format, const uint8_t* texels, size_t count, float* values) {
  if (is_half(format)) {
    halves_to_floats(reinterpret_cast<const uint16_t*>(texels), count, values);
  } else {
    std::memcpy(values, texels, count * sizeof(float));
  }
}

core::Status check_cells(const Image2D& atlas, AtlasCells c, const char* what) {
  const int rows = c.columns < 1 ? 0 : (c.count + c.columns - 1) / c.columns;
  if (c.count < 1 || c.columns < 1 || c.width < 1 || c.height < 1 ||
      int64_t(std::min(c.count, c.columns)) * c.width > int64_t(atlas.width()) ||
      int64_t(rows) * c.height > int64_t(atlas.height()))
    return make_error(std::string(what) + ": " + std::to_string(c.count) + " cells of " +
                      std::to_string(c.width) + "x" + std::to_string(c.height) + ", " +
                      std::to_string(c.columns) + " a row, do not fit a GPU image of " +
                      std::to_string(atlas.width()) + "x" + std::to_string(atlas.height()));
  return core::ok_status();
}

// Cell i's copy region: its texels lie tightly packed in the staging buffer, cell after cell.
VkBufferImageCopy cell_copy(const Image2D& atlas, AtlasCells c, int i) {
  VkBufferImageCopy region{};
  region.bufferOffset = VkDeviceSize(i) * c.width * c.height * texel_bytes(atlas.format());
  region.imageSubresource = {atlas.aspect(), 0, 0, 1};
  region.imageOffset = {(i % c.columns) * c.width, (i / c.columns) * c.height, 0};
  region.imageExtent = {uint32_t(c.width), uint32_t(c.height), 1};
  return region;
}
}  // namespace

void halves_to_floats(const uint16_t* halves, size_t count, float* values) {
#if defined(__x86_64__)
  static const bool f16c = __builtin_cpu_supports("f16c");
  if (f16c) return halves_to_floats_f16c(halves, count, values);
#endif
  for (size_t i = 0; i < count; ++i) values[i] = glm::unpackHalf1x16(halves[i]);
}

core::Status upload(Context& ctx, Image2D& target, const image::Image& pixels,
                    VkImageLayout final_layout) {
  const int channels = channels_of(target.format());
  if (channels == 0 || pixels.channels != channels || pixels.width != int(target.width()) ||
      pixels.height != int(target.height()))
    return make_error("upload: host image shape does not match the GPU image");
  return upload_atlas(ctx, target, {&pixels, 1}, 1, final_layout);
}

core::Status upload_atlas(Context& ctx, Image2D& target, std::span<const image::Image> images,
                          int columns, VkImageLayout final_layout) {
  const int channels = channels_of(target.format());
  if (channels == 0) return make_error("upload: the GPU image's format is not one the host writes");
  if (images.empty()) return make_error("upload: no images");
  const AtlasCells cells{int(images.size()), columns, images[0].width, images[0].height};
  for (const image::Image& img : images)
    if (img.width != cells.width || img.height != cells.height || img.channels < 1)
      return make_error("upload: the images of an atlas must all be " +
                        std::to_string(cells.width) + "x" + std::to_string(cells.height));
  if (auto s = check_cells(target, cells, "upload"); !s) return s;
  const size_t texel = texel_bytes(target.format());
  const size_t cell_bytes = size_t(cells.width) * cells.height * texel;
  auto staging = ctx.staging_buffer(cell_bytes * images.size());
  if (!staging) return staging.error();
  auto* texels = static_cast<uint8_t*>(staging.value()->mapped());
  std::vector<float> row(size_t(cells.width) * channels);
  std::vector<VkBufferImageCopy> regions;
  for (int i = 0; i < cells.count; ++i) {
    const image::Image& img = images[size_t(i)];
    for (int y = 0; y < cells.height; ++y) {
      image::convert_pixels(&img.pixels[img.index(0, y, 0)], img.channels, row.data(), channels,
                            size_t(cells.width));
      encode_texels(target.format(), row.data(), row.size(),
                    texels + size_t(i) * cell_bytes + size_t(y) * cells.width * texel);
    }
    regions.push_back(cell_copy(target, cells, i));
  }
  return ctx.submit_and_wait([&](VkCommandBuffer cmd) {
    transition(cmd, target, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL);
    vkCmdCopyBufferToImage(cmd, staging.value()->handle(), target.handle(),
                           VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, uint32_t(regions.size()),
                           regions.data());
    transition(cmd, target, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, final_layout);
  });
}

core::Result<image::Image> download(Context& ctx, const Image2D& source, VkImageLayout layout) {
  auto images = download_atlas(ctx, source, layout,
                               {1, 1, int(source.width()), int(source.height())},
                               channels_of(source.format()));
  if (!images) return images.error();
  return std::move(images.value()[0]);
}

core::Result<std::vector<image::Image>> download_atlas(Context& ctx, const Image2D& source,
                                                       VkImageLayout layout, AtlasCells cells,
                                                       int channels) {
  const int texel_channels = channels_of(source.format());
  if (texel_channels == 0 || is_8bit(source.format()))
    return make_error("download: only float images can be read back");
  if (channels < 1 || channels > 4)
    return make_error("download: " + std::to_string(channels) + " channels asked for");
  if (auto s = check_cells(source, cells, "download"); !s) return s.error();
  const size_t texel = texel_bytes(source.format());
  const size_t cell_bytes = size_t(cells.width) * cells.height * texel;
  auto staging = ctx.staging_buffer(cell_bytes * size_t(cells.count));
  if (!staging) return staging.error();
  std::vector<VkBufferImageCopy> regions;
  for (int i = 0; i < cells.count; ++i) regions.push_back(cell_copy(source, cells, i));
  auto status = ctx.submit_and_wait([&](VkCommandBuffer cmd) {
    if (layout != VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL)
      transition(cmd, source, layout, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
    vkCmdCopyImageToBuffer(cmd, source.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                           staging.value()->handle(), uint32_t(regions.size()), regions.data());
    if (layout != VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL)
      transition(cmd, source, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, layout);
  });
  if (!status) return status.error();
  const auto* texels = static_cast<const uint8_t*>(staging.value()->mapped());
  std::vector<float> row(size_t(cells.width) * texel_channels);
  std::vector<image::Image> out;
  for (int i = 0; i < cells.count; ++i) {
    image::Image img(cells.width, cells.height, channels);
    for (int y = 0; y < cells.height; ++y) {
      decode_texels(source.format(),
                    texels + size_t(i) * cell_bytes + size_t(y) * cells.width * texel, row.size(),
                    row.data());
      image::convert_pixels(row.data(), texel_channels, &img.pixels[img.index(0, y, 0)],
                            channels, size_t(cells.width));
    }
    out.push_back(std::move(img));
  }
  return out;
}

}  // namespace mrfs::gpu
