// Point spread functions as small normalised kernels (weights sum to 1, odd width).
#pragma once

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

}  // namespace mrfs::optics
