// Point spread functions as small normalised kernels (weights sum to 1, odd width).
#pragma once

#include <span>
#include <vector>

namespace mrfs::optics {

struct Kernel {
  int radius = 0;              // width = 2 * radius + 1
  std::vector<float> weights;  // row-major, width * width

  int width() const { return 2 * radius + 1; }
  float at(int dx, int dy) const { return weights[(dy + radius) * width() + (dx + radius)]; }
};

// Uniform disk of the given diameter; pixels on the rim are weighted by the fraction of
// their area inside the disk (estimated on a 16x16 subpixel grid), so that the kernel grows
// smoothly with the diameter. A diameter of 1 px or less is the identity.
Kernel disk_psf(double diameter_px);

// Gaussian with standard deviation sigma_px, truncated at ceil(3 sigma).
Kernel gaussian_psf(double sigma_px);

// The full convolution a * b (radius a.radius + b.radius): blurring with it equals blurring with
// a, then with b, away from the image borders.
Kernel convolve(const Kernel& a, const Kernel& b);

// Shape of an interleaved float image (row-major, top row first) handed to the functions below.
struct PixelGrid {
  int width = 0;
  int height = 0;
  int channels = 1;
  size_t size() const { return size_t(width) * height * channels; }
};

// dst += scale * (src convolved with k); pixels outside the image repeat the nearest edge pixel
// (as the GPU passes do). src and dst have the shape `grid` and must not overlap.
void convolve_add(std::span<const float> src, PixelGrid grid, const Kernel& k, float scale,
                  std::span<float> dst);

}  // namespace mrfs::optics
