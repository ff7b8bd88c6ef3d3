#include "engine/image/exr_io.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <thread>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDoubleAttribute.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfInputPart.h>
#include <OpenEXR/ImfMultiPartInputFile.h>
#include <OpenEXR/ImfMultiPartOutputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfOutputPart.h>
#include <OpenEXR/ImfPartType.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfThreading.h>
#include <Imath/half.h>

#include "engine/core/file_io.h"

namespace mrfs::image {
namespace fs = std::filesystem;
using core::make_error;

std::vector<std::string> default_channel_names(int channels) {
  switch (channels) {
    case 1:
      return {"Y"};
    case 2:
      return {"Y", "A"};
    case 3:
      return {"R", "G", "B"};
    default:
      return {"R", "G", "B", "A"};
  }
}

namespace {
constexpr const char* focus_attribute = "focus_D";

// OpenEXR compresses and decompresses blocks of scan lines on its own thread pool.
void use_all_cores() {
  static std::once_flag once;
  std::call_once(once, [] {
    Imf::setGlobalThreadCount(int(std::max(1u, std::thread::hardware_concurrency())));
  });
}

Imf::PixelType pixel_type(ExrChannelType type) {
  switch (type) {
    case ExrChannelType::half: return Imf::HALF;
    case ExrChannelType::uint32: return Imf::UINT;
    default: return Imf::FLOAT;
  }
}

ExrChannelType channel_type(Imf::PixelType type) {
  return type == Imf::HALF ? ExrChannelType::half
         : type == Imf::UINT ? ExrChannelType::uint32
                             : ExrChannelType::float32;
}

Imf::Header make_header(const Image& image, const std::vector<std::string>& names,
                        const ExrAttributes& attributes, const ExrStorage& storage = {}) {
  use_all_cores();
  const std::vector<ExrChannelType>& types = storage.channel_types;
  Imf::Header header(image.width, image.height);
  header.compression() =
      storage.compression == ExrCompression::piz ? Imf::PIZ_COMPRESSION : Imf::ZIP_COMPRESSION;
  header.zipCompressionLevel() = 4;  // zlib's default of 6 costs twice the time for ~3% size
  for (size_t c = 0; c < names.size(); ++c)
    header.channels().insert(
        names[c], Imf::Channel(types.empty() ? Imf::FLOAT : pixel_type(types[c])));
  for (const auto& [key, value] : attributes) header.insert(key, Imf::StringAttribute(value));
  return header;
}

Imf::FrameBuffer frame_buffer_for(Image& image, const std::vector<std::string>& names,
                                  int min_x = 0, int min_y = 0) {
  Imf::FrameBuffer fb;
  const size_t x_stride = sizeof(float) * image.channels;
  const size_t y_stride = x_stride * image.width;
  for (size_t c = 0; c < names.size(); ++c) {
    // OpenEXR addresses pixels by data-window coordinates, so offset the base pointer.
    char* base = reinterpret_cast<char*>(image.pixels.data() + c) -
                 ptrdiff_t(min_x) * ptrdiff_t(x_stride) - ptrdiff_t(min_y) * ptrdiff_t(y_stride);
    fb.insert(names[c], Imf::Slice(Imf::FLOAT, base, x_stride, y_stride));
  }
  return fb;
}

// An output file takes each channel from a slice of its own pixel type (it does not convert
// as reading does): half and unsigned int channels are converted into planes of their type.
struct ConvertedPlanes {
  std::vector<std::vector<Imath::half>> halves;
  std::vector<std::vector<uint32_t>> uints;
};

Imf::FrameBuffer converted_frame_buffer(const Image& image, const std::vector<std::string>& names,
                                        const std::vector<ExrChannelType>& types,
                                        ConvertedPlanes& planes) {
  Imf::FrameBuffer fb;
  const size_t n = size_t(image.width) * size_t(image.height);
  planes.halves.reserve(names.size());
  planes.uints.reserve(names.size());
  for (size_t c = 0; c < names.size(); ++c) {
    const float* first = image.pixels.data() + c;
    const size_t step = size_t(image.channels);
    if (types[c] == ExrChannelType::half) {
      auto& plane = planes.halves.emplace_back(n);
      for (size_t i = 0; i < n; ++i) plane[i] = Imath::half(first[i * step]);
      fb.insert(names[c], Imf::Slice(Imf::HALF, reinterpret_cast<char*>(plane.data()),
                                     sizeof(Imath::half), sizeof(Imath::half) * image.width));
    } else if (types[c] == ExrChannelType::uint32) {
      auto& plane = planes.uints.emplace_back(n);
      for (size_t i = 0; i < n; ++i) {
        const float v = first[i * step];
        plane[i] = v > 0 && v < 4294967040.0f ? uint32_t(v) : v > 0 ? UINT32_MAX : 0;
      }
      fb.insert(names[c], Imf::Slice(Imf::UINT, reinterpret_cast<char*>(plane.data()),
                                     sizeof(uint32_t), sizeof(uint32_t) * image.width));
    } else {
      fb.insert(names[c], Imf::Slice(Imf::FLOAT, const_cast<char*>(reinterpret_cast<const char*>(first)),
                                     sizeof(float) * step, sizeof(float) * step * image.width));
    }
  }
  return fb;
}

std::vector<std::string> ordered_channels(const Imf::ChannelList& list) {
  std::vector<std::string> names;
  for (const char* rgba : {"R", "G", "B", "A"})
    if (list.findChannel(rgba)) names.push_back(rgba);
  for (auto it = list.begin(); it != list.end(); ++it) {
    std::string n = it.name();
    if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
  }
  return names;
}

core::Result<ExrImage> read_part(const Imf::Header& header,
                                 const std::function<void(Imf::FrameBuffer&, int, int)>& read,
                                 const fs::path& path) {
  const Imath::Box2i dw = header.dataWindow();
  const long width = long(dw.max.x) - dw.min.x + 1;
  const long height = long(dw.max.y) - dw.min.y + 1;
  if (width <= 0 || height <= 0 || width > 65536 || height > 65536)
    return make_error(path.string() + ": dataWindow has an unusable size");
  ExrImage out;
  out.channel_names = ordered_channels(header.channels());
  if (out.channel_names.empty()) return make_error(path.string() + ": no channels");
  out.image = Image(int(width), int(height), int(out.channel_names.size()));
  for (const std::string& n : out.channel_names)
    out.channel_types.push_back(channel_type(header.channels().findChannel(n)->type));
  for (auto it = header.begin(); it != header.end(); ++it)
    if (auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute()))
      out.attributes[it.name()] = s->value();
  Imf::FrameBuffer fb = frame_buffer_for(out.image, out.channel_names, dw.min.x, dw.min.y);
  read(fb, dw.min.y, dw.max.y);
  return out;
}
}  // namespace

