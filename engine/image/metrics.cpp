#include "engine/image/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace mrfs::image {
namespace {
int compared_channels(const Image& a, const Image& b) {
  MRFS_ASSERT(a.same_shape(b) && !a.empty(), "metric on images of different shapes");
  return std::min(3, a.channels);
}

constexpr double ssim_sigma = 1.5;
constexpr int ssim_radius = 5;  // int(3.5 * sigma + 0.5), as scipy.ndimage truncates

std::vector<double> gaussian_taps() {
  std::vector<double> taps(2 * ssim_radius + 1);
  double sum = 0;
  for (int i = -ssim_radius; i <= ssim_radius; ++i)
    sum += taps[i + ssim_radius] = std::exp(-0.5 * i * i / (ssim_sigma * ssim_sigma));
  for (double& t : taps) t /= sum;
  return taps;
}

// Separable Gaussian filter evaluated only where the window lies inside the image; that is
// the region skimage averages over, so border handling never matters.
std::vector<double> filter_valid(const std::vector<double>& src, int w, int h,
                                 const std::vector<double>& taps) {
  const int r = ssim_radius;
  std::vector<double> rows(size_t(w) * h, 0.0);
  for (int y = 0; y < h; ++y)
    for (int x = r; x < w - r; ++x) {
      double s = 0;
      for (int k = -r; k <= r; ++k) s += taps[k + r] * src[size_t(y) * w + x + k];
      rows[size_t(y) * w + x] = s;
    }
  std::vector<double> out(size_t(w) * h, 0.0);
  for (int y = r; y < h - r; ++y)
    for (int x = r; x < w - r; ++x) {
      double s = 0;
      for (int k = -r; k <= r; ++k) s += taps[k + r] * rows[size_t(y + k) * w + x];
      out[size_t(y) * w + x] = s;
    }
  return out;
}
}  // namespace

double psnr(const Image& a, const Image& b, double data_range) {
  const int channels = compared_channels(a, b);
  double sum = 0;
  size_t n = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      for (int c = 0; c < channels; ++c) {
        const double d = double(a.at(x, y, c)) - double(b.at(x, y, c));
        sum += d * d;
        ++n;
      }
  const double mse = sum / double(n);
  if (mse == 0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(data_range * data_range / mse);
}

double ssim(const Image& a, const Image& b, double data_range) {
  const int channels = compared_channels(a, b);
  const int w = a.width, h = a.height, r = ssim_radius;
  MRFS_ASSERT(w > 2 * r && h > 2 * r, "SSIM needs images larger than 11x11");
  const auto taps = gaussian_taps();
  const double c1 = std::pow(0.01 * data_range, 2), c2 = std::pow(0.03 * data_range, 2);
  double total = 0;
  for (int c = 0; c < channels; ++c) {
    std::vector<double> x(size_t(w) * h), y(x.size()), xx(x.size()), yy(x.size()), xy(x.size());
    for (int py = 0; py < h; ++py)
      for (int px = 0; px < w; ++px) {
        const size_t i = size_t(py) * w + px;
        x[i] = a.at(px, py, c);
        y[i] = b.at(px, py, c);
        xx[i] = x[i] * x[i];
        yy[i] = y[i] * y[i];
        xy[i] = x[i] * y[i];
      }
    const auto ux = filter_valid(x, w, h, taps), uy = filter_valid(y, w, h, taps);
    const auto uxx = filter_valid(xx, w, h, taps), uyy = filter_valid(yy, w, h, taps);
    const auto uxy = filter_valid(xy, w, h, taps);
    double sum = 0;
    for (int py = r; py < h - r; ++py)
      for (int px = r; px < w - r; ++px) {
        const size_t i = size_t(py) * w + px;
        const double vx = uxx[i] - ux[i] * ux[i], vy = uyy[i] - uy[i] * uy[i];
        const double vxy = uxy[i] - ux[i] * uy[i];
        sum += ((2 * ux[i] * uy[i] + c1) * (2 * vxy + c2)) /
               ((ux[i] * ux[i] + uy[i] * uy[i] + c1) * (vx + vy + c2));
      }
    total += sum / (double(w - 2 * r) * double(h - 2 * r));
  }
  return total / channels;
}

}  // namespace mrfs::image
