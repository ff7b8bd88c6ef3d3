#include "engine/image/image.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>

namespace mrfs::image {

namespace {
// Output pixel centre x maps to source coordinate (x + 0.5) * scale + offset - 0.5.
Image resample(const Image& src, int width, int height, float sx, float sy, float ox, float oy) {
  MRFS_ASSERT(!src.empty() && width > 0 && height > 0, "resize of an empty image");
  Image out(width, height, src.channels);
  for (int y = 0; y < height; ++y) {
    const float fy = std::clamp((y + 0.5f) * sy + oy - 0.5f, 0.0f, float(src.height - 1));
    const int y0 = int(fy);
    const int y1 = std::min(y0 + 1, src.height - 1);
    const float ty = fy - y0;
    for (int x = 0; x < width; ++x) {
      const float fx = std::clamp((x + 0.5f) * sx + ox - 0.5f, 0.0f, float(src.width - 1));
      const int x0 = int(fx);
      const int x1 = std::min(x0 + 1, src.width - 1);
      const float tx = fx - x0;
      for (int c = 0; c < src.channels; ++c) {
        const float top = src.at(x0, y0, c) * (1 - tx) + src.at(x1, y0, c) * tx;
        const float bottom = src.at(x0, y1, c) * (1 - tx) + src.at(x1, y1, c) * tx;
        out.at(x, y, c) = top * (1 - ty) + bottom * ty;
      }
    }
  }
  return out;
}
}  // namespace

Image resize_bilinear(const Image& src, int width, int height) {
  return resample(src, width, height, float(src.width) / width, float(src.height) / height, 0, 0);
}

Image resize_cover(const Image& src, int width, int height) {
  const float scale = std::min(float(src.width) / width, float(src.height) / height);
  return resample(src, width, height, scale, scale, 0.5f * (src.width - scale * width),
                  0.5f * (src.height - scale * height));
}

Image resize_cover_rgb(const Image& src, int width, int height) {
  if (src.width == width && src.height == height) return to_rgb(src);
  Image resized = resize_cover(src, width, height);
  if (resized.channels == 3) return resized;
  return to_rgb(resized);
}

void convert_pixels(const float* in, int in_channels, float* out, int out_channels,
                    size_t count) {
  if (in_channels == out_channels) {
    std::copy(in, in + count * size_t(in_channels), out);
    return;
  }
  // The GPU's RGBA to RGB and back, a loop the compiler vectorizes (the general one below, with
  // its per-channel choices, runs at a quarter of the speed on a frame's stacks).
  if (in_channels == 4 && out_channels == 3) {
    for (size_t i = 0; i < count; ++i)
      for (int c = 0; c < 3; ++c) out[3 * i + c] = in[4 * i + c];
    return;
  }
  if (in_channels == 3 && out_channels == 4) {
    for (size_t i = 0; i < count; ++i) {
      for (int c = 0; c < 3; ++c) out[4 * i + c] = in[3 * i + c];
      out[4 * i + 3] = 1.0f;
    }
    return;
  }
  const bool grey_to_colour = in_channels < 3 && out_channels >= 3;
  for (size_t i = 0; i < count; ++i, in += in_channels, out += out_channels)
    for (int c = 0; c < out_channels; ++c) {
      if (grey_to_colour)
        out[c] = c < 3 ? in[0] : (in_channels == 2 ? in[1] : 1.0f);
      else if (c < in_channels)
        out[c] = in[c];
      else
        out[c] = c == 3 ? 1.0f : 0.0f;  // RGB to RGBA: opaque; else a channel it lacks
    }
}

Image with_channels(const Image& src, int channels) {
  if (src.channels == channels) return src;
  Image out(src.width, src.height, channels);
  convert_pixels(src.pixels.data(), src.channels, out.pixels.data(), channels,
                 size_t(src.width) * src.height);
  return out;
}

Image to_rgba(const Image& src) { return with_channels(src, 4); }

Image to_rgb(const Image& src) { return with_channels(src, 3); }

Image over(const Image& premultiplied, const Image& background) {
  MRFS_ASSERT(premultiplied.channels == 4 && background.channels >= 3 &&
                  background.width == premultiplied.width &&
                  background.height == premultiplied.height,
              "over: RGBA over an RGB(A) background of the same size");
  Image out(premultiplied.width, premultiplied.height, 3);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x) {
      const float a = premultiplied.at(x, y, 3);
      for (int c = 0; c < 3; ++c)
        out.at(x, y, c) = premultiplied.at(x, y, c) + (1 - a) * background.at(x, y, c);
    }
  return out;
}

