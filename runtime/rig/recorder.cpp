#include "runtime/rig/recorder.h"

#include <cstdio>

#include "engine/image/exr_io.h"

namespace mrfs::rig {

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
  if (auto s = image::write_exr(capture_.folder / f.file, img, {}, attributes); !s) return s;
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
