#include "runtime/rig/recorder.h"

#include <algorithm>
#include <cstdio>

#include "engine/image/exr_io.h"

namespace mrfs::rig {
namespace {
// The frame's colour (its first three channels) and depth as R, G, B, Z.
image::Image with_depth(const image::Image& rgb, const image::Image& depth_m) {
  image::Image out(rgb.width, rgb.height, 4);
  for (int y = 0; y < rgb.height; ++y)
    for (int x = 0; x < rgb.width; ++x) {
      for (int c = 0; c < 3; ++c) out.at(x, y, c) = rgb.at(x, y, std::min(c, rgb.channels - 1));
      out.at(x, y, 3) = depth_m.at(x, y, 0);
    }
  return out;
}
}  // namespace


namespace fs = std::filesystem;
using core::make_error;

core::Result<CaptureRecorder> CaptureRecorder::create(const fs::path& folder, Capture header) {
  MRFS_ASSERT(header.frames.empty(), "a recording starts without frames");
  std::error_code ec;
  if (fs::exists(folder / "capture.json", ec))
    return make_error(folder.string() +
                      ": already holds a capture; record into a new folder (nothing was changed)");
  fs::create_directories(folder, ec);
  if (ec) return make_error(folder.string() + ": cannot create: " + ec.message());
  header.folder = folder;
  return CaptureRecorder(std::move(header));
}

core::Status CaptureRecorder::append(const Frame& frame) {
  const image::Image& img = frame.image;
  if (img.empty() || img.channels < 3) return make_error("recorder: frame without an RGB image");
  if (capture_.frames.empty()) {
    capture_.width = img.width;
    capture_.height = img.height;
  } else if (img.width != capture_.width || img.height != capture_.height) {
    return make_error("recorder: frame " + std::to_string(frame.sequence) + " is " +
                      std::to_string(img.width) + "x" + std::to_string(img.height) +
                      ", the recording " + std::to_string(capture_.width) + "x" +
                      std::to_string(capture_.height));
  }
  CaptureFrame f;
  char name[32];
  std::snprintf(name, sizeof name, "frame_%06zu.exr", capture_.frames.size());
  f.file = name;
  f.sequence = frame.sequence;
  f.focus_D = frame.focus_D;
  f.timestamp_ns = frame.device_time_ns;
  f.exposure_ms = frame.exposure_ms;
  if (!capture_.frames.empty() && f.timestamp_ns < capture_.frames.back().timestamp_ns)
    return make_error("recorder: frame " + std::to_string(frame.sequence) +
                      " has a timestamp before the previous frame's");
  const image::ExrAttributes attributes = {{"mrfs.focus_D", std::to_string(f.focus_D)},
                                           {"mrfs.sequence", std::to_string(f.sequence)}};
  const bool has_depth = !frame.depth_m.empty();
  if (has_depth && (frame.depth_m.width != img.width || frame.depth_m.height != img.height))
    return make_error("recorder: frame " + std::to_string(frame.sequence) +
                      " has a depth map of another size than its image");
  if (auto s = has_depth ? image::write_exr(capture_.folder / f.file, with_depth(img, frame.depth_m),
                                            {"R", "G", "B", "Z"}, attributes)
                         : image::write_exr(capture_.folder / f.file, img, {}, attributes);
      !s)
    return s;
  capture_.frames.push_back(f);
  if (auto s = write_capture_metadata(capture_); !s) {
    capture_.frames.pop_back();
    return s;
  }
  return core::ok_status();
}

core::Status CaptureRecorder::add_ground_truth(const GroundTruthStack& stack) {
  capture_.ground_truth.push_back(stack);
  if (capture_.frames.empty()) return core::ok_status();  // listed with the first frame
  return write_capture_metadata(capture_);
}

}  // namespace mrfs::rig
