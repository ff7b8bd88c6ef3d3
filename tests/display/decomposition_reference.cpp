#include "tests/display/decomposition_reference.h"

#include <algorithm>

namespace mrfs::test {
namespace {
optics::PixelGrid grid_of(const image::Image& img) {
  return {img.width, img.height, img.channels};
}

void blur_add(const image::Image& src, const optics::Kernel& k, float scale, image::Image& dst) {
  optics::convolve_add(src.pixels, grid_of(src), k, scale, dst.pixels);
}
}  // namespace

std::vector<image::Image> reference_weighted_target(const image::FocalStack& target,
                                                    const display::LayerKernels& kernels) {
  const image::Image first = image::to_rgb(target.images[0]);
  std::vector<image::Image> out(size_t(kernels.panels), image::Image(first.width, first.height, 3));
  for (int j = 0; j < kernels.panels; ++j)
    for (int i = 0; i < kernels.focal_images; ++i)
      if (kernels.weight(i, j) != 0.0f)
        blur_add(image::to_rgb(target.images[size_t(i)]), kernels.psf(i, j), kernels.weight(i, j),
                 out[size_t(j)]);
  return out;
}

std::vector<image::Image> reference_precomputed_step(
    const std::vector<image::Image>& weighted_target, const display::LayerKernels& kernels,
    const std::vector<image::Image>& x) {
  std::vector<image::Image> next = x;
  for (int j = 0; j < kernels.panels; ++j) {
    image::Image forward(x[0].width, x[0].height, 3);
    for (int k = 0; k < kernels.panels; ++k)
      blur_add(x[size_t(k)], kernels.panel_kernel(k, j), 1.0f, forward);
    for (size_t p = 0; p < forward.pixels.size(); ++p)
      next[size_t(j)].pixels[p] +=
          kernels.inv_beta[size_t(j)] * (weighted_target[size_t(j)].pixels[p] - forward.pixels[p]);
  }
  return next;
}

std::vector<image::Image> reference_sart(const image::FocalStack& target,
                                         const display::LayerKernels& kernels, int iterations,
                                         float max_value) {
  const auto weighted_target = reference_weighted_target(target, kernels);
  std::vector<image::Image> x(size_t(kernels.panels),
                              image::Image(target.images[0].width, target.images[0].height, 3));
  for (int it = 0; it < iterations; ++it) {
    x = reference_precomputed_step(weighted_target, kernels, x);
    for (auto& panel : x)
      for (float& v : panel.pixels) v = std::clamp(v, 0.0f, max_value);
  }
  return x;
}

std::vector<image::Image> reference_direct_step(const image::FocalStack& target,
                                                const display::LayerKernels& kernels,
                                                const std::vector<image::Image>& x) {
  const int n = kernels.panels;
  std::vector<image::Image> next = x;
  for (int i = 0; i < kernels.focal_images; ++i) {
    image::Image residual = image::to_rgb(target.images[size_t(i)]);
    for (int k = 0; k < n; ++k) blur_add(x[size_t(k)], kernels.psf(i, k), -1.0f, residual);
    for (int j = 0; j < n; ++j)
      blur_add(residual, kernels.psf(i, j), kernels.weight(i, j) * kernels.inv_beta[size_t(j)],
               next[size_t(j)]);
  }
  return next;
}

}  // namespace mrfs::test
