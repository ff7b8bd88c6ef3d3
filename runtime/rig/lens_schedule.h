// The one drive signal that keeps the focus-tunable lens and the camera in step (paper section
// 4, Fig. 4b): the lens current s(t) holds a flat (rect) level for each focal image, as long as
// the exposure, and moves between levels along a sigmoid over the rest of the frame period; the
// lens follows s(t) a response time t_r later (and, in the first- or second-order models, with
// its own dynamics after that dead time); the camera trigger opens the shutter at each
// segment's start plus the trigger phase, which calibration sets to t_r.
//
// Time t = 0 is the start of frame 0's flat segment. Frame k drives focus_D[sweep index of k].
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "engine/core/result.h"

namespace mrfs::rig {

enum class SweepOrder {
  alternate,  // stacks go near-to-far, then far-to-near: no big jump between stacks
  sawtooth,   // every stack near-to-far, with a jump back at the end
};

enum class LensResponseModel {
  delay,         // the lens is at s(t - t_r)
  first_order,   // after the dead time t_r, a first-order lag with time constant tau
  second_order,  // after the dead time t_r, a damped oscillator (natural frequency, damping)
};

struct LensResponse {
  LensResponseModel model = LensResponseModel::delay;
  double response_ms = 4.0;  // t_r: the paper measured 4 ms on its EL-16-40 lenses
  double tau_ms = 0.5;       // first_order
  double natural_hz = 400;   // second_order
  double damping = 0.7;      // second_order (1 = critically damped)
};

struct LensSchedule {
  std::vector<double> focus_D;  // one per focal image, in the order of a near-to-far sweep
  SweepOrder order = SweepOrder::alternate;
  double frame_rate_hz = 30.0;      // frames (focal images) per second
  double exposure_ms = 10.0;        // length of each flat segment and of each exposure
  double sigmoid_steepness = 10.0;  // logistic slope over the transition (shape of Fig. 4b)
  double trigger_phase_ms = 4.0;    // shutter opens this long after its segment starts
  double trigger_pulse_ms = 0;      // pulse width; 0: as long as the exposure
  LensResponse lens;
  // The lens driver's analog input: volts = volts_offset + volts_per_D * D.
  double volts_per_D = 1.0;
  double volts_offset = 0.0;

  double period_ms() const { return 1000.0 / frame_rate_hz; }
  double transition_ms() const { return period_ms() - exposure_ms; }
  size_t stack_size() const { return focus_D.size(); }
};

// Names the bad field: no focus distances, a non-positive rate, an exposure not shorter than
// the frame period, a phase outside a period, a negative response time, ...
core::Status validate(const LensSchedule& schedule);

// Index into focus_D of frame k, and its nominal focus distance.
size_t focus_index(const LensSchedule& schedule, uint64_t frame);
double frame_focus_D(const LensSchedule& schedule, uint64_t frame);

// s(t) in diopters (the level the lens is commanded to), t in seconds; t < 0 holds frame 0.
double drive_D(const LensSchedule& schedule, double t_s);

// The lens's focal power at t: s(t) through the response model. The first- and second-order
// models are integrated from t = 0 (settled at frame 0's level) in 10 us steps, so callers
// that sample many times should use sample_signal.
double lens_D(const LensSchedule& schedule, double t_s);

// Whether the trigger line is high at t (pulses start at segment start + phase).
bool trigger_high(const LensSchedule& schedule, double t_s);

// Frame k's exposure window [open, close) in seconds.
struct Window {
  double open_s = 0;
  double close_s = 0;
};
Window exposure_window(const LensSchedule& schedule, uint64_t frame);

struct SampledSignal {
  double rate_hz = 0;
  std::vector<double> t_s;
  std::vector<double> drive_D;
  std::vector<double> drive_V;
  std::vector<uint8_t> trigger;
  std::vector<double> lens_D;
};

// The signal over [0, duration) at rate_hz, with the lens response integrated alongside.
core::Result<SampledSignal> sample_signal(const LensSchedule& schedule, double rate_hz,
                                          double duration_s);

// The lens focal power at each of `times` (ascending), integrating the model once.
std::vector<double> lens_D_at(const LensSchedule& schedule, std::span<const double> times_s);

// Waveform files for an arbitrary-waveform generator, written atomically:
// CSV: "t_s,drive_D,drive_V,trigger,lens_D" one line per sample.
// Raw binary: little-endian int16 DAC codes, one channel per file: the drive maps
// [-full_scale_V, +full_scale_V] to [-32767, 32767]; the trigger is 0 or 32767.
core::Status write_signal_csv(const std::filesystem::path& path, const SampledSignal& signal);
core::Status write_signal_binary(const std::filesystem::path& drive_path,
                                 const std::filesystem::path& trigger_path,
                                 const SampledSignal& signal, double full_scale_V);
std::vector<int16_t> dac_codes(std::span<const double> volts, double full_scale_V);

// JSON form of the schedule (what `mrfs record` and the calibration write and read).
std::string schedule_to_json(const LensSchedule& schedule);
core::Result<LensSchedule> schedule_from_json(const std::string& text, const std::string& where);

}  // namespace mrfs::rig