core::Status write_exr(const fs::path& path, const Image& image,
                       const std::vector<std::string>& channel_names,
                       const ExrAttributes& attributes, const ExrStorage& storage) {
  const std::vector<ExrChannelType>& channel_types = storage.channel_types;
  const auto names = channel_names.empty() ? default_channel_names(image.channels) : channel_names;
  if (int(names.size()) != image.channels)
    return make_error(path.string() + ": channel names do not match the image's channels");
  if (!channel_types.empty() && channel_types.size() != names.size())
    return make_error(path.string() + ": channel types do not match the image's channels");
  return core::write_atomically(path, [&](const fs::path& temp) -> core::Status {
    try {
      Imf::OutputFile file(temp.c_str(), make_header(image, names, attributes, storage));
      Image& pixels = const_cast<Image&>(image);  // OpenEXR's Slice takes char*; only read here
      ConvertedPlanes planes;
      file.setFrameBuffer(channel_types.empty() ? frame_buffer_for(pixels, names)
                                                : converted_frame_buffer(image, names,
                                                                         channel_types, planes));
      file.writePixels(image.height);
    } catch (const std::exception& e) {
      return make_error(path.string() + ": EXR write failed: " + e.what());
    }
    return core::ok_status();
  });
}

namespace {
// The sizes of OpenEXR's attribute types whose values it reads without their size field.
const std::map<std::string, uint32_t> fixed_sizes = {
    {"box2i", 16},      {"box2f", 16},   {"compression", 1}, {"lineOrder", 1}, {"envmap", 1},
    {"deepImageState", 1}, {"float", 4}, {"double", 8},      {"int", 4},       {"rational", 8},
    {"v2i", 8},         {"v2f", 8},      {"v2d", 16},        {"v3i", 12},      {"v3f", 12},
    {"v3d", 24},        {"m33f", 36},    {"m33d", 72},       {"m44f", 64},     {"m44d", 128},
    {"chromaticities", 32}, {"keycode", 28}, {"timecode", 8}, {"tiledesc", 9}};

int32_t int32_at(const std::string& bytes, size_t i) {  // little endian
  return int32_t(uint32_t(uint8_t(bytes[i])) | uint32_t(uint8_t(bytes[i + 1])) << 8 |
                 uint32_t(uint8_t(bytes[i + 2])) << 16 | uint32_t(uint8_t(bytes[i + 3])) << 24);
}

// What a part's header says of its size.
struct PartShape {
  long width = 0, height = 0, channels = 0;
};

// Whether the value of an attribute whose reading OpenEXR does not bound by its size is
// consistent with that size (preview, channel list), and the part's shape from it.
core::Status check_value(const std::string& name, const std::string& type,
                         const std::string& value, PartShape& shape, const fs::path& path) {
  if (type == "preview") {  // width, height, then RGBA bytes: OpenEXR reads by the former
    const uint64_t pixels =
        value.size() < 8 ? 0 : uint64_t(uint32_t(int32_at(value, 0))) * uint32_t(int32_at(value, 4));
    if (value.size() < 8 || pixels * 4 + 8 != value.size())
      return make_error(path.string() + ": the preview image's size does not match its bytes");
  } else if (name == "dataWindow") {
    shape.width = long(int32_at(value, 8)) - int32_at(value, 0) + 1;
    shape.height = long(int32_at(value, 12)) - int32_at(value, 4) + 1;
  } else {  // a channel list: entries of name, \0 and 16 bytes, up to an empty name
    size_t i = 0;
    while (i < value.size() && value[i] != '\0') {
      const size_t end = value.find('\0', i);
      if (end == std::string::npos) break;
      i = end + 17;
      if (name == "channels") ++shape.channels;
    }
    if (i + 1 != value.size() || value[i] != '\0')
      return make_error(path.string() + ": header attribute \"" + name +
                        "\": the channel list does not end where its size says");
  }
  return core::ok_status();
}

// OpenEXR allocates what a header claims before it reads a pixel: a 1 KB file could claim a
// 4 GiB string attribute, or a data window whose offset table and line buffers take GiBs (the
// fuzzer found both). So the headers are walked here first: an attribute that claims more bytes
// than the file has left, and a part over the limits, are refused before OpenEXR sees the file.
core::Status check_header(const fs::path& path, const ExrLimits& limits) {
  std::ifstream in(path, std::ios::binary);
  std::error_code ec;
  const uintmax_t file_bytes = fs::file_size(path, ec);
  uint8_t start[8] = {};
  if (!in.read(reinterpret_cast<char*>(start), 8) || ec)
    return make_error(path.string() + ": not an EXR file (shorter than its magic number)");
  const bool multipart = start[5] & 0x10;  // version flags, bit 12
  const size_t max_name = (start[5] & 0x04) ? 255 : 31;  // long names, bit 10
  auto read_name = [&](std::string& out) {
    out.clear();
    for (char c; in.get(c);) {
      if (c == '\0') return true;
      if (out.size() == max_name) return false;
      out += c;
    }
    return false;
  };
  for (int part = 0;; ++part) {
    std::string name, type;
    int attributes = 0;
    PartShape shape;
    for (;; ++attributes) {
      if (!read_name(name)) return make_error(path.string() + ": header " + std::to_string(part) +
                                              ": an attribute name is unterminated or too long");
      if (name.empty()) break;  // the end of this header
      std::string size_bytes(4, '\0');
      if (!read_name(type) || !in.read(size_bytes.data(), 4))
        return make_error(path.string() + ": header attribute \"" + name + "\" is cut off");
      const uint32_t size = uint32_t(int32_at(size_bytes, 0));
      const uintmax_t at = uintmax_t(in.tellg());
      if (size > file_bytes - std::min(at, file_bytes))
        return make_error(path.string() + ": header attribute \"" + name + "\" claims " +
                          std::to_string(size) + " bytes, more than the file has left");
      // OpenEXR reads a value of a fixed-size type by its type, not by the size the file
      // gives: a size that differs would make it read the following bytes as other attributes
      // than this walk sees (the fuzzer found a lineOrder of 37 bytes hiding a 2 GiB string).
      const auto fixed = fixed_sizes.find(type);
      if (fixed != fixed_sizes.end() && size != fixed->second)
        return make_error(path.string() + ": header attribute \"" + name + "\" of type " + type +
                          " has " + std::to_string(size) + " bytes, not " +
                          std::to_string(fixed->second));
      if (type == "preview" || (name == "dataWindow" && type == "box2i") || type == "chlist") {
        std::string value(size, '\0');
        if (!in.read(value.data(), std::streamsize(size)))
          return make_error(path.string() + ": header attribute \"" + name + "\" is cut off");
        if (auto st = check_value(name, type, value, shape, path); !st) return st;
      } else {
        in.seekg(std::streamoff(size), std::ios::cur);
      }
    }
    if (multipart && attributes == 0) return core::ok_status();  // the end of the headers
    const auto [width, height, channels] = shape;
    if (width <= 0 || height <= 0 || width > 65536 || height > 65536)
      return make_error(path.string() + ": header " + std::to_string(part) +
                        ": dataWindow missing or of an unusable size");
    if (width * height > limits.max_pixels || channels > limits.max_channels)
      return make_error(path.string() + ": " + std::to_string(width) + "x" +
                        std::to_string(height) + " with " + std::to_string(channels) +
                        " channels is over the limit of " + std::to_string(limits.max_pixels) +
                        " pixels and " + std::to_string(limits.max_channels) + " channels");
    if (!multipart) return core::ok_status();
  }
}
}  // namespace

