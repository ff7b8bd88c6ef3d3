// What the weighted SART decomposition (paper section 6.1) precomputes once per layout: the
// eye PSFs between focal images and panels, the focal-image weights of equation 3, and the
// convolved kernels of equation 4. All of it depends only on where the focal images and panels
// lie relative to the volume centre, which gaze changes do not alter.
#pragma once

#include <vector>

#include "engine/optics/psf.h"
#include "runtime/display/layout.h"

namespace mrfs::display {

// Equation 3: w_ij = 1 - min(|p_j - f_i| / d, 1), with d the panel spacing; 1 for a single panel.
float focal_image_weight(double panel_D, double focus_D, double panel_spacing_D);

struct LayerKernels {
  int panels = 0;        // N
  int focal_images = 0;  // F
  // c_ik at [i * N + k]: the eye PSF of panel k when focused at focal image i.
  std::vector<optics::Kernel> stack_psfs;
  // w_ij at [i * N + j]: 1 everywhere for plain SART.
  std::vector<float> weights;
  // c~_kj at [k * N + j] = sum_i w_ij (c_ik * c_ij): how panel k shows up in panel j's update.
  std::vector<optics::Kernel> panel_kernels;
  // 1 / beta_j = 1 / (N sum_i w_ij): SART's normalisation (rows of c sum to N, columns to
  // sum_i w_ij, since every PSF sums to 1).
  std::vector<float> inv_beta;

  const optics::Kernel& psf(int i, int k) const { return stack_psfs[size_t(i) * panels + k]; }
  float weight(int i, int j) const { return weights[size_t(i) * panels + j]; }
  const optics::Kernel& panel_kernel(int k, int j) const {
    return panel_kernels[size_t(k) * panels + j];
  }
};

// Kernels for the layout's panels and focal stack (stack_focus_D), weighted by equation 3 when
// `weighted`, uniformly otherwise.
LayerKernels make_layer_kernels(const Layout& layout, bool weighted);

}  // namespace mrfs::display
