// The eye-tracker interface the display's gaze control reads (paper section 6: the volume of
// the layered display follows the user's vergence). Depends on nothing but standard types, so
// a real tracker, a recorded trace and a simulation all sit behind it.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace mrfs::display {

struct GazeSample {
  int64_t t_ns = 0;         // when the eyes were measured, on the tracker's clock
  double vergence_D = 0.0;  // distance the two gaze rays meet at (0 D: parallel, infinity)
  double confidence = 1.0;  // 0-1, as the tracker reports it
};

class EyeTracker {
 public:
  virtual ~EyeTracker() = default;
  // The most recent sample taken at or before t_ns, or nothing if there is none (not started,
  // or the recording begins later). Callers judge staleness by the sample's t_ns.
  virtual std::optional<GazeSample> sample_at(int64_t t_ns) = 0;
  // A line naming the source, for logs and reports.
  virtual std::string describe() const = 0;
};

}  // namespace mrfs::display
