// OpenEXR read/write: 32-bit float channels (or half / unsigned int ones, chosen per channel), string metadata attributes, one part per image,
// and multi-part files for a focal stack (one part per focal image, its focus_D attribute).
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/image/image.h"

namespace mrfs::image {

using ExrAttributes = std::map<std::string, std::string>;

// How a channel is stored in the file; in memory every channel is float. Half holds integers up
// to 2048 exactly (8-bit codes), unsigned int any 16-bit code.
enum class ExrChannelType { float32, half, uint32 };

struct ExrImage {
  Image image;
  std::vector<std::string> channel_names;  // one per image channel
  std::vector<ExrChannelType> channel_types;  // as stored in the file, one per channel
  ExrAttributes attributes;                // the string attributes of the file
};

// Channel names by default: 1 -> "Y", 3 -> "R","G","B", 4 -> "R","G","B","A".
std::vector<std::string> default_channel_names(int channels);

// Both lossless: ZIP suits float images; PIZ (wavelet + Huffman) integer codes of a camera,
// which it writes twice as fast as ZIP and a third smaller (mrfs bench capture).
enum class ExrCompression { zip, piz };

struct ExrStorage {
  // One per channel, or empty for all float32. Values written to a uint32 channel must be
  // integers >= 0 (they are truncated), to a half channel within its range.
  std::vector<ExrChannelType> channel_types;
  ExrCompression compression = ExrCompression::zip;
};

core::Status write_exr(const std::filesystem::path& path, const Image& image,
                       const std::vector<std::string>& channel_names = {},
                       const ExrAttributes& attributes = {}, const ExrStorage& storage = {});

// Reads every channel of the file (of its first part), in the file's channel order, except that
// R, G, B, A come first in that order when present.
// What a file may make the reader allocate: a header can claim any size, and what it claims is
// allocated before a pixel is read (by OpenEXR itself: its offset tables and line buffers), so
// the headers are checked against these limits, and every attribute against the file's size,
// before OpenEXR opens the file. The default (8192x8192 RGBA: 1 GiB of floats) holds any
// frame a rig records; fuzzing asks for less, to stay fast.
struct ExrLimits {
  long max_pixels = 64l << 20;
  int max_channels = 64;
};

core::Result<ExrImage> read_exr(const std::filesystem::path& path, const ExrLimits& limits = {});

core::Status write_exr_stack(const std::filesystem::path& path, const FocalStack& stack,
                             const ExrAttributes& attributes = {});
core::Result<FocalStack> read_exr_stack(const std::filesystem::path& path,
                                         const ExrLimits& limits = {});

}  // namespace mrfs::image
