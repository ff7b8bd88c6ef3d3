// Image quality metrics over the colour channels (the first min(3, channels) channels; alpha
// is not compared). They match scikit-image's peak_signal_noise_ratio and
// structural_similarity(gaussian_weights=True, sigma=1.5, use_sample_covariance=False).
#pragma once

#include "engine/image/image.h"

namespace mrfs::image {

// PSNR in dB for values spanning data_range; +infinity for identical images.
double psnr(const Image& a, const Image& b, double data_range);

// Mean SSIM (Wang et al. 2004): Gaussian window sigma 1.5 truncated at radius 5, population
// covariances, averaged over the pixels at least 5 px from the border, then over channels.
double ssim(const Image& a, const Image& b, double data_range);

}  // namespace mrfs::image
