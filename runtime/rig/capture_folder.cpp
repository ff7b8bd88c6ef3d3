#include "runtime/rig/capture_folder.h"

#include <unistd.h>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <string_view>

#include <nlohmann/json.hpp>

#include "engine/core/file_io.h"
#include "engine/core/log.h"
#include "engine/core/numbers.h"
#include "engine/image/exr_io.h"
#include "engine/image/png_io.h"

namespace mrfs::rig {
namespace fs = std::filesystem;
using core::make_error;
using json = nlohmann::ordered_json;

namespace {
constexpr const char* metadata_name = "capture.json";

std::string metadata_text(const Capture& c) {
  json frames = json::array();
  for (const CaptureFrame& f : c.frames)
  {
    json frame = {{"file", f.file},
                  {"sequence", f.sequence},
                  {"focus_D", f.focus_D},
                  {"timestamp_ns", f.timestamp_ns},
                  {"exposure_ms", f.exposure_ms}};
    if (!f.source_file.empty()) frame["source_file"] = f.source_file;
    frames.push_back(frame);
  }
  json doc = {{"format", "mrfs.capture"},
              {"version", capture_format_version},
              {"width", c.width},
              {"height", c.height},
              {"samples",
               {{"bits", c.samples.bits}, {"transfer", image::transfer_name(c.samples.transfer)}}}};
  if (!c.source.empty()) doc["source"] = c.source;
  if (c.stack_size > 0) doc["stack_size"] = c.stack_size;
  if (!c.schedule_json.empty()) doc["lens_schedule"] = json::parse(c.schedule_json);
  if (!c.source_info_json.empty()) doc["source_info"] = json::parse(c.source_info_json);
  if (!c.ground_truth.empty()) {
    json truth = json::array();
    for (const GroundTruthStack& g : c.ground_truth)
      truth.push_back(
          {{"file", g.file}, {"first_frame", g.first_frame}, {"timestamp_ns", g.timestamp_ns}});
    doc["ground_truth"] = truth;
  }
  doc["frames"] = frames;
  return doc.dump(2) + "\n";
}

bool plain_relative_name(const std::string& name) {
  const fs::path p(name);
  if (name.empty() || p.is_absolute()) return false;
  for (const auto& part : p)
    if (part == "..") return false;
  return true;
}

std::string number_field(const json& j, const char* key, double& out, const std::string& where) {
  if (!j.contains(key) || !j[key].is_number())
    return where + "." + key + ": missing or not a number";
  out = j[key].get<double>();
  if (!std::isfinite(out)) return where + "." + key + ": not finite";
  return {};
}
}  // namespace

core::Result<Capture> load_capture(const fs::path& folder) {
  const fs::path meta = folder / metadata_name;
  auto text = core::read_text_file(meta);
  if (!text) return text.error();
  const std::string src = meta.string();
  json doc = json::parse(text.value(), nullptr, false);
  if (doc.is_discarded()) return make_error(src + ": not valid JSON");
  // (json::value() would throw on a "format" of another type: compared as JSON instead)
  if (!doc.is_object() || !doc.contains("format") || doc["format"] != "mrfs.capture")
    return make_error(src + ": \"format\" must be \"mrfs.capture\"");
  if (!doc.contains("version") || !doc["version"].is_number_integer() ||
      doc["version"].get<int>() < 1 || doc["version"].get<int>() > capture_format_version)
    return make_error(src + ": unsupported or missing \"version\"");
  Capture c;
  c.folder = folder;
  for (const char* key : {"width", "height"})
    if (!doc.contains(key) || !doc[key].is_number_integer() || doc[key].get<int64_t>() <= 0 ||
        doc[key].get<int64_t>() > 65536)
      return make_error(src + ": \"" + key + "\" missing or not a positive integer");
  c.width = doc["width"].get<int>();
  c.height = doc["height"].get<int>();
  if (doc.contains("samples")) {  // absent in captures written before it: float samples
    const json& j = doc["samples"];
    if (!j.is_object() || !j.contains("bits") || !j["bits"].is_number_integer() ||
        !j.contains("transfer") || !j["transfer"].is_string())
      return make_error(src + ": \"samples\" must be {\"bits\": 8|16|32, \"transfer\": \"linear\"|\"srgb\"}");
    auto transfer = image::parse_transfer(j["transfer"].get<std::string>());
    if (!transfer) return make_error(src + ": samples." + transfer.error().message);
    c.samples = {int(std::clamp<int64_t>(j["bits"].get<int64_t>(), 0, 64)), transfer.value()};
    if (!image::valid(c.samples))
      return make_error(src + ": samples: " + image::describe(c.samples) +
                        " is not 8- or 16-bit, or 32-bit linear float");
  }
  if (doc.contains("source") && doc["source"].is_string()) c.source = doc["source"];
  if (doc.contains("stack_size")) {
    if (!doc["stack_size"].is_number_unsigned() || doc["stack_size"].get<uint64_t>() > 1000)
      return make_error(src + ": \"stack_size\" must be an integer in 1..1000");
    c.stack_size = doc["stack_size"].get<size_t>();
  }
  if (doc.contains("lens_schedule")) c.schedule_json = doc["lens_schedule"].dump();
  if (doc.contains("source_info")) c.source_info_json = doc["source_info"].dump();
  if (doc.contains("ground_truth")) {
    if (!doc["ground_truth"].is_array())
      return make_error(src + ": \"ground_truth\" must be an array");
    for (size_t i = 0; i < doc["ground_truth"].size(); ++i) {
      const json& g = doc["ground_truth"][i];
      const std::string where = src + ": ground_truth[" + std::to_string(i) + "]";
      if (!g.is_object() || !g.contains("file") || !g["file"].is_string() ||
          !plain_relative_name(g["file"]) || !g.contains("first_frame") ||
          !g["first_frame"].is_number_unsigned() || !g.contains("timestamp_ns") ||
          !g["timestamp_ns"].is_number_integer())
        return make_error(where + ": needs file (inside the folder), first_frame, timestamp_ns");
      c.ground_truth.push_back({g["file"].get<std::string>(), g["first_frame"].get<uint64_t>(),
                                g["timestamp_ns"].get<int64_t>()});
    }
  }
  if (!doc.contains("frames") || !doc["frames"].is_array() || doc["frames"].empty())
    return make_error(src + ": \"frames\" missing, not an array, or empty");
  for (size_t i = 0; i < doc["frames"].size(); ++i) {
    const json& f = doc["frames"][i];
    const std::string where = src + ": frames[" + std::to_string(i) + "]";
    if (!f.is_object()) return make_error(where + ": not an object");
    CaptureFrame frame;
    if (!f.contains("file") || !f["file"].is_string() || !plain_relative_name(f["file"]))
      return make_error(where + ".file: missing, or not a path inside the capture folder");
    frame.file = f["file"].get<std::string>();
    if (f.contains("source_file")) {
      if (!f["source_file"].is_string()) return make_error(where + ".source_file: not a string");
      frame.source_file = f["source_file"].get<std::string>();
    }
    if (!core::is_file(folder / frame.file))
      return make_error(where + ".file: " + (folder / frame.file).string() + " does not exist");
    double timestamp = 0, sequence = 0;
    for (auto [key, out] : {std::pair{"focus_D", &frame.focus_D},
                            {"exposure_ms", &frame.exposure_ms},
                            {"timestamp_ns", &timestamp},
                            {"sequence", &sequence}})
      if (auto err = number_field(f, key, *out, where); !err.empty()) return make_error(err);
    if (frame.focus_D < 0 || frame.focus_D > 100)
      return make_error(where + ".focus_D: outside 0..100 D");
    if (frame.exposure_ms <= 0) return make_error(where + ".exposure_ms: must be positive");
    const auto timestamp_ns = core::to_int64(timestamp), sequence_number = core::to_int64(sequence);
    if (!timestamp_ns) return make_error(where + ".timestamp_ns: " + std::to_string(timestamp) + " is not a time in ns");
    if (!sequence_number || *sequence_number < 0)
      return make_error(where + ".sequence: " + std::to_string(sequence) + " is not a frame number");
    frame.timestamp_ns = *timestamp_ns;
    frame.sequence = uint64_t(*sequence_number);
    if (!c.frames.empty() && frame.timestamp_ns < c.frames.back().timestamp_ns)
      return make_error(where + ".timestamp_ns: earlier than the frame before");
    c.frames.push_back(frame);
  }
  return c;
}

core::Status write_capture_metadata(const Capture& capture) {
  return core::write_text_file_atomically(capture.folder / metadata_name, metadata_text(capture));
}

namespace {
// How colour and alpha are stored for `samples`: integer codes in the smallest exact type.
image::ExrChannelType stored_type(const image::SampleEncoding& samples) {
  return !samples.integer()   ? image::ExrChannelType::float32
         : samples.bits <= 11 ? image::ExrChannelType::half  // integers to 2048 are exact in half
                              : image::ExrChannelType::uint32;
}

// Decodes stored codes in place; a value that is not a code of `samples` is an error naming
// the file and the pixel (a frame written by something else, or damaged).
// Channels 0 .. colour_channels - 1 are colour, the one after (if decoded) alpha.
core::Status decode_codes(image::Image& img, int channels, int colour_channels,
                          const image::SampleEncoding& colour, const fs::path& path) {
  const image::SampleEncoding alpha{colour.bits, image::Transfer::linear};
  const std::vector<float> colour_table = image::decode_table(colour),
                           alpha_table = image::decode_table(alpha);
  const float max_code = float(colour.max_code());
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < channels; ++c) {
        float& v = img.at(x, y, c);
        if (!(v >= 0 && v <= max_code) || v != std::floor(v))
          return make_error(path.string() + ": channel " + std::to_string(c) + " at (" +
                            std::to_string(x) + ", " + std::to_string(y) + ") is " +
                            std::to_string(v) + ", not a code of " + image::describe(colour) +
                            " samples");
        v = (c >= colour_channels ? alpha_table : colour_table)[size_t(v)];
      }
  return core::ok_status();
}

// Whether every pixel has R == G == B: a mono camera's frame, stored as one channel.
bool is_grey(const image::Image& img) {
  for (size_t i = 0; i + 2 < img.pixels.size(); i += size_t(img.channels))
    if (img.pixels[i] != img.pixels[i + 1] || img.pixels[i] != img.pixels[i + 2]) return false;
  return true;
}
}  // namespace

