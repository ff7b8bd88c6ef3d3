// Where captured frames come from: a camera behind a focus-tunable lens, a recording, or a
// synthetic scene. Every source delivers frames tagged with a sequence number, the device's and
// the host's timestamps, the focus distance the lens was driven to during the exposure, and a
// status; the consumer polls (`next_frame` never blocks longer than the timeout it is given).
//
// Result codes follow the Monado convention: a timeout is not an error. `next_frame` returns
// std::nullopt when no frame arrived in time, and an Error only when the source is broken
// (camera lost and not yet back, corrupt recording).
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "engine/core/result.h"
#include "engine/image/image.h"
#include "engine/image/samples.h"

namespace mrfs::rig {

enum class PixelFormat {
  mono8,
  mono16,
  bayer_rg8,  // demosaiced to RGB on arrival
  rgb8,
};
const char* pixel_format_name(PixelFormat format);
core::Result<PixelFormat> parse_pixel_format(const std::string& name);

enum class TriggerMode {
  free_run,  // the camera exposes at its own frame rate
  hardware,  // each rising edge on the trigger line starts an exposure (the signal generator)
};

struct CaptureConfig {
  double exposure_ms = 10.0;  // the paper's cameras: 10 ms at 30 Hz
  double frame_rate_hz = 30.0;
  double gain_db = 0.0;
  PixelFormat pixel_format = PixelFormat::mono8;
  TriggerMode trigger = TriggerMode::free_run;
  std::string trigger_line = "Line0";
  int width = 0;  // region of interest; 0 keeps the sensor's size
  int height = 0;
  int offset_x = 0;
  int offset_y = 0;
};

enum class FrameStatus {
  complete,
  incomplete,  // packets missing after resends: the pixels are partly stale
  timed_out,   // the frame was started but never finished
};
const char* frame_status_name(FrameStatus status);

struct Frame {
  uint64_t sequence = 0;       // the device's frame counter (gaps are dropped frames)
  int64_t device_time_ns = 0;  // the camera's timestamp of the exposure
  int64_t host_time_ns = 0;    // when the host received it (the source's clock)
  double focus_D = 0;          // where the lens schedule had the lens during the exposure
  double exposure_ms = 0;
  FrameStatus status = FrameStatus::complete;
  image::Image image;  // linear RGB (mono replicated), values in [0, 1] for integer formats
  image::SampleEncoding samples;  // what the image was decoded from (a recording keeps that)
  // Optional: the real world's depth at the frame, metres along the view axis (+inf where
  // nothing), from a depth sensor or a synthetic capture's scene; empty if the source has none.
  image::Image depth_m;
};

// Counters since start(); every source keeps those that apply to it.
struct StreamStatistics {
  uint64_t completed = 0;        // complete frames handed out
  uint64_t failed = 0;           // incomplete or otherwise broken buffers
  uint64_t timed_out = 0;        // frames the device started but never finished
  uint64_t dropped = 0;          // gaps in the sequence numbers, and buffers the pool lacked
  uint64_t missing_packets = 0;  // GigE Vision: packets never received
  uint64_t resent_packets = 0;   // GigE Vision: packets received after a resend request
  uint64_t reconnects = 0;       // times control of the device was regained

  // Frames the consumer did not get whole: skipped, without a buffer, broken or unfinished
  // (timed-out frames are handed out incomplete: they count once, here).
  uint64_t lost() const { return dropped + failed + timed_out; }
};

class CaptureSource {
 public:
  virtual ~CaptureSource() = default;

  // A name that says what the source is ("aravis:Aravis-Fake-GV01", "playback:<dir>").
  virtual std::string describe() const = 0;
  // Applies the settings; sources that cannot honour one (a recording's exposure) say which.
  virtual core::Status configure(const CaptureConfig& config) = 0;
  virtual core::Status start() = 0;
  virtual void stop() = 0;
  // The next frame, waiting at most `timeout`; std::nullopt when none came in time.
  virtual core::Result<std::optional<Frame>> next_frame(std::chrono::milliseconds timeout) = 0;
  virtual StreamStatistics statistics() const = 0;
};

}  // namespace mrfs::rig
