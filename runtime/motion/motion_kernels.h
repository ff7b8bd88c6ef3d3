// The GPU kernels of motion compensation (shaders/patchmatch.comp, flow_concat.comp,
// flow_remap.comp), each checked against a plain C++ reference in tests/motion:
// - PatchMatch: an integer nearest-neighbour field from A to B, SSD over patch_size^2 luma
//   samples, propagation by jump flooding (four neighbours `jump` pixels away; the jump halves
//   every step from half the image's larger side down to 1) and one random candidate per step
//   within a radius that halves every second step; then (subpixel) one Lucas-Kanade step;
// - concatenation of two flows (A -> B, B -> C gives A -> C);
// - remapping an image along a flow, bilinear, keeping the blur it was captured with.
#pragma once

#include <cstdint>
#include <memory>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/gpu/pipeline.h"
#include "engine/gpu/resources.h"
#include "runtime/motion/flow.h"

namespace mrfs::motion {

struct PatchMatchOptions {
  int patch_size = 9;  // odd
  int jump_steps = 16;
  int search_radius = 16;  // pixels, at the first step
  uint32_t seed = 1;
  bool subpixel = true;  // refine the integer field by one Lucas-Kanade step per patch
};
core::Status validate(const PatchMatchOptions& options);

// The jump length and search radius of step i for an image of width x height (what the
// kernels and the references both use).
int jump_length(int width, int height, int step);
int search_radius(const PatchMatchOptions& options, int step);

class MotionKernels {
 public:
  static core::Result<std::unique_ptr<MotionKernels>> create(gpu::Context& ctx);
  ~MotionKernels();

  // gpu_ms, when given, receives the GPU time of the call's passes.
  core::Result<FlowField> patchmatch(const image::Image& a, const image::Image& b,
                                     const PatchMatchOptions& options, double* gpu_ms = nullptr);
  core::Result<FlowField> concatenate(const FlowField& ab, const FlowField& bc,
                                      double* gpu_ms = nullptr);
  // RGB of src at p + flow(p); alpha 1 where that lies inside the image, else 0.
  core::Result<image::Image> remap(const image::Image& src, const FlowField& flow,
                                   double* gpu_ms = nullptr);

 private:
  explicit MotionKernels(gpu::Context& ctx) : ctx_(ctx) {}
  core::Status init();
  core::Status ensure_size(int width, int height);

  gpu::Context& ctx_;
  gpu::ComputePipeline patchmatch_, concat_, remap_;
  gpu::TimestampQueries timestamps_;
  int width_ = 0, height_ = 0;
  // luma A, luma B, flows and costs (ping-pong), a second flow, an RGBA image in and out.
  gpu::Buffer luma_a_, luma_b_, flow_[2], cost_[2], flow_b_, rgba_in_, rgba_out_;
  VkDescriptorSet patch_sets_[2] = {}, concat_set_ = VK_NULL_HANDLE, remap_set_ = VK_NULL_HANDLE;
};

}  // namespace mrfs::motion
