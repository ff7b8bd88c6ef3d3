// Opening capture sources by name, for `mrfs record` and `mrfs run`:
//   aravis:ID[,ID2]   GigE Vision / USB3 Vision cameras (one per eye where two are given)
//   playback:DIR      a recorded capture folder, played at the pace of its timestamps
//   synthetic:SCENE   a scene filmed through the lens model (rig/synthetic_capture.h)
// Each opened source comes with the lens schedule that groups its frames into focal stacks.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "runtime/rig/capture_source.h"
#include "runtime/rig/lens_schedule.h"
#include "runtime/rig/synthetic_capture.h"

namespace mrfs::pipeline {

struct SourceSpec {
  std::string kind;                  // aravis | playback | synthetic
  std::vector<std::string> targets;  // device ids, or one folder or scene
  std::string text;                  // as given
};
// Names what is wrong: an unknown kind, a missing target, two targets where one is allowed.
core::Result<SourceSpec> parse_source_spec(const std::string& text);

struct SourceOptions {
  rig::LensSchedule schedule;  // aravis and synthetic: the lens drive; playback: from the folder
  rig::CaptureConfig camera;   // aravis: pixel format, gain, region, trigger
  int width = 0, height = 0;   // synthetic: 0 keeps the scene camera's resolution
  int accum_grid = 9;          // synthetic: views per side over the aperture
  int exposure_samples = 1;    // synthetic
  bool ground_truth = true;    // synthetic
  bool loop = true;            // playback: start again at the end
  bool realtime = true;        // playback: pace frames by their timestamps
};

struct OpenedSource {
  // A synthetic source renders on its own Vulkan device, so that it can run on a capture
  // thread beside the pipeline's work (a device's queue is used by one thread at a time).
  // Declared first: destroyed after the source that uses it.
  std::unique_ptr<gpu::Context> own_context;
  std::unique_ptr<rig::CaptureSource> source;
  rig::SyntheticCapture* synthetic = nullptr;  // the source, when it is synthetic
  rig::LensSchedule schedule;                  // groups its frames into stacks
  std::string info_json;                       // what it is, for capture and run metadata
};

// Opens target `index` of the spec (configured, not started).
core::Result<OpenedSource> open_source(const SourceSpec& spec, size_t index,
                                       const SourceOptions& options);

// The schedule a recorded capture was made with, or, for one without (imported stills), a
// sawtooth over its first sweep's focus distances in the order they were captured.
core::Result<rig::LensSchedule> capture_schedule(const std::filesystem::path& folder);

}  // namespace mrfs::pipeline
