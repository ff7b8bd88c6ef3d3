#include "runtime/display/layer_kernels.h"

#include <algorithm>
#include <cmath>

#include "engine/optics/perceived.h"

namespace mrfs::display {

float focal_image_weight(double panel_D, double focus_D, double panel_spacing_D) {
  if (panel_spacing_D <= 0) return 1.0f;
  return float(1.0 - std::min(std::abs(panel_D - focus_D) / panel_spacing_D, 1.0));
}

LayerKernels make_layer_kernels(const Layout& layout, bool weighted) {
  const std::vector<double> panel_D = panel_positions_D(layout);
  const std::vector<double> focus_D = stack_focus_D(layout);
  const optics::LensModel eye = eye_model(layout);
  LayerKernels k;
  k.panels = int(panel_D.size());
  k.focal_images = int(focus_D.size());
  const int n = k.panels;
  for (int i = 0; i < k.focal_images; ++i)
    for (int j = 0; j < n; ++j) {
      k.stack_psfs.push_back(optics::eye_psf(eye, focus_D[size_t(i)], panel_D[size_t(j)]));
      k.weights.push_back(weighted ? focal_image_weight(panel_D[size_t(j)], focus_D[size_t(i)],
                                                        panel_spacing_D(layout))
                                   : 1.0f);
    }
  for (int kk = 0; kk < n; ++kk)
    for (int j = 0; j < n; ++j) {
      std::vector<optics::Kernel> terms;  // w_ij (c_ik * c_ij) for the focal images that count
      int radius = 0;
      for (int i = 0; i < k.focal_images; ++i) {
        if (k.weight(i, j) == 0.0f) continue;
        terms.push_back(optics::convolve(k.psf(i, kk), k.psf(i, j)));
        for (float& v : terms.back().weights) v *= k.weight(i, j);
        radius = std::max(radius, terms.back().radius);
      }
      optics::Kernel sum;
      sum.radius = radius;
      sum.weights.assign(size_t(sum.width()) * sum.width(), 0.0f);
      for (const optics::Kernel& c : terms)
        for (int y = -c.radius; y <= c.radius; ++y)
          for (int x = -c.radius; x <= c.radius; ++x)
            sum.weights[size_t(y + radius) * sum.width() + (x + radius)] += c.at(x, y);
      k.panel_kernels.push_back(std::move(sum));
    }
  for (int j = 0; j < n; ++j) {
    double column = 0;
    for (int i = 0; i < k.focal_images; ++i) column += k.weight(i, j);
    k.inv_beta.push_back(float(1.0 / (n * column)));
  }
  return k;
}

}  // namespace mrfs::display
