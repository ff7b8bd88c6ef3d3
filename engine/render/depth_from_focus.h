// Depth from focus: the real world's depth per pixel estimated from the captured focal stack
// itself, so that real objects occlude virtual ones where nobody authored a phantom (beyond
// the paper, which takes depth from phantom geometry). On the GPU, through the frame graph:
// 1. the focus measure of every image (squared modified Laplacian of the luma),
// 2. summed over a window, the sharpest image per pixel, its focus distance refined by a
//    Gaussian through its neighbours, a confidence and the sharpest image's colour,
// 3. unconfident pixels, and those next to a depth edge, filled edge-aware from the kept
//    estimates (joint bilateral passes at steps 1, 2, 4, ... guided by that colour); pixels
//    nothing reaches are far (0 D).
// Textureless surfaces have no focus measure: they are only as good as the fill.
#pragma once

#include <memory>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/gpu/pipeline.h"
#include "engine/gpu/resources.h"
#include "engine/image/image.h"

namespace mrfs::render {

struct DepthFromFocusOptions {
  int window_px = 2;            // the focus measure is summed over (2w+1)^2 pixels
  // The focus measure per pixel of an untextured surface (sensor noise): the confidence is
  // low where the window's peak measure is near it.
  float noise_per_px = 2.5e-4f;
  float min_confidence = 0.2f;  // estimates below it are filled
  // Estimates within edge_radius px of a confident estimate more than max_step_D away are
  // filled too (the window straddles a depth edge there).
  int edge_radius_px = 3;
  float max_step_D = 0.5f;
  int fill_passes = 7;          // steps 1, 2, 4, ..., 2^(passes-1) px
  float fill_sigma = 0.1f;      // colour similarity of the fill (square-root encoded)
};

struct DepthFromFocusResult {
  image::Image depth_D;     // 1 channel, diopters (0 = far where nothing reached)
  image::Image confidence;  // 1 channel, the estimate's confidence in [0, 1] before the fill
  image::Image kept;        // 1 channel: 1 where the estimate was kept, 0 where filled
  image::Image all_in_focus;  // RGBA: per pixel the colour of the sharpest image
  double gpu_ms = 0;
  double confident_fraction() const;  // of pixels whose estimate was kept
};

// Checks the stack (two or more images of one size, distinct finite focus distances) and the
// options; the message names what is wrong.
core::Status validate_depth_from_focus(const image::FocalStack& stack,
                                       const DepthFromFocusOptions& options);

class DepthFromFocus {
 public:
  static core::Result<std::unique_ptr<DepthFromFocus>> create(gpu::Context& ctx);
  ~DepthFromFocus();
  core::Result<DepthFromFocusResult> estimate(const image::FocalStack& stack,
                                              const DepthFromFocusOptions& options = {});

 private:
  explicit DepthFromFocus(gpu::Context& ctx) : ctx_(ctx) {}
  core::Status init();
  core::Status ensure_images(int width, int height, int images);

  gpu::Context& ctx_;
  gpu::ComputePipeline luma_, measure_, rows_, estimate_, edge_rows_, seed_, fill_;
  gpu::TimestampQueries timestamps_;
  gpu::Image2D captured_, luma_img_, measure_img_, row_sums_, estimate_img_, guide_, state_[2];
  gpu::Buffer focus_;
};

}  // namespace mrfs::render
