// PNG read/write (8-bit, and 16-bit grey for depth maps).
#pragma once

#include <filesystem>

#include "engine/core/result.h"
#include "engine/image/image.h"

namespace mrfs::image {

// How PNG values map to floats: `srgb` decodes to linear light, `raw` is value / max value.
enum class PngEncoding { srgb, raw };

// Reads 8- and 16-bit PNGs (and JPEGs, 8-bit), each value decoded by image::decode_sample;
// `source_bits`, when given, receives the file's bits per sample (8 or 16).
core::Result<Image> read_png(const std::filesystem::path& path, PngEncoding encoding,
                             int* source_bits = nullptr);

// Writes 1, 3 or 4 channels as 8-bit (alpha always raw, colour encoded as asked).
core::Status write_png(const std::filesystem::path& path, const Image& image, PngEncoding encoding);

// Writes a one-channel image as 16-bit grey, value * scale rounded and clamped to 0..65535
// (non-finite values become 0). Used for depth maps in millimetres.
core::Status write_png16(const std::filesystem::path& path, const Image& image, float scale);

}  // namespace mrfs::image
