// The baselines of the motion-compensation evaluation: dense optical flow from OpenCV (DIS and
// Farneback) in place of PatchMatch, same convention as FlowField (A -> B), run on the CPU on
// the images' 8-bit sRGB-encoded luma.
#pragma once

#include "runtime/motion/flow.h"

namespace mrfs::motion {

enum class OpenCvFlow { dis, farneback };

core::Result<FlowField> opencv_flow(const image::Image& a, const image::Image& b,
                                    OpenCvFlow method);

}  // namespace mrfs::motion
