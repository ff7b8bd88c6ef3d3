// `mrfs eval render` (Table 1 of the paper) and `mrfs bench render`: quality of the focal-stack
// renderers against the accumulation-buffer ground truth, in their MR frame, and their GPU times.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"

namespace mrfs::eval {

struct RenderEvalOptions {
  std::vector<std::filesystem::path> scenes;  // each with a CaptureBackground
  std::filesystem::path json;                 // written if not empty
  std::filesystem::path report;               // folder for report.md and images; if not empty
  int width_px = 1024;
  int height_px = 602;
  int focal_images = 7;  // focus distances equally spaced in diopters over [far_D, near_D]
  double near_D = 4.0;
  double far_D = 0.67;
  int accum_grid = 31;  // ground truth: grid x grid views over the aperture's bounding square
  int timing_runs = 3;  // runs per timed method; each stage's median is reported
};

// Returns the JSON document (also written to options.json):
// {"scenes": [{"name", "methods": {"ddc": {psnr, ssim, ms_views, ms_filter},
//                                  "five"/"stereo": {psnr, ssim, ms_views, ms_naive, ms_sorted}}}]}
// PSNR / SSIM compare sRGB-encoded composites over the capture frame nearest each focus
// distance, averaged over the focal images; times are GPU milliseconds (timestamp queries),
// each stage's median over timing_runs runs, a stack's time the sum of its stages'.
core::Result<std::string> eval_render(gpu::Context& ctx, const RenderEvalOptions& options);

struct RenderBenchOptions {
  std::filesystem::path scene;
  std::filesystem::path json;
  int width_px = 1024;
  int height_px = 602;
  int focal_images = 7;
  int frames = 5;  // runs per method; medians are reported
  std::vector<std::string> methods;  // by name ("ddc", "five_spans", ...); empty: all
};

// Per method (ddc; five and stereo, each sorted and naive): median GPU time of every stage
// and the peak GPU memory, as JSON (also written to options.json).
core::Result<std::string> bench_render(gpu::Context& ctx, const RenderBenchOptions& options);

// Focus distances equally spaced in diopters from near_D to far_D (near first).
std::vector<double> focus_sweep(double near_D, double far_D, int count);

}  // namespace mrfs::eval