core::Status write_capture_frame(const Capture& capture, const CaptureFrame& frame,
                                 const image::Image& img, const image::Image& depth_m,
                                 const image::ExrAttributes& attributes) {
  const fs::path path = capture.folder / frame.file;
  if (img.channels != 3 && img.channels != 4)
    return make_error(path.string() + ": a capture frame is RGB or RGBA");
  const bool has_depth = !depth_m.empty();
  if (has_depth && (depth_m.width != img.width || depth_m.height != img.height))
    return make_error(path.string() + ": the depth map's size differs from the image's");
  // Colour as Y (grey), Y A, R G B or R G B A; with depth, the colour without alpha, then Z.
  const bool grey = is_grey(img);
  const bool alpha = img.channels == 4 && !has_depth;
  std::vector<int> sources = grey ? std::vector<int>{0} : std::vector<int>{0, 1, 2};
  if (alpha) sources.push_back(3);
  std::vector<std::string> names = image::default_channel_names(int(sources.size()));  // Y, Y A, ...
  const image::SampleEncoding& samples = capture.samples;
  const image::SampleEncoding alpha_samples{samples.bits, image::Transfer::linear};
  const int stored_channels = int(sources.size()) + (has_depth ? 1 : 0);
  image::Image stored(img.width, img.height, stored_channels);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      for (size_t k = 0; k < sources.size(); ++k) {
        const float v = img.at(x, y, sources[k]);
        const bool is_alpha = sources[k] == 3;
        stored.at(x, y, int(k)) =
            samples.integer() ? float(image::encode_sample(v, is_alpha ? alpha_samples : samples))
                              : v;
      }
      if (has_depth) stored.at(x, y, stored_channels - 1) = depth_m.at(x, y, 0);
    }
  std::vector<image::ExrChannelType> types(sources.size(), stored_type(samples));
  if (has_depth) {
    names.push_back("Z");
    types.push_back(image::ExrChannelType::float32);
  }
  image::ExrAttributes with_samples = attributes;
  with_samples["mrfs.samples"] =
      samples.integer() ? image::describe(samples) + " codes (decode: code / " +
                              std::to_string(samples.max_code()) + ", then the transfer function)"
                        : "linear float";
  return image::write_exr(
      path, stored, names, with_samples,
      {types, samples.integer() ? image::ExrCompression::piz : image::ExrCompression::zip});
}

