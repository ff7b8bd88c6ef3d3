// Diopters (1/metres) are the unit of focus: 0 D is optical infinity. Names carry units.
#pragma once

#include <limits>

namespace mrfs::optics {

inline double metres_to_diopters(double distance_m) {
  return distance_m == std::numeric_limits<double>::infinity() ? 0.0 : 1.0 / distance_m;
}
inline double diopters_to_metres(double focus_D) {
  return focus_D == 0.0 ? std::numeric_limits<double>::infinity() : 1.0 / focus_D;
}
// Dioptric distance between two focus settings, the quantity defocus blur is proportional to.
inline double defocus_D(double focus_D, double object_D) {
  double d = object_D - focus_D;
  return d < 0 ? -d : d;
}

}  // namespace mrfs::optics
