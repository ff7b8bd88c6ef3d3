// OpenEXR read/write: 32-bit float channels, string metadata attributes, one part per image,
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

struct ExrImage {
  Image image;
  std::vector<std::string> channel_names;  // one per image channel
  ExrAttributes attributes;                // the string attributes of the file
};

// Channel names by default: 1 -> "Y", 3 -> "R","G","B", 4 -> "R","G","B","A".
std::vector<std::string> default_channel_names(int channels);

core::Status write_exr(const std::filesystem::path& path, const Image& image,
                       const std::vector<std::string>& channel_names = {},
                       const ExrAttributes& attributes = {});

// Reads every channel of the file (of its first part), in the file's channel order, except that
// R, G, B, A come first in that order when present.
// What a file may make the reader allocate: a header can claim any size, and what it claims is
// allocated before a pixel is read. The default (8192x8192 RGBA: 1 GiB of floats) holds any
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
