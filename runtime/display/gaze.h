// Gaze sources and the controller that turns vergence into a display state: recorded traces
// (Pupil Labs' Pupil Player export, or a plain CSV of time and vergence), a simulated tracker
// with a chosen error, and the controller that centres the layout's volume on the vergence.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "engine/core/result.h"
#include "runtime/display/eye_tracker.h"
#include "runtime/display/layout.h"

namespace mrfs::display {

struct GazeTraceOptions {
  double min_confidence = 0.6;  // Pupil Labs' own default threshold for usable gaze
  // One-pole low-pass over the vergence (diopters) with this time constant: it trails a steady
  // change by time_constant_ms and removes jitter faster than that. 0 turns it off. A gap longer
  // than gap_ms restarts the filter at the next sample.
  double time_constant_ms = 50.0;
  double gap_ms = 250.0;
};

// The smoothing GazeTraceOptions describe, sample by sample: recorded and live gaze share it.
class VergenceSmoother {
 public:
  explicit VergenceSmoother(const GazeTraceOptions& options) : options_(options) {}
  // The smoothed vergence after a sample taken at t_ns (times must not go back).
  double add(int64_t t_ns, double vergence_D);

 private:
  GazeTraceOptions options_;
  std::optional<int64_t> last_t_ns_;
  double filtered_D_ = 0;
};

struct GazeTraceStats {
  int rows = 0;            // data rows read
  int used = 0;            // samples kept
  int low_confidence = 0;  // skipped: confidence below min_confidence
  int invalid = 0;         // skipped: empty, NaN or infinite fields, or no usable geometry
};

// A recorded gaze trace, replayed by time (sample and hold). Times are relative to the first
// data row, so a trace starts at t = 0.
class RecordedGaze : public EyeTracker {
 public:
  // Pupil Player's gaze_positions.csv: gaze_timestamp (s), confidence, and per eye
  // eye_center{0,1}_3d_{x,y,z} and gaze_normal{0,1}_{x,y,z} (mm, scene-camera frame). The
  // vergence is where the two gaze rays pass closest, seen from the midpoint of the eyes; rows
  // with only gaze_point_3d_{x,y,z} use its distance from the scene camera.
  static core::Result<std::unique_ptr<RecordedGaze>> load_pupil_labs(
      const std::filesystem::path& csv, const GazeTraceOptions& options = {});
  // A CSV with the header t_s,vergence_D (seconds, diopters). Empty or NaN vergence: skipped.
  static core::Result<std::unique_ptr<RecordedGaze>> load_plain(
      const std::filesystem::path& csv, const GazeTraceOptions& options = {});
  // Either format, told apart by the header.
  static core::Result<std::unique_ptr<RecordedGaze>> load(const std::filesystem::path& csv,
                                                          const GazeTraceOptions& options = {});

  std::optional<GazeSample> sample_at(int64_t t_ns) override;
  std::string describe() const override { return description_; }
  const std::vector<GazeSample>& samples() const { return samples_; }
  const GazeTraceStats& stats() const { return stats_; }
  int64_t duration_ns() const { return samples_.empty() ? 0 : samples_.back().t_ns; }

 private:
  struct Table;  // a parsed CSV file (gaze.cpp)
  static core::Result<Table> read_table(const std::filesystem::path& path);
  static core::Result<std::unique_ptr<RecordedGaze>> from_pupil_labs(
      const Table& csv, const std::string& source, const GazeTraceOptions& options);
  static core::Result<std::unique_ptr<RecordedGaze>> from_plain(const Table& csv,
                                                                const std::string& source,
                                                                const GazeTraceOptions& options);

  std::vector<GazeSample> samples_;
  GazeTraceStats stats_;
  std::string description_;
};

// A tracker that measures a known true vergence with a bias and Gaussian noise (both in D), at
// rate_hz: what an imperfect eye tracker reports. Deterministic for a seed.
class SimulatedTracker : public EyeTracker {
 public:
  SimulatedTracker(std::function<double(int64_t t_ns)> true_vergence_D, double bias_D,
                   double noise_D, double rate_hz = 120.0, uint32_t seed = 1);
  std::optional<GazeSample> sample_at(int64_t t_ns) override;
  std::string describe() const override;

 private:
  std::function<double(int64_t)> truth_;
  double bias_D_, noise_D_, period_ns_;
  uint32_t seed_;
};

// A tracker that always reports one vergence, fully confident.
class FixedGaze : public EyeTracker {
 public:
  explicit FixedGaze(double vergence_D) : vergence_D_(vergence_D) {}
  std::optional<GazeSample> sample_at(int64_t t_ns) override {
    return GazeSample{t_ns, vergence_D_, 1.0};
  }
  std::string describe() const override;

 private:
  double vergence_D_;
};

// A gaze source by name, as `mrfs run --gaze` takes it:
//   fixed:D              always D
//   sim:D[,BIAS,NOISE]   a simulated tracker measuring a user who looks at D (bias, noise in D)
//   trace:FILE           a recorded trace (Pupil Player export or t_s,vergence_D CSV)
//   pupil:HOST[:PORT]    live gaze from Pupil Capture's network API (pupil_network.h)
// Errors name the part that is wrong.
core::Result<std::unique_ptr<EyeTracker>> open_eye_tracker(const std::string& spec);

// The vergence closest approach of two gaze rays gives, in diopters (origins in mm); 0 when
// the rays are parallel or diverge.
double vergence_from_rays_D(const double origin0[3], const double direction0[3],
                            const double origin1[3], const double direction1[3]);

enum class GazeState {
  tracking,  // a sample no older than max_age_ms
  holding,   // no fresh sample: the last valid vergence, for up to hold_ms
  fallback,  // nothing valid for longer: default_vergence_D
};
const char* gaze_state_name(GazeState state);

struct GazeControllerSettings {
  double max_age_ms = 50.0;
  double hold_ms = 500.0;
  double default_vergence_D = 1.5;
};

// Where the display is for one frame: the volume centred at the vergence (clamped to the FTL
// range), its panel positions and the focus distances of the focal stack to capture and render.
struct DisplayState {
  double measured_vergence_D = 0;  // what the controller acted on
  GazeState state = GazeState::fallback;
  Layout layout;  // centred
  std::vector<double> panel_D;
  std::vector<double> stack_focus_D;
  bool clamped = false;  // the volume was moved to stay inside what the captured stack covers
};

// Gives the state its layout, and the panel positions and focal-stack distances that follow.
void set_layout(DisplayState& state, const Layout& layout);

// The state with its volume moved as little as needed to lie within [far_D, near_D], the focus
// range a captured stack covers (a display being looked through must not stop because of where
// the user looks); a volume wider than the range is centred on it. Sets `clamped` when moved.
DisplayState keep_within(const DisplayState& state, double far_D, double near_D);

class GazeController {
 public:
  GazeController(Layout layout, GazeControllerSettings settings = {});
  DisplayState update(EyeTracker& tracker, int64_t t_ns);

 private:
  Layout layout_;
  GazeControllerSettings settings_;
  std::optional<GazeSample> last_valid_;
};

}  // namespace mrfs::display
