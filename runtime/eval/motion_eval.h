// `mrfs eval motion` (the paper's Fig. 8) and `mrfs bench motion`.
//
// eval: synthetic focal stack videos (rig::SyntheticCapture) of the scenes in
// content/synthetic/, for each number of focal images and interval between them; every
// method (none, patchmatch, dis, farneback) compensates each stack at its last frame and is
// scored (PSNR / SSIM, sRGB) per focal image against the ground truth, the stack rendered at
// that instant. Plus a real-data check (the keyboard sweep shaken per frame) and the time per
// stack against resolution and focal images.
// bench: per-stage GPU times (flow, concatenation, remap) per stack for 2, 3, 5 and 7 focal
// images at 1024x602.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "runtime/motion/compensator.h"

namespace mrfs::eval {

struct MotionEvalOptions {
  std::vector<std::filesystem::path> scenes;  // default: content/synthetic/*.mrscene
  std::vector<int> focal_images = {2, 3, 5, 7};
  std::vector<double> intervals_D = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
  double nearest_D = 4.0;  // focus of the first image; the others `interval` further each
  int width = 256, height = 150;
  int accum_grid = 5;
  int stacks = 2;  // scored per condition
  std::vector<motion::FlowMethod> methods = {
      motion::FlowMethod::none, motion::FlowMethod::patchmatch, motion::FlowMethod::dis,
      motion::FlowMethod::farneback};
  motion::PatchMatchOptions patchmatch;
  std::filesystem::path keyboard;  // shared focal sweep for the real-data check; empty: skip
  std::vector<std::pair<int, int>> timing_sizes = {{256, 150}, {512, 302}, {1024, 602}};
  std::filesystem::path json, report;
};

core::Result<std::string> eval_motion(gpu::Context& ctx, const MotionEvalOptions& options);

struct MotionBenchOptions {
  int width = 1024, height = 602;
  std::vector<int> focal_images = {2, 3, 5, 7};
  motion::PatchMatchOptions patchmatch;
  std::filesystem::path keyboard;  // frames to time on (real texture); empty: a generated pattern
  std::filesystem::path json;
};

core::Result<std::string> bench_motion(gpu::Context& ctx, const MotionBenchOptions& options);

}  // namespace mrfs::eval
