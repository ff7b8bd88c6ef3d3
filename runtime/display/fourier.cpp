// The frequency-domain solver: blurring is a product per spatial frequency, so equation 1
// separates into one small least-squares system per frequency (Mercier et al. 2017).
#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>

#include "runtime/display/decomposer.h"

namespace mrfs::display {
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

// Solves M x = b for a symmetric positive definite N x N matrix (N <= 3) by Gaussian
// elimination, for the real and imaginary parts of b at once.
void solve_small(int n, double m[3][3], double b[3][2], double x[3][2]) {
  for (int col = 0; col < n; ++col) {
    for (int row = col + 1; row < n; ++row) {
      const double f = m[row][col] / m[col][col];
      for (int c = col; c < n; ++c) m[row][c] -= f * m[col][c];
      for (int part = 0; part < 2; ++part) b[row][part] -= f * b[col][part];
    }
  }
  for (int row = n - 1; row >= 0; --row)
    for (int part = 0; part < 2; ++part) {
      double v = b[row][part];
      for (int c = row + 1; c < n; ++c) v -= m[row][c] * x[c][part];
      x[row][part] = v / m[row][row];
    }
}
}  // namespace

core::Result<PanelImages> solve_fourier(const Layout& layout, const image::FocalStack& target) {
  const LayerKernels kernels = make_layer_kernels(layout, false);
  const int n = kernels.panels, f = kernels.focal_images;
  if (int(target.size()) != f) return core::make_error("fourier: wrong number of focal images");
  const int w = target.images[0].width, h = target.images[0].height;
  int margin = 0;
  for (const auto& k : kernels.stack_psfs) margin = std::max(margin, 2 * k.radius + 1);
  const int padded_w = cv::getOptimalDFTSize(w + 2 * margin);
  const int padded_h = cv::getOptimalDFTSize(h + 2 * margin);
  std::vector<cv::Mat> otf;  // [i * N + k]
  for (const auto& k : kernels.stack_psfs) otf.push_back(transfer_function(k, padded_w, padded_h));

  PanelImages out;
  out.panel_D = panel_positions_D(layout);
  for (int k = 0; k < n; ++k) out.images.emplace_back(w, h, 3);
  const int channels = target.images[0].channels;
  for (int ch = 0; ch < 3; ++ch) {
    std::vector<cv::Mat> spectra;
    for (int i = 0; i < f; ++i) {
      const image::Image& img = target.images[size_t(i)];
      cv::Mat plane(h, w, CV_32F);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          plane.at<float>(y, x) = img.at(x, y, std::min(ch, channels - 1));
      cv::Mat padded, spectrum;
      // Reflected borders keep the periodic transform from wrapping one edge onto the other.
      cv::copyMakeBorder(plane, padded, margin, padded_h - h - margin, margin,
                         padded_w - w - margin, cv::BORDER_REFLECT);
      cv::dft(padded, spectrum, cv::DFT_COMPLEX_OUTPUT);
      spectra.push_back(spectrum);
    }
    std::vector<cv::Mat> solution(static_cast<size_t>(n));
    for (auto& s : solution) s = cv::Mat::zeros(padded_h, padded_w, CV_32FC2);
    for (int y = 0; y < padded_h; ++y)
      for (int x = 0; x < padded_w; ++x) {
        double m[3][3] = {}, b[3][2] = {}, xs[3][2] = {};
        for (int i = 0; i < f; ++i) {
          const cv::Vec2f j = spectra[size_t(i)].at<cv::Vec2f>(y, x);
          for (int r = 0; r < n; ++r) {
            const double cr = otf[size_t(i * n + r)].at<float>(y, x);
            b[r][0] += cr * j[0];
            b[r][1] += cr * j[1];
            for (int c = 0; c < n; ++c) m[r][c] += cr * otf[size_t(i * n + c)].at<float>(y, x);
          }
        }
        for (int r = 0; r < n; ++r) m[r][r] += layout.fourier_regularization * f;
        solve_small(n, m, b, xs);
        for (int k = 0; k < n; ++k)
          solution[size_t(k)].at<cv::Vec2f>(y, x) = cv::Vec2f(float(xs[k][0]), float(xs[k][1]));
      }
    for (int k = 0; k < n; ++k) {
      cv::Mat spatial;
      cv::idft(solution[size_t(k)], spatial, cv::DFT_SCALE | cv::DFT_REAL_OUTPUT);
      image::Image& panel = out.images[size_t(k)];
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          panel.at(x, y, ch) =
              std::clamp(spatial.at<float>(y + margin, x + margin), 0.0f, float(layout.max_value));
    }
  }
  return out;
}

}  // namespace mrfs::display