core::Result<ExrImage> read_exr(const fs::path& path, const ExrLimits& limits) {
  if (!core::is_file(path)) return make_error(path.string() + ": no such EXR file");
  if (auto s = check_header(path, limits); !s) return s.error();
  use_all_cores();
  try {
    Imf::InputFile file(path.c_str());
    return read_part(
        file.header(),
        [&](Imf::FrameBuffer& fb, int y0, int y1) {
          file.setFrameBuffer(fb);
          file.readPixels(y0, y1);
        },
        path);
  } catch (const std::exception& e) {
    return make_error(path.string() + ": not a readable EXR file: " + e.what());
  }
}

core::Status write_exr_stack(const fs::path& path, const FocalStack& stack,
                             const ExrAttributes& attributes) {
  if (stack.images.empty() || stack.images.size() != stack.focus_D.size())
    return make_error(path.string() + ": focal stack needs one focus distance per image");
  return core::write_atomically(path, [&](const fs::path& temp) -> core::Status {
    try {
      std::vector<Imf::Header> headers;
      for (size_t i = 0; i < stack.size(); ++i) {
        const Image& img = stack.images[i];
        Imf::Header h = make_header(img, default_channel_names(img.channels), attributes);
        char name[32];
        std::snprintf(name, sizeof name, "focal_%02zu", i);
        h.setName(name);
        h.setType(Imf::SCANLINEIMAGE);
        h.insert(focus_attribute, Imf::DoubleAttribute(stack.focus_D[i]));
        headers.push_back(h);
      }
      Imf::MultiPartOutputFile file(temp.c_str(), headers.data(), int(headers.size()));
      for (size_t i = 0; i < stack.size(); ++i) {
        Imf::OutputPart part(file, int(i));
        Image& pixels = const_cast<Image&>(stack.images[i]);
        part.setFrameBuffer(frame_buffer_for(pixels, default_channel_names(pixels.channels)));
        part.writePixels(pixels.height);
      }
    } catch (const std::exception& e) {
      return make_error(path.string() + ": EXR stack write failed: " + e.what());
    }
    return core::ok_status();
  });
}

core::Result<FocalStack> read_exr_stack(const fs::path& path, const ExrLimits& limits) {
  if (!core::is_file(path)) return make_error(path.string() + ": no such EXR file");
  try {
    if (auto s = check_header(path, limits); !s) return s.error();
    Imf::MultiPartInputFile file(path.c_str());
    FocalStack stack;
    for (int p = 0; p < file.parts(); ++p) {
      const Imf::Header& header = file.header(p);
      const auto* focus = header.findTypedAttribute<Imf::DoubleAttribute>(focus_attribute);
      if (!focus)
        return make_error(path.string() + ": part " + std::to_string(p) + " has no focus_D");
      Imf::InputPart part(file, p);
      auto img = read_part(
          header,
          [&](Imf::FrameBuffer& fb, int y0, int y1) {
            part.setFrameBuffer(fb);
            part.readPixels(y0, y1);
          },
          path);
      if (!img) return img.error();
      stack.images.push_back(std::move(img.value().image));
      stack.focus_D.push_back(focus->value());
    }
    return stack;
  } catch (const std::exception& e) {
    return make_error(path.string() + ": not a readable multi-part EXR file: " + e.what());
  }
}

}  // namespace mrfs::image
