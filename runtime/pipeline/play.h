// `mrfs play`: one frame of the MR pipeline as far as it exists today: per eye, the
// all-in-focus render of the scene's virtual content over a frame of its recorded capture; the
// capture's focal stack at that frame (the sweep holding it, compensated for motion into the
// instant of the sweep's last frame); the rendered focal stack at its focus distances; and
// the MR stack decomposed onto the scene's layered display.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/scene/components.h"
#include "runtime/motion/compensator.h"

namespace mrfs::pipeline {

struct PlayOptions {
  std::filesystem::path scene;
  std::filesystem::path out;
  int frame = -1;    // capture frame shown; -1: the scene's CaptureBackground.frame
  int width_px = 0;  // 0: each RigCamera's own resolution
  int height_px = 0;
  // Motion compensation of the capture's stack; unset: PatchMatch for a capture of several
  // sweeps (a video), none for a single sweep (an imported still stack).
  std::optional<motion::FlowMethod> motion;
};

struct EyeOutput {
  scene::Eye eye;
  std::vector<std::filesystem::path> files;
  double raster_gpu_ms = 0;
  double composite_gpu_ms = 0;
  int width_px = 0, height_px = 0;
  double stack_gpu_ms = 0;  // the rendered focal stack: views + MPI + filter
};

struct PlayResult {
  std::vector<EyeOutput> eyes;
  std::filesystem::path capture_stack;  // capture_stack.exr; empty when none was written
  std::filesystem::path summary;        // play.json
};

core::Result<PlayResult> play(gpu::Context& ctx, const PlayOptions& options);

}  // namespace mrfs::pipeline
