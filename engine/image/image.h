// Float images (linear light, 1-4 channels, row-major, top row first) and focal stacks.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "engine/core/result.h"

namespace mrfs::image {

struct Image {
  int width = 0;
  int height = 0;
  int channels = 4;
  std::vector<float> pixels;  // width * height * channels

  Image() = default;
  Image(int w, int h, int c, float fill = 0.0f)
      : width(w), height(h), channels(c), pixels(size_t(w) * h * c, fill) {}

  bool empty() const { return pixels.empty(); }
  size_t index(int x, int y, int c) const { return (size_t(y) * width + x) * channels + c; }
  float& at(int x, int y, int c) { return pixels[index(x, y, c)]; }
  float at(int x, int y, int c) const { return pixels[index(x, y, c)]; }
  bool same_shape(const Image& o) const {
    return width == o.width && height == o.height && channels == o.channels;
  }
};

// F images of one scene, each focused at its own distance (diopters).
struct FocalStack {
  std::vector<Image> images;
  std::vector<double> focus_D;

  size_t size() const { return images.size(); }
};

// Bilinear resample to a new size (pixel centres aligned, edges clamped).
Image resize_bilinear(const Image& src, int width, int height);

// Scales src uniformly so it covers width x height and crops the centre (bilinear): a
// background keeps its aspect ratio when the render has another one.
Image resize_cover(const Image& src, int width, int height);

// `count` pixels of in_channels floats each, written to `out` with out_channels each: a grey
// image (1 or 2 channels) as R = G = B for 3 or 4 channels; a missing alpha of RGBA is 1 (or
// the grey image's second channel); otherwise the first channels, and 0 for the ones the input
// lacks. The conversions below, and the GPU uploads and downloads, all go through it.
void convert_pixels(const float* in, int in_channels, float* out, int out_channels, size_t count);

// The image with `channels` channels, converted by convert_pixels.
Image with_channels(const Image& src, int channels);

// resize_cover, then to_rgb, in one step: an image already of that size is not resampled
// (resampling at scale 1 would give the same pixels).
Image resize_cover_rgb(const Image& src, int width, int height);

// The image as RGBA: grey is replicated to R, G, B; a missing alpha is 1; channels after the
// fourth are dropped.
Image to_rgba(const Image& src);

// Premultiplied RGBA composited "over" a background of the same size (its first three
// channels): RGB, linear.
Image over(const Image& premultiplied, const Image& background);

// The w x h region of src whose top-left corner is (x0, y0); it must lie inside src.
Image crop(const Image& src, int x0, int y0, int w, int h);

// Equally sized images laid out row by row, `columns` per row, `gap_px` apart; the gaps and any
// unfilled cells hold `fill`.
Image tile(std::span<const Image> images, int columns, int gap_px, float fill);

// The colour of an image as RGB: grey is replicated, alpha and further channels are dropped.
Image to_rgb(const Image& src);

// sRGB transfer function, per channel value in [0, 1].
float srgb_to_linear(float encoded);
float linear_to_srgb(float linear);
// The 8-bit sRGB code of a linear value (clamped to [0, 1]; NaN: 0), exactly
// lround(linear_to_srgb(linear) * 255) but from a table, without the power function (a 1024x602
// image: 3.9 -> 1.6 ms).
uint8_t linear_to_srgb8(float linear);

}  // namespace mrfs::image