Image crop(const Image& src, int x0, int y0, int w, int h) {
  MRFS_ASSERT(x0 >= 0 && y0 >= 0 && x0 + w <= src.width && y0 + h <= src.height,
              "crop: region outside the image");
  Image out(w, h, src.channels);
  for (int y = 0; y < h; ++y)
    std::copy_n(&src.pixels[(size_t(y0 + y) * src.width + x0) * src.channels],
                size_t(w) * src.channels, &out.pixels[size_t(y) * w * src.channels]);
  return out;
}

Image tile(std::span<const Image> images, int columns, int gap_px, float fill) {
  MRFS_ASSERT(!images.empty() && columns > 0, "tile: no images");
  const int w = images[0].width, h = images[0].height, channels = images[0].channels;
  const int rows = (int(images.size()) + columns - 1) / columns;
  Image out(columns * w + (columns - 1) * gap_px, rows * h + (rows - 1) * gap_px, channels, fill);
  for (size_t i = 0; i < images.size(); ++i) {
    const Image& img = images[i];
    MRFS_ASSERT(img.width == w && img.height == h && img.channels == channels,
                "tile: images of one size");
    const int x0 = int(i % size_t(columns)) * (w + gap_px),
              y0 = int(i / size_t(columns)) * (h + gap_px);
    for (int y = 0; y < h; ++y)
      std::copy_n(&img.pixels[size_t(y) * w * channels], size_t(w) * channels,
                  &out.pixels[(size_t(y0 + y) * out.width + x0) * channels]);
  }
  return out;
}

float srgb_to_linear(float v) {
  return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

float linear_to_srgb(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  return v <= 0.0031308f ? v * 12.92f : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

namespace {
uint8_t srgb8_by_formula(float linear) {
  return uint8_t(std::lround(linear_to_srgb(linear) * 255.0f));
}

// For linear_to_srgb8: the code of each 1/4096 step of [0, 1], and the least linear value of
// each code, found by bisection over the floats with the formula itself (non-negative floats
// order as their bits), so that the table gives the formula's codes exactly.
struct Srgb8Table {
  static constexpr int steps = 4096;
  std::array<uint8_t, steps + 1> step_code;
  std::array<float, 257> least;  // least[c]: the least value of code c; least[256] = above 1
};

const Srgb8Table& srgb8_table() {
  static const Srgb8Table table = [] {
    Srgb8Table t{};
    for (int k = 0; k <= Srgb8Table::steps; ++k)
      t.step_code[size_t(k)] = srgb8_by_formula(float(k) / Srgb8Table::steps);
    for (int c = 0; c < 256; ++c) {
      uint32_t lo = 0, hi = std::bit_cast<uint32_t>(1.0f);  // code(hi) = 255 >= c
      while (lo < hi) {
        const uint32_t mid = lo + (hi - lo) / 2;
        if (srgb8_by_formula(std::bit_cast<float>(mid)) >= c)
          hi = mid;
        else
          lo = mid + 1;
      }
      t.least[size_t(c)] = std::bit_cast<float>(lo);
    }
    t.least[256] = 2.0f;
    return t;
  }();
  return table;
}
}  // namespace

uint8_t linear_to_srgb8(float linear) {
  const Srgb8Table& t = srgb8_table();
  if (!(linear > 0.0f)) return 0;  // and NaN
  const float v = std::min(linear, 1.0f);
  // The step's code is at most v's; a step spans less than one code, so this moves up at most
  // once or twice.
  int code = t.step_code[size_t(v * Srgb8Table::steps)];
  while (v >= t.least[size_t(code) + 1]) ++code;
  return uint8_t(code);
}

}  // namespace mrfs::image
