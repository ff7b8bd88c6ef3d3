#include "engine/optics/lens.h"

#include <cmath>
#include <numbers>

#include "engine/optics/diopter.h"

namespace mrfs::optics {

double LensModel::focal_length_px() const {
  const double half_fov_rad = fov_y_deg * std::numbers::pi / 360.0;
  return 0.5 * height_px / std::tan(half_fov_rad);
}

double coc_diameter_px(const LensModel& lens, double focus_D, double object_D) {
  return lens.focal_length_px() * lens.aperture_m * defocus_D(focus_D, object_D);
}

}  // namespace mrfs::optics
