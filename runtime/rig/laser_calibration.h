// Laser calibration of the lens response time t_r (paper section 4.1, Fig. 4a/c): a laser beam
// through the focus-tunable lens lands on a screen the camera films. While the lens changes
// its focal power the spot moves, so an exposure during a change records a line; at the right
// trigger phase (the lens settled for the whole exposure) the line shrinks to a point. Sweeping
// the trigger phase and taking the phase that minimises the line's length gives t_r.
//
// The length of each image's line is the major axis of an ellipse fitted (OpenCV fitEllipse) to
// the outline of the thresholded spot. The minimum is located to a fraction of the phase step
// as the middle of the lengths' floor (where they rise above it on either side).
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/image/image.h"
#include "runtime/rig/lens_schedule.h"

namespace mrfs::rig {

struct LaserImage {
  double phase_ms = 0;
  image::Image image;  // grey or RGB, [0, 1]
  std::string name;    // file name, for messages
};

// The calibration rig in simulation: the lens driven by `schedule` (a two-level schedule that
// jumps far between frames makes the spot move most), the spot moving px_per_D pixels along
// `direction_deg` per diopter, a saturating laser on a dark screen, and sensor noise.
struct LaserSimulation {
  LensSchedule schedule;
  int width = 128;
  int height = 96;
  double px_per_D = 80;
  double direction_deg = 20;
  double spot_sigma_px = 1.2;
  double intensity_per_ms = 1.5;  // peak exposure a still spot gathers per ms (clips at 1)
  double background = 0.03;
  double noise_sigma = 0;  // Gaussian, before 8-bit quantisation
  uint32_t seed = 1;
  uint64_t frame = 1;  // which frame's exposure each image shows
};

// A schedule suited to the calibration: two focus levels 3 D apart, 30 Hz, 10 ms exposures.
LensSchedule calibration_schedule(double response_ms);

// One simulated image per phase (trigger_phase_ms replaced), the lens's path integrated over
// the exposure in 0.05 ms steps.
std::vector<LaserImage> simulate_laser_images(const LaserSimulation& simulation,
                                              std::span<const double> phases_ms);

// The line's length in pixels (the fitted ellipse's major axis); an error when no spot stands
// out from the background.
core::Result<double> measure_line_length(const image::Image& image);

struct PhaseSample {
  double phase_ms = 0;
  double length_px = 0;
  std::string name;
};

struct LensCalibration {
  double response_ms = 0;
  double min_length_px = 0;
  std::vector<PhaseSample> sweep;  // by phase
};

// Measures every image and locates the phase of the shortest line; needs at least 5 images at
// distinct phases.
core::Result<LensCalibration> calibrate_response_time(std::span<const LaserImage> images);

// Laser images from a folder: PNG files whose name holds the phase ("phase_4.25ms.png",
// "shot-3.5ms.png"), or listed with their phases in a sidecar phases.csv ("file,phase_ms").
core::Result<std::vector<LaserImage>> load_laser_images(const std::filesystem::path& folder);

// The calibration as JSON ({"response_ms": ..., "sweep": [...]}, what `mrfs record
// --calibration` reads), and the response time read back from such a file.
std::string calibration_to_json(const LensCalibration& calibration);
core::Result<double> read_calibration_response_ms(const std::filesystem::path& path);

// Line length against trigger phase, with the estimate marked, as an image.
image::Image plot_calibration(const LensCalibration& calibration);

}  // namespace mrfs::rig
