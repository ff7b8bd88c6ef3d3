// Motion compensation of a captured focal stack (paper section 4.2). Frames arrive one at a
// time, each at one focus; the compensator keeps the recent ones and, for the newest (the
// "current" image), computes
// - the flow to its direct predecessor (the previous frame, one focus step away), and
// - the flow to the last image captured at the same focus, unless that is the predecessor or
//   too far back for any chain to use (both happen to the nearest and farthest focus of
//   alternating sweeps);
// the flows to the latest image of every other focus are concatenations of these with the
// flows that earlier frames computed (the shortest chain wins; same-focus links on ties): at
// most F - 1 per frame. Each focus's
// latest image is then remapped into the current image's geometry along its flow, keeping the
// blur it was captured with: the focal stack as it would look at the current instant.
#pragma once

#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/image/image.h"
#include "runtime/motion/flow.h"
#include "runtime/motion/motion_kernels.h"

namespace mrfs::motion {

enum class FlowMethod {
  none,        // no compensation: each focus's latest image as captured
  patchmatch,  // the paper's PatchMatch with jump flooding (GPU)
  dis,         // OpenCV DIS optical flow (CPU)
  farneback,   // OpenCV Farneback optical flow (CPU)
};
const char* flow_method_name(FlowMethod method);
core::Result<FlowMethod> parse_flow_method(const std::string& name);

struct CompensatorOptions {
  FlowMethod method = FlowMethod::patchmatch;
  PatchMatchOptions patchmatch;
  bool same_focus_flow = true;
};

struct MotionTimings {
  double flow_ms = 0;    // GPU time for PatchMatch, CPU wall time for the OpenCV flows
  double concat_ms = 0;  // GPU
  double remap_ms = 0;   // GPU
  int flows = 0;         // flows computed for this frame
  int concatenations = 0;
};

struct CompensatedStack {
  image::FocalStack stack;          // RGB, one image per focus index (focus_D from push)
  std::vector<image::Image> valid;  // per image: 1 where the remapped sample lay inside
  std::vector<int> age;             // frames between each image's capture and the current
  MotionTimings timings;
};

class MotionCompensator {
 public:
  // focal_images: F, the number of focus indices; kernels: needed for patchmatch (and used
  // for concatenation and remapping by every method), may be null for `none`.
  static core::Result<std::unique_ptr<MotionCompensator>> create(MotionKernels* kernels,
                                                                 size_t focal_images,
                                                                 CompensatorOptions options);

  // Adds the newest frame (linear RGB) captured at focus `focus_index` (focused at focus_D).
  // Returns the compensated stack at its instant once every focus index has been seen.
  core::Result<std::optional<CompensatedStack>> push(const image::Image& frame, size_t focus_index,
                                                     double focus_D);

 private:
  struct Link {
    FlowField flow;
    int links = 0;  // flows concatenated
  };
  struct Entry {
    image::Image image;
    size_t focus = 0;
    double focus_D = 0;
    std::map<int, Link> to_older;  // by age (1 = the predecessor)
  };
  MotionCompensator(MotionKernels* kernels, size_t focal_images, CompensatorOptions options)
      : kernels_(kernels), focal_images_(focal_images), options_(std::move(options)) {}
  core::Result<FlowField> flow(const image::Image& a, const image::Image& b, MotionTimings& t);

  MotionKernels* kernels_;
  size_t focal_images_;
  CompensatorOptions options_;
  std::deque<Entry> history_;  // oldest first; the window is 2F - 1 frames
};

}  // namespace mrfs::motion
