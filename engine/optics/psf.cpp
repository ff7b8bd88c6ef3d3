#include "engine/optics/psf.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numeric>

namespace mrfs::optics {
namespace {
void normalise(Kernel& k) {
  const double sum = std::accumulate(k.weights.begin(), k.weights.end(), 0.0);
  for (float& w : k.weights) w = static_cast<float>(w / sum);
}
}  // namespace

Kernel disk_psf(double diameter_px) {
  Kernel k;
  if (diameter_px <= 1.0) {
    k.weights = {1.0f};
    return k;
  }
  const double r = 0.5 * diameter_px;
  k.radius = static_cast<int>(std::ceil(r - 0.5));
  const int n = k.width();
  constexpr int sub = 16;
  k.weights.assign(n * n, 0.0f);
  for (int y = -k.radius; y <= k.radius; ++y)
    for (int x = -k.radius; x <= k.radius; ++x) {
      int inside = 0;
      for (int sy = 0; sy < sub; ++sy)
        for (int sx = 0; sx < sub; ++sx) {
          const double px = x - 0.5 + (sx + 0.5) / sub;
          const double py = y - 0.5 + (sy + 0.5) / sub;
          inside += (px * px + py * py <= r * r) ? 1 : 0;
        }
      k.weights[(y + k.radius) * n + (x + k.radius)] = float(inside) / (sub * sub);
    }
  normalise(k);
  return k;
}

Kernel gaussian_psf(double sigma_px) {
  Kernel k;
  if (sigma_px <= 0.0) {
    k.weights = {1.0f};
    return k;
  }
  k.radius = static_cast<int>(std::ceil(3.0 * sigma_px));
  const int n = k.width();
  k.weights.resize(n * n);
  for (int y = -k.radius; y <= k.radius; ++y)
    for (int x = -k.radius; x <= k.radius; ++x)
      k.weights[(y + k.radius) * n + (x + k.radius)] =
          static_cast<float>(std::exp(-(x * x + y * y) / (2.0 * sigma_px * sigma_px)));
  normalise(k);
  return k;
}

Kernel convolve(const Kernel& a, const Kernel& b) {
  Kernel k;
  k.radius = a.radius + b.radius;
  k.weights.assign(size_t(k.width()) * k.width(), 0.0f);
  for (int ay = -a.radius; ay <= a.radius; ++ay)
    for (int ax = -a.radius; ax <= a.radius; ++ax)
      for (int by = -b.radius; by <= b.radius; ++by)
        for (int bx = -b.radius; bx <= b.radius; ++bx)
          k.weights[size_t(ay + by + k.radius) * k.width() + (ax + bx + k.radius)] +=
              a.at(ax, ay) * b.at(bx, by);
  return k;
}

void convolve_add(std::span<const float> src, PixelGrid grid, const Kernel& k, float scale,
                  std::span<float> dst) {
  assert(src.size() == grid.size() && dst.size() == grid.size());
  const int c = grid.channels;
  for (int y = 0; y < grid.height; ++y)
    for (int x = 0; x < grid.width; ++x) {
      float* out = &dst[(size_t(y) * grid.width + x) * c];
      for (int dy = -k.radius; dy <= k.radius; ++dy) {
        const int sy = std::clamp(y + dy, 0, grid.height - 1);
        for (int dx = -k.radius; dx <= k.radius; ++dx) {
          const float w = scale * k.at(dx, dy);
          if (w == 0.0f) continue;
          const int sx = std::clamp(x + dx, 0, grid.width - 1);
          const float* in = &src[(size_t(sy) * grid.width + sx) * c];
          for (int ch = 0; ch < c; ++ch) out[ch] += w * in[ch];
        }
      }
    }
}

}  // namespace mrfs::optics
