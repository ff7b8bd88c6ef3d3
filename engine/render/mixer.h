// Mixing of the rendered focal stack J_r with the captured one J' into the MR focal stack
// J_mr (paper section 5.2), on the GPU (shaders/mix.comp), one pass per focal image through
// the frame graph. The captured blur stays untouched; the rendered stack, whose MPI filter has
// already left out planes behind the real surface (FocalStackSetup::real_depth_D), is mixed in
// by the mode (scene::MixMode):
// - over: J_r over J';
// - phantom: virtual pixels behind the real surface at the pixel are discarded;
// - paper: each real pixel's defocus PSF at the image's focus (its CoC from its depth and the
//   rig camera's aperture) covers the virtual pixels behind it, never those in front: their
//   colour and alpha are attenuated by the coverage so that the captured colour (holding the
//   real blur) shows through.
#pragma once

#include <memory>
#include <vector>

#include "engine/core/result.h"
#include "engine/gpu/context.h"
#include "engine/gpu/pipeline.h"
#include "engine/gpu/resources.h"
#include "engine/image/image.h"
#include "engine/optics/lens.h"
#include "engine/scene/components.h"

namespace mrfs::render {

struct MixInputs {
  const image::FocalStack* rendered = nullptr;            // RGBA premultiplied (J_r)
  const std::vector<image::Image>* virtual_depth_D = nullptr;  // RenderedFocalStack::depth_D
  const image::FocalStack* captured = nullptr;            // RGB(A) at the same focus distances
  const image::Image* real_depth_D = nullptr;  // 1 channel, diopters, 0 = far; not for `over`
  optics::LensModel lens;                      // the rig camera's (its aperture sets the PSFs)
  double tolerance_D = 0.0;  // occlusion margin (occlusion_tolerance_D of the MPI settings)
};

struct MixedStack {
  image::FocalStack stack;  // RGB, linear light
  double gpu_ms = 0;        // the mixing passes (timestamp queries)
};

// Disk PSF of a real pixel: radius r = max(0.5, CoC radius) in steps of 1/16 px; a tap at
// distance d px weighs clamp(r + 0.5 - d, 0, 1). 1 / the sum of the weights of each radius
// 0.5 + k/16 up to max_radius_px, so every PSF sums to one.
std::vector<float> psf_normalizers(double max_radius_px);

// Checks the inputs against each other: sizes, focus distances, finite non-negative depths;
// the message names what does not match.
core::Status validate(const MixInputs& in, scene::MixMode mode);

class Mixer {
 public:
  static core::Result<std::unique_ptr<Mixer>> create(gpu::Context& ctx);
  ~Mixer();
  core::Result<MixedStack> mix(const MixInputs& in, scene::MixMode mode);

 private:
  explicit Mixer(gpu::Context& ctx) : ctx_(ctx) {}
  core::Status init();
  core::Status ensure_images(int width, int height, int images);

  gpu::Context& ctx_;
  gpu::ComputePipeline mix_, reach_;
  gpu::TimestampQueries timestamps_;
  gpu::Image2D rendered_, virtual_depth_, real_depth_;
  gpu::Image2D mixed_;  // holds the captured stack until the passes mix into it
  gpu::Image2D nearest_rows_, nearest_;  // the nearest real depth within reach (mix_reach.comp)
  gpu::Buffer norms_;
  gpu::BufferView norm_texels_;  // norms_ as R32F texels (mix.comp)
};

const char* mix_mode_name(scene::MixMode mode);
// Whether the mode needs the real and the virtual depth (every mode but `over`).
bool mix_uses_depth(scene::MixMode mode);

}  // namespace mrfs::render
