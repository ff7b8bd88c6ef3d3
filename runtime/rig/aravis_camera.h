// A GigE Vision or USB3 Vision camera through Aravis (GenICam): discovery, configuration
// (exposure, frame rate, gain, pixel format with Bayer demosaicing, region, hardware trigger
// on a line or free run), a stream with a pool of buffers popped without blocking past the
// caller's timeout, and the stream's counters (missing and resent packets) in the statistics.
//
// When control of the camera is lost (Aravis's control-lost signal, or a stall with no frames
// after which the camera no longer answers a register read), next_frame reports it as an error
// and, on later calls, reopens the camera by id with exponential backoff, re-applies the
// configuration and restarts the stream; statistics().reconnects counts the recoveries.
//
// Frames are tagged with focus distances from the lens schedule, when one is given: frame k
// since start (counted by the camera's frame ids, so dropped frames keep the order) is focal
// image focus_index(schedule, k). Frame ids are made monotonic: GigE Vision 1.x ids have 16
// bits and wrap (the fake camera starts near the wrap).
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "runtime/rig/capture_source.h"
#include "runtime/rig/lens_schedule.h"

namespace mrfs::rig {

struct AravisOptions {
  std::string device_id;  // as arv-tool-0.8 lists it, or an IP address; empty: the first camera
  int buffer_count = 16;
  std::chrono::milliseconds stall{1000};           // no frames this long: probe the camera
  std::chrono::milliseconds reconnect_first{200};  // backoff after control is lost ...
  std::chrono::milliseconds reconnect_max{5000};   // ... doubling up to this
  std::optional<LensSchedule> schedule;            // tags frames with focus distances
  std::function<int64_t()> now_ns;                 // host clock; steady_clock by default
};

// Ids of the cameras Aravis can see (GigE Vision on every interface, USB3 Vision).
std::vector<std::string> discover_cameras();

class AravisCamera final : public CaptureSource {
 public:
  static core::Result<std::unique_ptr<AravisCamera>> open(AravisOptions options);
  ~AravisCamera() override;

  std::string describe() const override;
  core::Status configure(const CaptureConfig& config) override;
  core::Status start() override;
  void stop() override;
  core::Result<std::optional<Frame>> next_frame(std::chrono::milliseconds timeout) override;
  StreamStatistics statistics() const override;

  // A GenICam feature's current value as text ("TriggerMode" -> "On"), for diagnostics.
  core::Result<std::string> feature(const std::string& name);

  // The sensor's current region after configure (width, height).
  int width() const;
  int height() const;

 private:
  struct State;
  explicit AravisCamera(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

// Raw pixels of one buffer to linear RGB in [0, 1] (Bayer formats demosaiced bilinearly).
core::Result<image::Image> convert_pixels(const void* data, size_t size, int width, int height,
                                          PixelFormat format);

}  // namespace mrfs::rig