core::Result<image::Image> read_capture_frame(const Capture& capture, size_t index) {
  MRFS_ASSERT(index < capture.frames.size(), "capture frame index out of range");
  const fs::path path = capture.folder / capture.frames[index].file;
  auto exr = image::read_exr(path);
  if (!exr) return exr.error();
  image::Image& img = exr.value().image;
  if (img.width != capture.width || img.height != capture.height)
    return make_error(path.string() + ": size " + std::to_string(img.width) + "x" +
                      std::to_string(img.height) + " differs from capture.json's");
  const auto& names = exr.value().channel_names;
  const bool rgb = img.channels >= 3 && names[0] == "R" && names[1] == "G" && names[2] == "B";
  const bool grey = !rgb && names[0] == "Y";  // a mono camera's frame
  if (!rgb && !grey) return make_error(path.string() + ": needs R, G, B or Y channels");
  // Alpha only if the file has one: a depth channel (Z) is not alpha.
  const int colour_channels = rgb ? 3 : 1;
  const bool has_alpha = img.channels > colour_channels && names[size_t(colour_channels)] == "A";
  const int decoded = colour_channels + (has_alpha ? 1 : 0);
  if (capture.samples.integer())
    if (auto s = decode_codes(img, decoded, colour_channels, capture.samples, path); !s)
      return s.error();
  image::Image rgba(img.width, img.height, 4, 1.0f);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      for (int c = 0; c < 3; ++c) rgba.at(x, y, c) = img.at(x, y, rgb ? c : 0);
      if (has_alpha) rgba.at(x, y, 3) = img.at(x, y, colour_channels);
    }
  return rgba;
}

