// Buffers and 2D images, each with its own memory allocation. (One allocation per resource is
// plenty for the handful of resources a frame uses; a sub-allocator comes when profiles ask.)
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include <vulkan/vulkan.h>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/image/image.h"

namespace mrfs::gpu {

// A host-visible, coherent buffer: mapped for its whole life, so uploads are memcpy.
class Buffer {
 public:
  static core::Result<Buffer> create(Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage);
  Buffer() = default;
  Buffer(Buffer&& o) noexcept { *this = std::move(o); }
  Buffer& operator=(Buffer&& o) noexcept;
  ~Buffer();

  VkBuffer handle() const { return buffer_; }
  VkDeviceSize size() const { return size_; }
  void* mapped() const { return mapped_; }
  void write(const void* data, size_t bytes, size_t offset = 0);

 private:
  void release();
  VkDevice device_ = VK_NULL_HANDLE;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkDeviceSize size_ = 0;
  void* mapped_ = nullptr;
  VkDeviceSize allocated_ = 0;
};

// A typed view of a buffer, for a shader's texel buffer (samplerBuffer, imageBuffer): llvmpipe
// reads one with a gather, where it reads a storage buffer's elements lane by lane.
class BufferView {
 public:
  static core::Result<BufferView> create(Context& ctx, const Buffer& buffer, VkFormat format);
  BufferView() = default;
  BufferView(BufferView&& o) noexcept { *this = std::move(o); }
  BufferView& operator=(BufferView&& o) noexcept;
  ~BufferView();

  VkBufferView handle() const { return view_; }

 private:
  void release();
  VkDevice device_ = VK_NULL_HANDLE;
  VkBufferView view_ = VK_NULL_HANDLE;
};

class Image2D {
 public:
  static core::Result<Image2D> create(Context& ctx, uint32_t width, uint32_t height,
                                      VkFormat format, VkImageUsageFlags usage);
  Image2D() = default;
  Image2D(Image2D&& o) noexcept { *this = std::move(o); }
  Image2D& operator=(Image2D&& o) noexcept;
  ~Image2D();

  VkImage handle() const { return image_; }
  VkImageView view() const { return view_; }
  VkFormat format() const { return format_; }
  VkImageAspectFlags aspect() const { return aspect_; }
  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }

 private:
  void release();
  VkDevice device_ = VK_NULL_HANDLE;
  VkImage image_ = VK_NULL_HANDLE;
  VkImageView view_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkFormat format_ = VK_FORMAT_UNDEFINED;
  VkImageAspectFlags aspect_ = VK_IMAGE_ASPECT_COLOR_BIT;
  uint32_t width_ = 0, height_ = 0;
  VkDeviceSize allocated_ = 0;
};

// Device memory held by Buffers and Image2Ds of this process (for benchmarks' peak memory).
struct MemoryStats {
  uint64_t allocated_bytes;
  uint64_t peak_allocated_bytes;
};
MemoryStats memory_stats();
// Starts a new peak measurement from what is allocated now.
void reset_peak_memory();

// Float image formats the engine moves between host and device: R32 / RGBA32 float, and
// RGBA8 (UNORM or SRGB) for textures. The host image must have the format's channel count.
int channels_of(VkFormat format);

// The copy region between the whole image and a buffer of its texels, tightly packed.
VkBufferImageCopy whole_image_copy(const Image2D& img);

// Copies host pixels into the image and leaves it in final_layout.
core::Status upload(Context& ctx, Image2D& target, const image::Image& pixels,
                    VkImageLayout final_layout);

// Copies texels already in the image's format (e.g. RGBA8 bytes) and leaves it in final_layout.
core::Status upload_bytes(Context& ctx, Image2D& target, std::span<const uint8_t> bytes,
                          VkImageLayout final_layout);

// Copies the image (currently in `layout`, left in it) back to host pixels.
core::Result<image::Image> download(Context& ctx, const Image2D& source, VkImageLayout layout);

// Equally sized images side by side in one GPU image (an atlas): image i fills the cell at
// column i % columns, row i / columns.
struct AtlasCells {
  int count = 0;
  int columns = 1;
  int width = 0, height = 0;  // of a cell
};

// Copies each image into its cell of `target` (cells the images' size, `columns` a row),
// converted to the format's channels by image::convert_pixels, and leaves it in final_layout:
// one staging copy, without an atlas on the host.
core::Status upload_atlas(Context& ctx, Image2D& target, std::span<const image::Image> images,
                          int columns, VkImageLayout final_layout);

// The images in the cells of `source` (currently in `layout`, left in it), each converted to
// `channels` channels by image::convert_pixels, without an atlas on the host.
core::Result<std::vector<image::Image>> download_atlas(Context& ctx, const Image2D& source,
                                                       VkImageLayout layout, AtlasCells cells,
                                                       int channels);

// Half-float texels (as downloads read them) to floats, exactly: with the CPU's F16C
// instructions where it has them.
void halves_to_floats(const uint16_t* halves, size_t count, float* values);

// A whole-image layout transition with full memory dependencies, for one-off setup work
// outside the frame graph.
void transition(VkCommandBuffer cmd, const Image2D& image, VkImageLayout from, VkImageLayout to);

}  // namespace mrfs::gpu
