// `mrfs record`: frames from a capture source into a capture folder, tagged with the lens
// schedule's focus distances. Sources: "aravis:<device id>" (a GigE Vision / USB3 Vision camera,
// hardware-triggered by the signal generator that also drives the lens, or free running) and
// "synthetic:<scene.mrscene>" (the scene filmed through the lens model, with a ground-truth
// stack per focal stack in <out>/ground_truth/).
#pragma once

#include <chrono>
#include <filesystem>
#include <string>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "runtime/rig/capture_source.h"
#include "runtime/rig/lens_schedule.h"

namespace mrfs::pipeline {

struct RecordOptions {
  std::string source;  // aravis:ID | synthetic:SCENE
  int frames = 0;      // complete frames to record
  std::filesystem::path out;
  rig::LensSchedule schedule;
  rig::CaptureConfig camera;  // aravis: pixel format, gain, region, trigger
  int width = 0, height = 0;  // synthetic: 0 keeps the scene camera's resolution
  int accum_grid = 9;         // synthetic: views per side over the aperture
  int exposure_samples = 1;   // synthetic: instants averaged per exposure
  bool ground_truth = true;   // synthetic
  std::chrono::milliseconds give_up_after{15000};  // aravis: no frame for this long
  size_t queue_frames = 16;  // frames that may wait for the disk before a camera's are dropped
};

struct RecordSummary {
  int frames = 0;
  int ground_truth_stacks = 0;
  rig::StreamStatistics statistics;
  uint64_t dropped_writing = 0;  // frames the disk queue had no room for (also in capture.json)
  size_t deepest_queue = 0;      // the most frames that waited for the disk at once
  std::string source;
};

// A synthetic source renders on a Vulkan device of its own.
core::Result<RecordSummary> record(const RecordOptions& options);

}  // namespace mrfs::pipeline