core::Result<image::Image> read_capture_depth(const Capture& capture, size_t index) {
  MRFS_ASSERT(index < capture.frames.size(), "capture frame index out of range");
  const fs::path path = capture.folder / capture.frames[index].file;
  auto exr = image::read_exr(path);
  if (!exr) return exr.error();
  const auto& names = exr.value().channel_names;
  const auto z = std::find(names.begin(), names.end(), "Z");
  if (z == names.end()) return image::Image();
  const int channel = int(z - names.begin());
  const image::Image& img = exr.value().image;
  if (img.width != capture.width || img.height != capture.height)
    return make_error(path.string() + ": size " + std::to_string(img.width) + "x" +
                      std::to_string(img.height) + " differs from capture.json's");
  image::Image depth(img.width, img.height, 1);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const float v = img.at(x, y, channel);
      if (std::isnan(v) || v < 0)
        return make_error(path.string() + ": Z at (" + std::to_string(x) + ", " +
                          std::to_string(y) + ") is " + std::to_string(v) +
                          "; depths must be metres >= 0 (+inf or 0 where unknown)");
      depth.at(x, y, 0) = v;
    }
  return depth;
}

bool natural_less(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])),
               db = std::isdigit(static_cast<unsigned char>(b[j]));
    if (da && db) {  // two numbers: by value (without leading zeros, the longer is larger)
      size_t ei = i, ej = j;
      while (ei < a.size() && std::isdigit(static_cast<unsigned char>(a[ei]))) ++ei;
      while (ej < b.size() && std::isdigit(static_cast<unsigned char>(b[ej]))) ++ej;
      std::string_view na(a.data() + i, ei - i), nb(b.data() + j, ej - j);
      while (na.size() > 1 && na.front() == '0') na.remove_prefix(1);
      while (nb.size() > 1 && nb.front() == '0') nb.remove_prefix(1);
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      i = ei;
      j = ej;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  if (a.size() - i != b.size() - j) return a.size() - i < b.size() - j;
  return a < b;  // equal by value ("img01" and "img1"): by name, so the order is total
}

namespace {
// The stills in the order the options ask for.
core::Result<std::vector<fs::path>> import_order(const fs::path& stills, std::vector<fs::path> files,
                                                 const ImportOptions& options) {
  if (options.order == ImportOrder::name) {
    std::sort(files.begin(), files.end());
    return files;
  }
  if (options.order == ImportOrder::natural) {
    std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
      return natural_less(a.filename().string(), b.filename().string());
    });
    return files;
  }
  auto text = core::read_text_file(options.list_file);
  if (!text) return text.error();
  std::vector<fs::path> listed;
  std::set<std::string> seen;
  size_t start = 0;
  for (int line = 1; start < text.value().size(); ++line) {
    const size_t end = std::min(text.value().find('\n', start), text.value().size());
    std::string name = text.value().substr(start, end - start);
    start = end + 1;
    while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
    if (name.empty() || name[0] == '#') continue;
    const std::string where = options.list_file.string() + ":" + std::to_string(line) + ": ";
    const auto it = std::find_if(files.begin(), files.end(),
                                 [&](const fs::path& f) { return f.filename() == name; });
    if (it == files.end())
      return make_error(where + "no image " + name + " in " + stills.string());
    if (!seen.insert(name).second) return make_error(where + name + " is listed twice");
    listed.push_back(*it);
  }
  return listed;
}
// A still as a frame: grey replicated to RGB, alpha kept.
image::Image frame_colour(const image::Image& still) {
  if (still.channels == 1) return image::to_rgb(still);
  return still.channels == 2 ? image::to_rgba(still) : still;
}
}  // namespace

