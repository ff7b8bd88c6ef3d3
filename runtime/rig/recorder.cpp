#include "runtime/rig/recorder.h"

#include <algorithm>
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
  if (!image::valid(frame.samples))
    return make_error("recorder: frame " + std::to_string(frame.sequence) + " has " +
                      image::describe(frame.samples) + " samples");
  if (capture_.frames.empty()) {
    capture_.width = img.width;
    capture_.height = img.height;
    capture_.samples = frame.samples;  // stored at the depth the source delivered
  } else if (frame.samples != capture_.samples) {
    return make_error("recorder: frame " + std::to_string(frame.sequence) + " has " +
                      image::describe(frame.samples) + " samples, the recording " +
                      image::describe(capture_.samples));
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
  if (auto s = write_capture_frame(capture_, f, img, frame.depth_m, attributes); !s) return s;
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

RecordingQueue::RecordingQueue(CaptureRecorder& recorder, size_t capacity)
    : recorder_(recorder), capacity_(std::max<size_t>(1, capacity)) {
  writer_ = std::thread([this] { write_loop(); });
}

RecordingQueue::~RecordingQueue() { (void)finish(); }

bool RecordingQueue::push(Frame frame, AfterWrite after, bool wait_if_full) {
  std::unique_lock lock(mutex_);
  if (wait_if_full)
    changed_.wait(lock, [&] { return items_.size() < capacity_ || error_ || stopping_; });
  if (error_ || stopping_) return false;
  if (items_.size() >= capacity_) {
    ++dropped_;
    return false;
  }
  items_.push_back({std::move(frame), std::move(after)});
  deepest_ = std::max(deepest_, items_.size());
  changed_.notify_all();
  return true;
}

void RecordingQueue::write_loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    changed_.wait(lock, [&] { return (!items_.empty() && !held_) || (stopping_ && items_.empty()); });
    if (items_.empty()) return;  // stopping, and everything is written
    Item item = std::move(items_.front());
    items_.pop_front();
    changed_.notify_all();  // room for a waiting push
    lock.unlock();
    core::Status s = recorder_.append(item.frame);
    if (s && item.after) s = item.after(recorder_);
    lock.lock();
    if (s) {
      ++written_;
    } else if (!error_) {
      error_ = s.error();
      items_.clear();  // not written: the capture ends at its last whole frame
    }
    changed_.notify_all();
  }
}

core::Status RecordingQueue::finish() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    held_ = false;
    changed_.notify_all();
  }
  if (writer_.joinable()) writer_.join();
  std::lock_guard lock(mutex_);
  if (error_) return *error_;
  return core::ok_status();
}

std::optional<core::Error> RecordingQueue::error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

uint64_t RecordingQueue::written() const {
  std::lock_guard lock(mutex_);
  return written_;
}

uint64_t RecordingQueue::dropped() const {
  std::lock_guard lock(mutex_);
  return dropped_;
}

size_t RecordingQueue::deepest() const {
  std::lock_guard lock(mutex_);
  return deepest_;
}

void RecordingQueue::hold() {
  std::lock_guard lock(mutex_);
  held_ = true;
}

void RecordingQueue::release() {
  std::lock_guard lock(mutex_);
  held_ = false;
  changed_.notify_all();
}

}  // namespace mrfs::rig
