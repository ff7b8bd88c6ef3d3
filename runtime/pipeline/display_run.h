// `mrfs display`: a focal stack (a capture folder or a multi-part EXR stack) shown on a layered
// display whose volume follows a gaze source, frame by frame, into a file sink.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"

namespace mrfs::pipeline {

struct DisplayRunOptions {
  std::filesystem::path input;        // capture folder or .exr focal stack
  std::filesystem::path layout;       // layout JSON; empty: the defaults (2 panels over 0.6 D)
  std::filesystem::path gaze;         // gaze trace (Pupil Labs or t_s,vergence_D CSV); or:
  std::optional<double> vergence_D;   // a fixed vergence
  std::optional<std::string> solver;  // overrides the layout's
  std::optional<int> iterations;      // overrides the layout's
  std::filesystem::path out;
  int frames = 0;  // 0: one for a fixed vergence, the whole trace at `fps` for a gaze trace
  double fps = 30.0;
  std::vector<double> perceive_D;  // extra perceived views per frame (one is always at vergence)
};

struct DisplayRunResult {
  int frames = 0;
  std::vector<std::filesystem::path> files;
  std::string summary_json;  // also written to out/display.json
};

core::Result<DisplayRunResult> run_display(gpu::Context& ctx, const DisplayRunOptions& options);

}  // namespace mrfs::pipeline
