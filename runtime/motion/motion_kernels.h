// The GPU kernels of motion compensation (shaders/patchmatch.comp, flow_concat.comp,
// flow_remap.comp), each checked against a plain C++ reference in tests/motion:
// - PatchMatch: an integer nearest-neighbour field from A to B, SSD over patch_size^2 luma
//   samples (on wide levels every patch_stride-th row and column of them), propagation by jump
//   flooding (four neighbours `jump` pixels away) and one random candidate per step; coarse to
//   fine over a luma pyramid, then (subpixel) one Lucas-Kanade step at full size;
// - concatenation of two flows (A -> B, B -> C gives A -> C);
// - remapping an image along a flow, bilinear, keeping the blur it was captured with.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <tuple>
#include <utility>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/gpu/pipeline.h"
#include "engine/gpu/resources.h"
#include "runtime/motion/flow.h"

namespace mrfs::motion {

// The search runs coarse to fine. The coarsest level (luma halved while the larger side is at
// least 64 px, at most max_levels - 1 times) starts from zero motion and makes jump_steps steps:
// the jump halves from half the level's larger side down to 1, the random search radius from
// search_radius, every second step. Each finer level starts from the coarser field, doubled,
// and makes refine_steps steps with jumps 4, 2, 1, 1, ... and a radius halving from
// refine_radius. Why a pyramid: on a single level, where one image is much blurrier than the
// other, each blurred patch finds the sharp patch that best imitates it, not the same scene
// point (sharp glyphs come out fattened into the blur's shape); at coarse levels the blur
// difference shrinks below a pixel, and the fine levels only refine that field locally.
struct PatchMatchOptions {
  int patch_size = 13;  // odd; 9 fits moving objects better but follows blur differences more
  // On levels at least sparse_min_width wide, every patch_stride-th row and column of the patch
  // window is compared (1: all of them), for the search only (the subpixel step reads the whole
  // patch): the patch keeps its reach at a fraction of the samples. Only wide levels, because
  // there a 13x13 window spans fewer details, so neighbouring samples tell less that is new.
  // Chosen by eval motion at 1024x602 (every condition of its subset within 0.2 dB of dense
  // patches, 2.5x faster); at 256 px the stride lost up to 0.9 dB, hence the width.
  int patch_stride = 2;
  int sparse_min_width = 512;
  int jump_steps = 16;
  int search_radius = 16;  // pixels, at the coarsest level's first step
  int max_levels = 8;      // 1: a single level, as in the paper
  int refine_steps = 6;
  int refine_radius = 3;
  uint32_t seed = 1;
  bool subpixel = true;  // refine the integer field by one Lucas-Kanade step per patch
};
core::Status validate(const PatchMatchOptions& options);

// The sizes of the pyramid levels, finest (the image) first.
std::vector<std::pair<int, int>> pyramid_sizes(const PatchMatchOptions& options, int width,
                                               int height);
// Luma at half size ((w + 1) / 2 x (h + 1) / 2), 2x2 box average, edges clamped.
std::vector<float> half_size_luma(const std::vector<float>& luma, int width, int height);
// The image's luma at each of those sizes (halved from the one before), finest first.
std::vector<std::vector<float>> luma_pyramid(const image::Image& img,
                                             const std::vector<std::pair<int, int>>& sizes);
// The integer offsets of a coarser level as the start of a width x height level: each pixel
// takes its coarse pixel's offset, doubled.
FlowField upsample_offsets(const FlowField& coarse, int width, int height);

// The patch stride of the search on a level `width` pixels wide.
int patch_stride_at(const PatchMatchOptions& options, int width);

// The jump length and search radius of `step` on a level of width x height (what the kernels
// and the references both use).
struct PatchMatchStep {
  int jump, search;
};
PatchMatchStep patchmatch_step(const PatchMatchOptions& options, int width, int height,
                               bool coarsest, int step);

// Where a PatchMatch flow's time goes, level by level (coarsest last, as sizes are listed).
struct PatchMatchLevelTiming {
  int width = 0, height = 0;
  int passes = 0;      // the initialisation, the search steps and the subpixel refinement
  double gpu_ms = 0;   // the level's passes (timestamp queries)
  double host_ms = 0;  // the rest of its wall time: uploads, the read back, the upsampling
};

class MotionKernels {
 public:
  static core::Result<std::unique_ptr<MotionKernels>> create(gpu::Context& ctx);
  ~MotionKernels();

  // gpu_ms, when given, receives the GPU time of the call's passes.
  core::Result<FlowField> patchmatch(const image::Image& a, const image::Image& b,
                                     const PatchMatchOptions& options, double* gpu_ms = nullptr);
  // The levels of the last patchmatch() call, finest first.
  const std::vector<PatchMatchLevelTiming>& last_levels() const { return last_levels_; }
  core::Result<FlowField> concatenate(const FlowField& ab, const FlowField& bc,
                                      double* gpu_ms = nullptr);
  // RGB of src at p + flow(p); alpha 1 where that lies inside the image, else 0.
  core::Result<image::Image> remap(const image::Image& src, const FlowField& flow,
                                   double* gpu_ms = nullptr);

 private:
  explicit MotionKernels(gpu::Context& ctx) : ctx_(ctx) {}
  core::Status init();
  core::Status ensure_size(int width, int height);
  // One pyramid level: from zero (init null) or from init's integer offsets.
  core::Result<FlowField> patchmatch_level(const std::vector<float>& la,
                                           const std::vector<float>& lb, int width, int height,
                                           const FlowField* init, const PatchMatchOptions& o,
                                           bool subpixel, double* gpu_ms);

  gpu::Context& ctx_;
  std::vector<PatchMatchLevelTiming> last_levels_;
  // What a patchmatch.comp pass does (its specialisation constant 2).
  enum class PatchPass : int32_t { search = 0, init_at_zero = 1, subpixel = 2, init_from_flow = 3 };
  // patchmatch.comp built for one patch (radius, stride) and pass: its specialisation constants.
  // One pipeline per pass, not a push constant, because lavapipe runs every branch of a shader
  // (masked, not skipped): with all passes in one pipeline each paid for the others' code. A
  // descriptor set per ping-pong direction: set i reads flow_[i], cost_[i] and writes the other.
  struct PatchMatchPipeline {
    gpu::ComputePipeline pipeline;
    VkDescriptorSet sets[2] = {};
  };
  // The pipeline for a patch, built on first use.
  core::Result<PatchMatchPipeline*> patchmatch_pipeline(int radius, int stride, PatchPass pass);
  core::Status write_patch_sets(PatchMatchPipeline& p);

  std::map<std::tuple<int, int, PatchPass>, PatchMatchPipeline> patchmatch_;
  gpu::ComputePipeline concat_, remap_;
  gpu::TimestampQueries timestamps_;
  int width_ = 0, height_ = 0;
  // luma A, luma B (staging for the images the search reads), flows and costs (ping-pong), a
  // second flow, an RGBA image in and out.
  gpu::Buffer luma_a_, luma_b_, flow_[2], cost_[2], flow_b_, rgba_in_, rgba_out_;
  gpu::Image2D luma_image_a_, luma_image_b_;
  gpu::BufferView flow_views_[2], cost_views_[2];  // of flow_ and cost_, as patchmatch reads them
  VkDescriptorSet concat_set_ = VK_NULL_HANDLE, remap_set_ = VK_NULL_HANDLE;
};

}  // namespace mrfs::motion
