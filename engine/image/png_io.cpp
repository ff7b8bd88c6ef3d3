#include "engine/image/png_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <vector>

#include <stb_image.h>
#include <stb_image_write.h>

#include "engine/core/file_io.h"
#include "engine/image/samples.h"

namespace mrfs::image {
namespace fs = std::filesystem;
using core::make_error;

core::Result<Image> read_png(const fs::path& path, PngEncoding encoding, int* source_bits) {
  int w = 0, h = 0, c = 0;
  const bool sixteen = stbi_is_16_bit(path.c_str());
  void* data = sixteen ? static_cast<void*>(stbi_load_16(path.c_str(), &w, &h, &c, 0))
                       : static_cast<void*>(stbi_load(path.c_str(), &w, &h, &c, 0));
  if (!data) return make_error(path.string() + ": cannot read PNG: " + stbi_failure_reason());
  const SampleEncoding colour{sixteen ? 16 : 8,
                              encoding == PngEncoding::srgb ? Transfer::srgb : Transfer::linear};
  const SampleEncoding alpha{colour.bits, Transfer::linear};
  const std::vector<float> colour_table = decode_table(colour), alpha_table = decode_table(alpha);
  Image img(w, h, c);
  const size_t n = size_t(w) * h * c;
  for (size_t i = 0; i < n; ++i) {
    const uint32_t code =
        sixteen ? static_cast<const uint16_t*>(data)[i] : static_cast<const uint8_t*>(data)[i];
    const bool is_alpha = (c == 2 || c == 4) && (i % c == size_t(c - 1));
    img.pixels[i] = is_alpha ? alpha_table[code] : colour_table[code];
  }
  stbi_image_free(data);
  if (source_bits) *source_bits = colour.bits;
  return img;
}

namespace {
// PNG bytes from stb's callback writer, so the file itself is written atomically.
void append_bytes(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<uint8_t>*>(context);
  out->insert(out->end(), static_cast<uint8_t*>(data), static_cast<uint8_t*>(data) + size);
}

// A zlib stream of stored deflate blocks (no compression) with its Adler-32 trailer.
std::vector<uint8_t> zlib_stored(const std::vector<uint8_t>& data) {
  std::vector<uint8_t> out = {0x78, 0x01};
  size_t pos = 0;
  do {
    const size_t n = std::min<size_t>(65535, data.size() - pos);
    const bool last = pos + n == data.size();
    out.push_back(last ? 1 : 0);
    out.push_back(uint8_t(n & 0xff));
    out.push_back(uint8_t(n >> 8));
    out.push_back(uint8_t(~n & 0xff));
    out.push_back(uint8_t((~n >> 8) & 0xff));
    out.insert(out.end(), data.begin() + long(pos), data.begin() + long(pos + n));
    pos += n;
  } while (pos < data.size());
  uint32_t a = 1, b = 0;
  for (uint8_t v : data) {
    a = (a + v) % 65521;
    b = (b + a) % 65521;
  }
  const uint32_t adler = (b << 16) | a;
  for (int s = 24; s >= 0; s -= 8) out.push_back(uint8_t(adler >> s));
  return out;
}

core::Status write_bytes(const fs::path& path, const std::vector<uint8_t>& bytes) {
  return core::write_atomically(path, [&](const fs::path& temp) -> core::Status {
    std::ofstream out(temp, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    out.close();
    if (!out) return make_error(temp.string() + ": write failed");
    return core::ok_status();
  });
}
}  // namespace

core::Status write_png(const fs::path& path, const Image& image, PngEncoding encoding) {
  const int c = image.channels;
  if (c != 1 && c != 3 && c != 4)
    return make_error(path.string() + ": PNG needs 1, 3 or 4 channels");
  std::vector<uint8_t> pixels(image.pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i) {
    const bool is_alpha = c == 4 && i % 4 == 3;
    const float v = image.pixels[i];
    pixels[i] = encoding == PngEncoding::srgb && !is_alpha
                    ? linear_to_srgb8(v)
                    : static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
  }
  std::vector<uint8_t> bytes;
  // stb's deflate is slow; level 4 (of its default 8) halves the time for slightly larger files.
  stbi_write_png_compression_level = 4;
  if (!stbi_write_png_to_func(append_bytes, &bytes, image.width, image.height, c, pixels.data(),
                              image.width * c))
    return make_error(path.string() + ": PNG encoding failed");
  return write_bytes(path, bytes);
}

core::Status write_png16(const fs::path& path, const Image& image, float scale) {
  if (image.channels != 1) return make_error(path.string() + ": 16-bit PNG needs one channel");
  // stb writes only 8-bit PNGs, so this is a minimal encoder: one IDAT of stored (uncompressed)
  // deflate blocks, which every PNG reader accepts. Depth maps are small enough for that.
  std::vector<uint8_t> raw;
  raw.reserve(size_t(image.height) * (1 + 2 * image.width));
  for (int y = 0; y < image.height; ++y) {
    raw.push_back(0);  // filter: none
    for (int x = 0; x < image.width; ++x) {
      const float v = image.at(x, y, 0);
      const float scaled = std::isfinite(v) ? std::clamp(v * scale, 0.0f, 65535.0f) : 0.0f;
      const auto q = static_cast<uint16_t>(std::lround(scaled));
      raw.push_back(uint8_t(q >> 8));
      raw.push_back(uint8_t(q & 0xff));
    }
  }
  const std::vector<uint8_t> zlib = zlib_stored(raw);
  std::vector<uint8_t> bytes = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto put32 = [](std::vector<uint8_t>& b, uint32_t v) {
    for (int s = 24; s >= 0; s -= 8) b.push_back(uint8_t(v >> s));
  };
  auto chunk = [&](const char* type, const uint8_t* data, size_t size) {
    put32(bytes, uint32_t(size));
    const size_t start = bytes.size();
    bytes.insert(bytes.end(), type, type + 4);
    bytes.insert(bytes.end(), data, data + size);
    uint32_t crc = 0xffffffffu;
    for (size_t i = start; i < bytes.size(); ++i) {
      crc ^= bytes[i];
      for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    put32(bytes, crc ^ 0xffffffffu);
  };
  std::vector<uint8_t> header;
  put32(header, uint32_t(image.width));
  put32(header, uint32_t(image.height));
  header.insert(header.end(), {16, 0, 0, 0, 0});  // 16-bit, grey, deflate, adaptive, no interlace
  chunk("IHDR", header.data(), header.size());
  chunk("IDAT", zlib.data(), zlib.size());
  chunk("IEND", nullptr, 0);
  return write_bytes(path, bytes);
}

}  // namespace mrfs::image
