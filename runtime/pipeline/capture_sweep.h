// The captured focal stack at a frame of a recording: the sweep of F consecutive frames that
// holds it (F: the capture's number of focus distances), every focus's image motion-compensated
// into the instant of the sweep's last frame (paper section 4.2), at width x height. The sweep
// before it is fed first, so that the same-focus flows find their images. `play` and the
// editor's preview show a frame of a recording this way.
#pragma once

#include <optional>
#include <string>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/image/image.h"
#include "runtime/motion/compensator.h"
#include "runtime/rig/capture_folder.h"

namespace mrfs::pipeline {

struct CaptureSweep {
  image::FocalStack stack;  // near focus first
  image::Image depth_m;     // the depth stored with the sweep's last frame; empty if none
  size_t first = 0, last = 0;
  motion::FlowMethod method = motion::FlowMethod::none;
  motion::MotionTimings timings;  // of the last frame: what each new frame costs
};

// `asked` unset: PatchMatch for a capture of several sweeps, none for a single sweep (an
// imported still stack: usually static, and long flow chains through its blurred images would
// only distort it). Progress lines start with log_prefix.
core::Result<CaptureSweep> capture_sweep(gpu::Context& ctx, const rig::Capture& capture,
                                         size_t frame, std::optional<motion::FlowMethod> asked,
                                         int width, int height,
                                         const std::string& log_prefix = "capture");

}  // namespace mrfs::pipeline
