// `mrfs eval mix` and `mrfs bench mix`: fidelity of mixing rendered and captured focal stacks
// (paper section 5.2) against an accumulation-buffer ground truth of the real and virtual scene
// together, per mixing method, and the GPU cost of depth from focus and the mixing pass next to
// the sorted filter.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"

namespace mrfs::eval {

struct MixEvalOptions {
  // MR scenes (mix_<name>.mrscene); each needs mix_<name>_real.mrscene (the real world the
  // synthetic camera films) and mix_<name>_truth.mrscene (both together) beside it.
  std::vector<std::filesystem::path> scenes;
  std::filesystem::path json;    // written if not empty
  std::filesystem::path report;  // report.md and <scene>_crops.png, if not empty
  int width_px = 1024;
  int height_px = 602;
  int focal_images = 7;  // equally spaced in diopters over [far_D, near_D]
  double near_D = 4.0;
  double far_D = 0.67;
  int accum_grid = 15;  // the capture and the ground truth: grid x grid views over the aperture
};

// Methods: over; phantom (occlusion by phantom depth); paper (phantom depth, occlusion and real
// blur); paper_capture_depth (the true depth); focus (depth from focus, no phantom). Returns
// {"scenes": [{"name", "region_fraction", "methods": {"<method>": {"psnr", "ssim",
// "psnr_region", "ssim_region", "per_focus": [...]}, "focus": {..., "depth_error_D":
// {"median", "p90"}, "confident_fraction"}}}], "mean": {...}} (also written to options.json).
// The interaction region: pixels within the largest CoC of the stack of a virtual pixel that
// the true real depth occludes (where the methods can differ); its SSIM is taken over the
// region's bounding box.
core::Result<std::string> eval_mix(gpu::Context& ctx, const MixEvalOptions& options);

struct MixBenchOptions {
  std::filesystem::path scene;  // an MR scene with its _real twin
  std::filesystem::path json;
  int width_px = 1024;
  int height_px = 602;
  int focal_images = 7;
  int runs = 5;  // medians are reported
};

// {"bench": "mix", "device", "size", "focal_images", "ms_depth_from_focus", "ms_mix",
//  "ms_sorted_filter"}: median GPU milliseconds per frame (timestamp queries).
core::Result<std::string> bench_mix(gpu::Context& ctx, const MixBenchOptions& options);

}  // namespace mrfs::eval
