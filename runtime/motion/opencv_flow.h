// The baselines of the motion-compensation evaluation: dense optical flow from OpenCV (DIS and
// Farneback) in place of PatchMatch, same convention as FlowField (A -> B), run on the CPU on
// the images' 8-bit sRGB-encoded luma.
#pragma once

#include <array>

#include "runtime/motion/flow.h"

namespace mrfs::motion {

enum class OpenCvFlow { dis, farneback };

core::Result<FlowField> opencv_flow(const image::Image& a, const image::Image& b,
                                    OpenCvFlow method);

// A 2x3 affine map of pixel coordinates: (x, y) -> (m[0] x + m[1] y + m[2], m[3] x + m[4] y +
// m[5]).
using Affine = std::array<double, 6>;

// out(p) = src(A p), bilinear, edges clamped.
image::Image warp_affine(const image::Image& src, const Affine& a);

// The global affine map A that best aligns `moving` onto `reference` (moving(A p) ~
// reference(p)), by OpenCV's ECC on the luma. For whole-image changes such as the focus
// breathing of a real sweep, not for local motion.
core::Result<Affine> register_affine(const image::Image& moving, const image::Image& reference);

}  // namespace mrfs::motion
