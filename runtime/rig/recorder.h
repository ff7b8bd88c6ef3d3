// Recording frames into a capture folder (capture_folder.h) as they arrive: each frame's EXR is
// written whole (to a temporary file, then renamed) before capture.json, itself rewritten
// atomically, lists it. A recording cut off at any point is a valid capture of the frames
// listed so far, and playback reads it as such.
#pragma once

#include <filesystem>

#include "engine/core/result.h"
#include "runtime/rig/capture_folder.h"
#include "runtime/rig/capture_source.h"

namespace mrfs::rig {

class CaptureRecorder {
 public:
  // Starts a recording in `folder` (created; one that already holds a capture is refused, so a
  // recording never overwrites another). `header` gives source, stack size, schedule and
  // source details; its frames must be empty.
  static core::Result<CaptureRecorder> create(const std::filesystem::path& folder, Capture header);

  // Appends a complete frame (linear RGB or RGBA); its size must match the first frame's.
  core::Status append(const Frame& frame);
  // Lists a ground-truth stack already written into the folder (relative file name).
  core::Status add_ground_truth(const GroundTruthStack& stack);

  const Capture& capture() const { return capture_; }

 private:
  explicit CaptureRecorder(Capture c) : capture_(std::move(c)) {}
  Capture capture_;
};

}  // namespace mrfs::rig
