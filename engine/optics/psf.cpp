#include "engine/optics/psf.h"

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

}  // namespace mrfs::optics
