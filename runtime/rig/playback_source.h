// A recorded capture played back as a capture source: what the editor preview and CI use in
// place of the camera. Frames come out at the pace of their timestamps (scaled by the speed),
// or as fast as asked when pacing is off; playback can loop and seek. Time comes from an
// injectable clock and waiting from an injectable wait, so tests step time instead of sleeping.
#pragma once

#include <cstdint>
#include <functional>

#include "runtime/rig/capture_folder.h"
#include "runtime/rig/capture_source.h"

namespace mrfs::rig {

struct PlaybackOptions {
  bool realtime = true;  // pace frames by their timestamps
  bool loop = false;
  double speed = 1.0;                          // 2 = twice as fast
  std::function<int64_t()> now_ns;             // steady_clock by default
  std::function<void(int64_t)> wait_until_ns;  // sleeps by default
};

class PlaybackSource final : public CaptureSource {
 public:
  static core::Result<std::unique_ptr<PlaybackSource>> open(const std::filesystem::path& folder,
                                                            PlaybackOptions options = {});

  std::string describe() const override { return "playback:" + capture_.folder.string(); }
  // A recording cannot change exposure or rate: only the defaults are accepted.
  core::Status configure(const CaptureConfig& config) override;
  core::Status start() override;
  void stop() override { started_ = false; }
  // The next frame once it is due (waiting at most `timeout`); nullopt before that, and for
  // good at the end of a recording that does not loop (finished() then says so).
  core::Result<std::optional<Frame>> next_frame(std::chrono::milliseconds timeout) override;
  StreamStatistics statistics() const override { return stats_; }

  const Capture& capture() const { return capture_; }
  bool finished() const { return !options_.loop && next_ >= capture_.frames.size(); }
  // The next frame returned is `index`, due now.
  void seek(size_t index);
  void set_speed(double speed);

 private:
  PlaybackSource(Capture capture, PlaybackOptions options);
  int64_t now() const;
  int64_t due_ns(size_t index) const;  // host time at which frame `index` is due
  void restart_clock_at(size_t index);

  Capture capture_;
  PlaybackOptions options_;
  bool started_ = false;
  size_t next_ = 0;
  uint64_t loops_ = 0;
  int64_t anchor_host_ns_ = 0;  // host time at which anchor_frame_ was due
  size_t anchor_frame_ = 0;
  int64_t frame_step_ns_ = 0;   // mean interval between recorded frames
  int64_t loop_length_ns_ = 0;  // duration of one pass, plus one frame interval
  StreamStatistics stats_;
};

}  // namespace mrfs::rig
