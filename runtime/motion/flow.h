// Dense flow between two images of a focal stack: for every pixel p of the current image A,
// flow(p) = (dx, dy) such that the same scene point is at p + flow(p) in the other image B.
// Stored as a two-channel image::Image (dx, dy in pixels).
#pragma once

#include <string>

#include "engine/core/result.h"
#include "engine/image/image.h"

namespace mrfs::motion {

using FlowField = image::Image;  // channels == 2

inline FlowField zero_flow(int width, int height) {
  return FlowField(width, height, 2, 0.0f);
}

// Checks an image motion compensation works on: not empty, only finite pixels; and a pair the
// flow is computed between: both so, and of the same size. The message names `what`.
core::Status check_image(const image::Image& img, const std::string& what);
core::Status check_pair(const image::Image& a, const image::Image& b, const std::string& what);

// Rec. 709 luma of linear RGB (or the single channel), one float per pixel.
std::vector<float> luma(const image::Image& img);

}  // namespace mrfs::motion
