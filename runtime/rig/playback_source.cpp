#include "runtime/rig/playback_source.h"

#include <algorithm>
#include <cmath>
#include <thread>

namespace mrfs::rig {

using core::make_error;

PlaybackSource::PlaybackSource(Capture capture, PlaybackOptions options)
    : capture_(std::move(capture)), options_(std::move(options)) {
  const auto& f = capture_.frames;
  const int64_t span = f.back().timestamp_ns - f.front().timestamp_ns;
  frame_step_ns_ = std::max<int64_t>(f.size() > 1 ? span / int64_t(f.size() - 1) : 33'333'333, 1);
  loop_length_ns_ = span + frame_step_ns_;
}

core::Result<std::unique_ptr<PlaybackSource>> PlaybackSource::open(
    const std::filesystem::path& folder, PlaybackOptions options) {
  if (!(options.speed > 0) || !std::isfinite(options.speed))
    return make_error("playback: speed must be positive");
  auto capture = load_capture(folder);
  if (!capture) return capture.error();
  return std::unique_ptr<PlaybackSource>(
      new PlaybackSource(std::move(capture.value()), std::move(options)));
}

core::Status PlaybackSource::configure(const CaptureConfig& config) {
  const CaptureConfig defaults;
  if (config.exposure_ms != defaults.exposure_ms ||
      config.frame_rate_hz != defaults.frame_rate_hz || config.gain_db != defaults.gain_db ||
      config.width != 0 || config.height != 0)
    return make_error(describe() + ": a recording's exposure, rate, gain and region are fixed");
  return core::ok_status();
}

int64_t PlaybackSource::now() const {
  if (options_.now_ns) return options_.now_ns();
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

core::Status PlaybackSource::start() {
  started_ = true;
  stats_ = {};
  loops_ = 0;
  seek(0);
  return core::ok_status();
}

void PlaybackSource::restart_clock_at(size_t index) {
  anchor_frame_ = index;
  anchor_host_ns_ = now();
}

void PlaybackSource::seek(size_t index) {
  next_ = std::min(index, capture_.frames.size() - 1);
  restart_clock_at(next_);
}

void PlaybackSource::set_speed(double speed) {
  if (!(speed > 0) || !std::isfinite(speed)) return;
  // The new speed applies from the last frame handed out: it stays where it was in time, and
  // the frames after it follow at the new pace.
  const size_t last = next_ > 0 ? std::min(next_ - 1, capture_.frames.size() - 1) : 0;
  const int64_t due = due_ns(last);
  options_.speed = speed;
  anchor_frame_ = last;
  anchor_host_ns_ = due;
}

int64_t PlaybackSource::due_ns(size_t index) const {
  const auto& f = capture_.frames;
  const double recorded = double(f[index].timestamp_ns - f[anchor_frame_].timestamp_ns);
  return anchor_host_ns_ + int64_t(std::llround(recorded / options_.speed));
}

core::Result<std::optional<Frame>> PlaybackSource::next_frame(std::chrono::milliseconds timeout) {
  if (!started_) return make_error(describe() + ": next_frame before start");
  if (next_ >= capture_.frames.size()) {
    if (!options_.loop) return std::optional<Frame>{};
    // The next pass starts one frame interval after the last frame.
    ++loops_;
    const int64_t last_due = due_ns(capture_.frames.size() - 1);
    next_ = 0;
    anchor_frame_ = 0;
    anchor_host_ns_ = last_due + int64_t(std::llround(double(frame_step_ns_) / options_.speed));
  }
  if (options_.realtime) {
    const int64_t due = due_ns(next_);
    const int64_t deadline = now() + int64_t(timeout.count()) * 1'000'000;
    if (due > deadline) {
      if (options_.wait_until_ns)
        options_.wait_until_ns(deadline);
      else
        std::this_thread::sleep_for(std::chrono::nanoseconds(deadline - now()));
      return std::optional<Frame>{};
    }
    if (due > now()) {
      if (options_.wait_until_ns)
        options_.wait_until_ns(due);
      else
        std::this_thread::sleep_for(std::chrono::nanoseconds(due - now()));
    }
  }
  const CaptureFrame& meta = capture_.frames[next_];
  auto img = read_capture_frame(capture_, next_);
  if (!img) {
    ++stats_.failed;
    ++next_;
    return img.error();
  }
  Frame f;
  f.sequence = meta.sequence + loops_ * (capture_.frames.back().sequence + 1);
  f.device_time_ns = meta.timestamp_ns + int64_t(loops_) * loop_length_ns_;
  f.host_time_ns = now();
  f.focus_D = meta.focus_D;
  f.exposure_ms = meta.exposure_ms;
  f.image = image::to_rgb(img.value());
  f.samples = capture_.samples;
  ++stats_.completed;
  ++next_;
  return std::optional<Frame>(std::move(f));
}

}  // namespace mrfs::rig
