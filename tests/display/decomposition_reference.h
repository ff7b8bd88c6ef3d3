// Plain C++ references for the layered-display decomposition passes, written as the paper's
// equations with straight loops (tests only). Images are RGB.
#pragma once

#include <vector>

#include "engine/image/image.h"
#include "runtime/display/layer_kernels.h"

namespace mrfs::test {

// The weighted, convolved focal stack of equation 4: target_j = sum_i w_ij J_i * c_ij.
std::vector<image::Image> reference_weighted_target(const image::FocalStack& target,
                                                    const display::LayerKernels& kernels);

// One update of equation 4 (no clamp): x_j + (target_j - sum_k x_k * c~_kj) / beta_j.
std::vector<image::Image> reference_precomputed_step(
    const std::vector<image::Image>& weighted_target, const display::LayerKernels& kernels,
    const std::vector<image::Image>& x);

// `iterations` clamped updates of equation 4 from x = 0, as the GPU runs them.
std::vector<image::Image> reference_sart(const image::FocalStack& target,
                                         const display::LayerKernels& kernels, int iterations,
                                         float max_value);

// One update of equation 2 with the weights of equation 3, without any precomputation (no
// clamp): x_j + (1 / beta_j) sum_i w_ij (J_i - sum_k x_k * c_ik) * c_ij.
std::vector<image::Image> reference_direct_step(const image::FocalStack& target,
                                                const display::LayerKernels& kernels,
                                                const std::vector<image::Image>& x);

}  // namespace mrfs::test
