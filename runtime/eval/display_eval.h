// `mrfs eval decompose` (paper Fig. 10 and Table 2) and `mrfs eval display` (Fig. 11): how well
// and how fast the layered-display decomposition meets its target focal stack, and what an eye
// sees on varifocal and gaze-contingent layered displays when the eye tracker errs.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"

namespace mrfs::eval {

struct DecomposeEvalOptions {
  std::filesystem::path scene = "content/eval/scene_a_slats.mrscene";
  std::filesystem::path json;    // written if not empty
  std::filesystem::path report;  // report.md and plots, if not empty
  int width_px = 1024;
  int height_px = 602;
  int iterations = 100;          // convergence curves: iterations 1..N
  double vergence_D = 2.0;       // where the user looks
  double tracker_error_D = 0.3;  // the volume is centred at vergence + error
  int timing_iterations = 10;    // per timed run
  int timing_runs = 5;           // medians are reported
};

// {"convergence": {"sart": {"psnr": [...], "ssim": [...]}, "weighted": {...} (every iteration
//                  weighted, the paper's), "weighted_then_plain": {...} (the default: 3 weighted),
//                  "fourier": {"psnr", "ssim", "ms"}, "fourier_refined": {... + 1 SART}},
//  "timing": [{"layout": "2L-0.6D", "focal_images", "sart": {"precompute_ms", "iteration_ms"},
//              "weighted": {...}, "fourier": {"ms"}}, ...]}
// Quality: mean PSNR / SSIM (sRGB) of the perceived image at every focal image's distance
// against that focal image; list entry k is iteration k + 1.
core::Result<std::string> eval_decompose(gpu::Context& ctx, const DecomposeEvalOptions& options);

struct DecomposeBenchOptions {
  std::filesystem::path scene = "content/eval/scene_a_slats.mrscene";  // supplies the capture
  std::filesystem::path json;
  int width_px = 1024;
  int height_px = 602;
  double vergence_D = 2.0;
  int iterations = 10;  // per run
  int runs = 5;         // medians, after one untimed run
};

// {"bench": "decompose", "layouts": [{"layout", "focal_images", "sart": {"precompute_ms",
// "iteration_ms"}, "weighted": {...}, "fourier": {"ms"}}]}: GPU times (timestamp queries) of
// SART and weighted SART, CPU wall time of the fourier solve, for 2L-0.6D, 3L-0.6D, 3L-1.2D.
core::Result<std::string> bench_decompose(gpu::Context& ctx, const DecomposeBenchOptions& options);

struct DisplayEvalOptions {
  std::vector<std::filesystem::path> scenes;  // for the image-quality part
  std::filesystem::path json;
  std::filesystem::path report;
  int width_px = 1024;
  int height_px = 602;
  double vergence_D = 2.0;
  int iterations = 4;  // weighted SART iterations on the scenes: the product's default
  // ... and on the gratings, which show what the display can do: full-contrast detail at up to
  // 20 cpd converges more slowly than scene content (4 iterations leave the layered contrast
  // near 0.5-0.75 where 20 reach 0.8-0.93).
  int grating_iterations = 20;
  double grating_px_per_deg = 60;  // resolves the 20 cpd gratings (Nyquist: 40)
  int max_cpd = 20;                // gratings 1, 2, ..., max_cpd cycles per degree
  double offset_step_D = 0.05;     // offsets -0.6..0.6 D in these steps
};

// {"contrast": {"cpd", "offsets_D", "errors_D", "layouts": {name: {"mean_contrast": [per
//   offset], "contrast": [[per cpd] per offset], "mean_contrast_over_error": [per error]}}},
//  "quality": [{"scene", "errors_D", "layouts": {name: {"psnr": [...], "ssim": [...]}}}]}
core::Result<std::string> eval_display(gpu::Context& ctx, const DisplayEvalOptions& options);

}  // namespace mrfs::eval
