// Decomposition of a focal stack onto the panels of a layered display (paper section 6.1):
// conventional or weighted SART as Vulkan compute passes, or a per-frequency least-squares
// solve on the CPU followed by optional SART refinement.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/gpu/pipeline.h"
#include "engine/gpu/resources.h"
#include "engine/image/image.h"
#include "runtime/display/layer_kernels.h"
#include "runtime/display/layout.h"

namespace mrfs::display {

// The fourier solver's per-layout state (the gains of every frequency's least-squares system),
// built once; defined in fourier.cpp.
struct FourierPlan;
struct FourierPlanDeleter {
  void operator()(FourierPlan* plan) const;
};
using FourierPlanPtr = std::unique_ptr<FourierPlan, FourierPlanDeleter>;
FourierPlanPtr make_fourier_plan(const Layout& layout);

struct DecompositionTimings {
  double precompute_ms = 0;  // GPU: the weighted, convolved focal stack (per frame)
  double iterations_ms = 0;  // GPU: all SART iterations
  int iterations = 0;
  double fourier_ms = 0;  // CPU wall time of the frequency-domain solve (fourier solver only)
  double iteration_ms() const { return iterations ? iterations_ms / iterations : 0.0; }
};

// The images of a display's panels (linear RGB, in [0, max_value]) and where they sit.
struct PanelImages {
  std::vector<image::Image> images;  // near panel first
  std::vector<double> panel_D;
  DecompositionTimings timings;
};

class Decomposer {
 public:
  // Builds the kernels for the layout (once: a gaze change only moves the volume) and the GPU
  // buffers for its processing size.
  static core::Result<std::unique_ptr<Decomposer>> create(gpu::Context& ctx, const Layout& layout);
  ~Decomposer();

  const Layout& layout() const { return layout_; }
  // Moves the volume centre (vergence), keeping every precomputed kernel.
  void set_center(double center_D) { layout_ = centred_at(layout_, center_D); }

  struct Options {
    int iterations = -1;  // -1: the layout's count
    // SART starts from these panel images instead of zero (refinement of another solution).
    const std::vector<image::Image>* initial = nullptr;
    // Called after every iteration with the current panels (slow: reads them back each time).
    // For the fourier solver, the refinement iterations.
    std::function<void(int iteration, const PanelImages& panels)> on_iteration;
  };

  // `target` holds linear RGB(A) images at stack_focus_D(layout()) in the processing size; the
  // result uses the layout's solver. Alpha is ignored.
  core::Result<PanelImages> decompose(const image::FocalStack& target, const Options& options);
  core::Result<PanelImages> decompose(const image::FocalStack& target) {
    return decompose(target, Options{});
  }

 private:
  Decomposer(gpu::Context& ctx, const Layout& layout) : ctx_(ctx), layout_(layout) {}
  core::Status init();
  core::Status check_target(const image::FocalStack& target) const;
  // A pass with its kernels built in (layer_kernels.glsl): their radii as specialization
  // constants, their weights in a buffer of its own. SART's iteration for one panel
  // (layer_sart.comp) or up to 8 focal images of one panel's target (layer_target.comp).
  struct KernelPass {
    int panel = 0;
    gpu::ComputePipeline pipeline;
    gpu::Buffer kernels;
    VkDescriptorSet sets[2] = {};  // SART: sets[i] reads panel_images_[i]; target: sets[0]
  };
  core::Result<KernelPass> make_kernel_pass(std::span<const uint32_t> spirv,
                                            std::span<const gpu::DescriptorBinding> bindings,
                                            size_t push_bytes, std::span<const int32_t> spec,
                                            const std::vector<float>& floats, int panel);
  // SART's passes (one per panel), the target's, or the target's with plain SART's beside it.
  enum class PassSet { sart, target, target_with_plain };
  // The passes of a set for `kernels`, built when first needed and kept.
  core::Result<std::vector<KernelPass>*> kernel_passes(const LayerKernels& kernels, PassSet set);
  core::Result<std::vector<KernelPass>> make_sart_passes(const LayerKernels& kernels);
  core::Result<std::vector<KernelPass>> make_target_passes(const LayerKernels& kernels, bool plain);
  // Copies the stack and the starting panels from their staging buffers into the images.
  core::Result<double> upload_inputs();
  // How precompute() makes equation 4's target for the active kernels: by convolving the stack
  // (and beside it plain SART's, every weight 1, for plain iterations after the weighted ones),
  // or, for the plain kernels, by copying the plain target that the weighted phase made.
  enum class Target { convolve, convolve_with_plain, copy_plain };
  core::Result<double> precompute(Target target);
  core::Result<double> iterate(int count, int& current);
  // The panels the last iterate() left (read back into panels_).
  PanelImages read_panels() const;
  // SART from options.initial (or zero): the first weighted_iterations with the weights of
  // equation 3, the rest plain.
  core::Result<PanelImages> run_sart(const image::FocalStack& target, const Options& options,
                                     int weighted_iterations);

  gpu::Context& ctx_;
  Layout layout_;
  FourierPlanPtr fourier_plan_;  // built on first use
  LayerKernels weighted_, plain_;
  const LayerKernels* active_ = nullptr;  // the phase's kernels
  std::map<std::pair<const LayerKernels*, PassSet>, std::vector<KernelPass>> kernel_passes_;
  gpu::TimestampQueries timestamps_;
  // The passes read the stack and the panels from images (the images of each stacked
  // vertically): llvmpipe loads an image texel with one gather, a buffer element lane by lane.
  // stack_ and panels_ (the starting panels in, the result out) are their host-visible staging
  // copies.
  gpu::Image2D stack_image_, panel_images_[2];
  gpu::Buffer stack_, target_, plain_target_, panels_;
};

// What an eye focused at eye_focus_D sees on the panels (the forward model of equation 1): RGB.
image::Image perceive(const PanelImages& panels, const Layout& layout, double eye_focus_D);

// The least-squares solution of equation 1 per spatial frequency (the eye PSFs are symmetric,
// so each frequency is a real N x N system, Tikhonov-regularised by fourier_regularization),
// clamped to [0, max_value]. Images are reflected at their borders to a size the FFT handles
// well. CPU (OpenCV's DFT), one thread per colour channel; `plan` (from make_fourier_plan for
// this layout) saves solving the systems again.
core::Result<PanelImages> solve_fourier(const Layout& layout, const image::FocalStack& target,
                                        const FourierPlan* plan = nullptr);

}  // namespace mrfs::display