core::Result<Capture> import_stills(const fs::path& stills, const fs::path& out,
                                    const ImportOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(stills, ec)) return make_error(stills.string() + ": not a folder");
  if (!std::isfinite(options.near_D) || !std::isfinite(options.far_D) || options.near_D < 0 ||
      options.far_D < 0)
    return make_error("--focus-range: focus distances must be finite and >= 0 D");
  if (!(options.fps > 0) || !(options.exposure_ms > 0))
    return make_error("frame rate and exposure must be positive");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(stills, ec)) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (entry.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg"))
      files.push_back(entry.path());
  }
  auto ordered = import_order(stills, std::move(files), options);
  if (!ordered) return ordered.error();
  files = std::move(ordered.value());
  if (files.size() < 2)
    return make_error(stills.string() + ": needs at least two images of a sweep");
  std::string order_text;  // said in the log: a wrong order is easy to see here
  for (size_t i = 0; i < files.size(); ++i) {
    if (i == 4 && files.size() > 8) {
      order_text += ", ...";
      i = files.size() - 3;
    }
    order_text += (order_text.empty() ? "" : ", ") + files[i].filename().string();
  }
  core::log_info("capture import: " + std::to_string(files.size()) + " stills in " +
                 (options.order == ImportOrder::natural ? "natural"
                  : options.order == ImportOrder::name  ? "name"
                                                        : "listed") +
                 " order: " + order_text);

  fs::path staging = out;
  staging += ".import-" + std::to_string(::getpid());
  fs::remove_all(staging, ec);
  fs::create_directories(staging, ec);
  if (ec) return make_error(staging.string() + ": cannot create: " + ec.message());
  auto fail = [&](core::Error e) -> core::Result<Capture> {
    fs::remove_all(staging, ec);
    return e;
  };
  Capture c;
  c.folder = staging;  // the frames are written there; the result names `out`
  for (size_t i = 0; i < files.size(); ++i) {
    int bits = 8;
    auto img = image::read_png(files[i], image::PngEncoding::srgb, &bits);
    if (!img) return fail(img.error());
    if (i == 0) {
      c.width = img.value().width;
      c.height = img.value().height;
      c.samples = {bits, image::Transfer::srgb};  // stills are sRGB encoded
      core::log_info("capture import: " + image::describe(c.samples) + " samples, stored as such");
    } else if (img.value().width != c.width || img.value().height != c.height) {
      return fail(make_error(files[i].string() + ": size differs from " + files[0].string()));
    } else if (bits != c.samples.bits) {
      return fail(make_error(files[i].string() + ": " + std::to_string(bits) + "-bit, " +
                             files[0].string() + " " + std::to_string(c.samples.bits) + "-bit"));
    }
    CaptureFrame f;
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04zu.exr", i);
    f.file = name;
    f.sequence = i;
    f.focus_D =
        options.near_D + (options.far_D - options.near_D) * double(i) / double(files.size() - 1);
    f.timestamp_ns = int64_t(std::llround(double(i) * 1e9 / options.fps));
    f.exposure_ms = options.exposure_ms;
    f.source_file = files[i].filename().string();
    const image::ExrAttributes attributes = {{"mrfs.source", files[i].filename().string()},
                                             {"mrfs.focus_D", std::to_string(f.focus_D)}};
    if (auto s = write_capture_frame(c, f, frame_colour(img.value()), {}, attributes); !s)
      return fail(s.error());
    c.frames.push_back(f);
    core::log_info("capture import: frame " + std::to_string(i + 1) + "/" +
                   std::to_string(files.size()) + " " + files[i].filename().string() + " -> " +
                   f.file + " at " + std::to_string(f.focus_D) + " D");
  }
  if (auto s = core::write_text_file_atomically(staging / metadata_name, metadata_text(c)); !s)
    return fail(s.error());
  c.folder = out;
  // Swap the finished folder in; the previous capture is removed only after the rename.
  fs::path previous = out;
  previous += ".previous-" + std::to_string(::getpid());
  const bool had_previous = fs::exists(out, ec);
  if (had_previous) fs::rename(out, previous, ec);
  if (ec)
    return fail(
        make_error(out.string() + ": cannot move the existing capture aside: " + ec.message()));
  if (out.has_parent_path()) fs::create_directories(out.parent_path(), ec);
  fs::rename(staging, out, ec);
  if (ec) {
    if (had_previous) fs::rename(previous, out, ec);
    return fail(make_error(out.string() + ": cannot move the import into place"));
  }
  if (had_previous) fs::remove_all(previous, ec);
  return c;
}

}  // namespace mrfs::rig
