#include "engine/optics/perceived.h"

#include <algorithm>
#include <cassert>

namespace mrfs::optics {

Kernel eye_psf(const LensModel& eye, double focus_D, double panel_D) {
  return disk_psf(coc_diameter_px(eye, focus_D, panel_D));
}

void perceive(std::span<const std::span<const float>> panels, std::span<const double> panel_D,
              PixelGrid grid, const LensModel& eye, double focus_D, std::span<float> out) {
  assert(panels.size() == panel_D.size() && out.size() == grid.size());
  std::fill(out.begin(), out.end(), 0.0f);
  for (size_t k = 0; k < panels.size(); ++k)
    convolve_add(panels[k], grid, eye_psf(eye, focus_D, panel_D[k]), 1.0f, out);
}

}  // namespace mrfs::optics
