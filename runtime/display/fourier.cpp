// The frequency-domain solver: blurring is a product per spatial frequency, so equation 1
// separates into one small least-squares system per frequency (Mercier et al. 2017). The
// systems depend only on the layout, so their solutions are kept as gains: per frequency, the
// N x F matrix that maps the focal images' spectra to the panels' spectra.
#include <algorithm>
#include <cmath>
#include <future>

#include <opencv2/core.hpp>

#include "runtime/display/decomposer.h"

namespace mrfs::display {

struct FourierPlan {
  int width = 0, height = 0;  // the images it solves for
  int padded_width = 0, padded_height = 0, margin = 0;
  int panels = 0, focal_images = 0;
  std::vector<cv::Mat> gains;  // [k * F + i]: real, padded size
};

void FourierPlanDeleter::operator()(FourierPlan* plan) const {
  delete plan;
}

namespace {
// The kernel's transfer function on a width x height grid: the kernel centred on pixel (0, 0),
// wrapped around. The eye PSFs are point symmetric, so it is real.
cv::Mat transfer_function(const optics::Kernel& k, int width, int height) {
  cv::Mat spatial = cv::Mat::zeros(height, width, CV_32F);
  for (int y = -k.radius; y <= k.radius; ++y)
    for (int x = -k.radius; x <= k.radius; ++x)
      spatial.at<float>((y + height) % height, (x + width) % width) += k.at(x, y);
  cv::Mat spectrum;
  cv::dft(spatial, spectrum, cv::DFT_COMPLEX_OUTPUT);
  cv::Mat parts[2];
  cv::split(spectrum, parts);
  return parts[0];
}

// Inverts a symmetric positive definite N x N matrix (N <= 3) by Gauss-Jordan elimination.
void invert_small(int n, double m[3][3], double inv[3][3]) {
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) inv[r][c] = r == c ? 1.0 : 0.0;
  for (int col = 0; col < n; ++col) {
    const double pivot = m[col][col];
    for (int c = 0; c < n; ++c) m[col][c] /= pivot, inv[col][c] /= pivot;
    for (int row = 0; row < n; ++row) {
      if (row == col) continue;
      const double f = m[row][col];
      for (int c = 0; c < n; ++c) m[row][c] -= f * m[col][c], inv[row][c] -= f * inv[col][c];
    }
  }
}

// One colour channel: forward transforms of the focal images, gains, inverse transforms.
void solve_channel(const FourierPlan& plan, const image::FocalStack& target, int ch,
                   float max_value, std::vector<image::Image>& panels) {
  const int w = plan.width, h = plan.height, m = plan.margin;
  std::vector<cv::Mat> spectra;
  for (const image::Image& img : target.images) {
    cv::Mat plane(h, w, CV_32F);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        plane.at<float>(y, x) = img.at(x, y, std::min(ch, img.channels - 1));
    cv::Mat padded, spectrum;
    // Reflected borders keep the periodic transform from wrapping one edge onto the other.
    cv::copyMakeBorder(plane, padded, m, plan.padded_height - h - m, m, plan.padded_width - w - m,
                       cv::BORDER_REFLECT);
    cv::dft(padded, spectrum, cv::DFT_COMPLEX_OUTPUT);
    spectra.push_back(spectrum);
  }
  const size_t count = size_t(plan.padded_width) * plan.padded_height;
  for (int k = 0; k < plan.panels; ++k) {
    cv::Mat solution = cv::Mat::zeros(plan.padded_height, plan.padded_width, CV_32FC2);
    auto* out = solution.ptr<cv::Vec2f>();
    for (int i = 0; i < plan.focal_images; ++i) {
      const float* gain = plan.gains[size_t(k * plan.focal_images + i)].ptr<float>();
      const auto* in = spectra[size_t(i)].ptr<cv::Vec2f>();
      for (size_t p = 0; p < count; ++p) out[p] += gain[p] * in[p];
    }
    cv::Mat spatial;
    cv::idft(solution, spatial, cv::DFT_SCALE | cv::DFT_REAL_OUTPUT);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        panels[size_t(k)].at(x, y, ch) =
            std::clamp(spatial.at<float>(y + m, x + m), 0.0f, max_value);
  }
}
}  // namespace

FourierPlanPtr make_fourier_plan(const Layout& layout) {
  const LayerKernels kernels = make_layer_kernels(layout, false);
  FourierPlanPtr plan(new FourierPlan);
  plan->width = layout.processing_width_px;
  plan->height = layout.processing_height_px;
  plan->panels = kernels.panels;
  plan->focal_images = kernels.focal_images;
  for (const auto& k : kernels.stack_psfs) plan->margin = std::max(plan->margin, 2 * k.radius + 1);
  plan->padded_width = cv::getOptimalDFTSize(plan->width + 2 * plan->margin);
  plan->padded_height = cv::getOptimalDFTSize(plan->height + 2 * plan->margin);
  const int n = plan->panels, f = plan->focal_images;
  std::vector<cv::Mat> otf;  // [i * N + k]
  for (const auto& k : kernels.stack_psfs)
    otf.push_back(transfer_function(k, plan->padded_width, plan->padded_height));
  for (int g = 0; g < n * f; ++g)
    plan->gains.push_back(cv::Mat::zeros(plan->padded_height, plan->padded_width, CV_32F));
  const size_t count = size_t(plan->padded_width) * plan->padded_height;
  for (size_t p = 0; p < count; ++p) {
    // Normal equations (C^T C + lambda F I) x = C^T J; the gain is their inverse times C^T.
    double m[3][3] = {}, inv[3][3];
    for (int i = 0; i < f; ++i)
      for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c)
          m[r][c] += double(otf[size_t(i * n + r)].ptr<float>()[p]) *
                     otf[size_t(i * n + c)].ptr<float>()[p];
    for (int r = 0; r < n; ++r) m[r][r] += layout.fourier_regularization * f;
    invert_small(n, m, inv);
    for (int k = 0; k < n; ++k)
      for (int i = 0; i < f; ++i) {
        double g = 0;
        for (int r = 0; r < n; ++r) g += inv[k][r] * otf[size_t(i * n + r)].ptr<float>()[p];
        plan->gains[size_t(k * f + i)].ptr<float>()[p] = float(g);
      }
  }
  return plan;
}

core::Result<PanelImages> solve_fourier(const Layout& layout, const image::FocalStack& target,
                                        const FourierPlan* plan) {
  FourierPlanPtr own;
  if (!plan) {
    own = make_fourier_plan(layout);
    plan = own.get();
  }
  if (int(target.size()) != plan->focal_images)
    return core::make_error("fourier: wrong number of focal images");
  if (target.images[0].width != plan->width || target.images[0].height != plan->height)
    return core::make_error("fourier: the images do not have the layout's processing size");
  PanelImages out;
  out.panel_D = panel_positions_D(layout);
  for (int k = 0; k < plan->panels; ++k) out.images.emplace_back(plan->width, plan->height, 3);
  std::vector<std::future<void>> channels;  // independent: one thread each
  for (int ch = 0; ch < 3; ++ch)
    channels.push_back(std::async(std::launch::async, [&, ch] {
      solve_channel(*plan, target, ch, float(layout.max_value), out.images);
    }));
  for (auto& c : channels) c.get();
  return out;
}

}  // namespace mrfs::display
