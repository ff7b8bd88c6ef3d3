// Where panel images go: a headset's panels, a window, or files. Frames carry a sequence number
// and timestamp, as capture frames do, and are pushed into the sink.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/image/image.h"

namespace mrfs::display {

struct DisplayFrame {
  int64_t sequence = 0;
  int64_t t_ns = 0;
  double vergence_D = 0;             // what the gaze controller acted on
  std::string gaze_state;            // tracking, holding or fallback
  std::vector<double> panel_D;       // where each panel's image appears, near first
  std::vector<image::Image> panels;  // linear RGB, processing resolution
  std::string eye;                   // "left" or "right"; empty where there is one stream
  bool volume_clamped = false;       // the volume was kept inside what the capture covers
};

class DisplaySink {
 public:
  virtual ~DisplaySink() = default;
  virtual core::Status present(const DisplayFrame& frame) = 0;
  // Finishes whatever the sink keeps open (an index file, a window); after it, present fails.
  virtual core::Status close() = 0;
  // Whether the user asked the sink to stop (closed its window): the run ends after the frame.
  virtual bool stop_requested() const { return false; }
};

// A sink that shows nothing: for measuring the loop without output costs.
class NullSink : public DisplaySink {
 public:
  core::Status present(const DisplayFrame&) override {
    return closed_ ? core::make_error("the null sink is closed") : core::ok_status();
  }
  core::Status close() override {
    closed_ = true;
    return core::ok_status();
  }

 private:
  bool closed_ = false;
};

}  // namespace mrfs::display
