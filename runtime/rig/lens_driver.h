// A focus-tunable lens behind its driver. The rig drives the lens through the signal generator
// during capture (lens_schedule.h); this interface is the software path: setting the focal
// power or current directly, reading them back, and the lens temperature (its focal power
// drifts with it).
//
// Implementations: OptotuneDriver (Optotune Lens Driver 4 over USB serial) and SimulatedLens
// (the lens response model on an injectable clock).
#pragma once

#include <string>

#include "engine/core/result.h"

namespace mrfs::rig {

class LensDriver {
 public:
  virtual ~LensDriver() = default;
  virtual std::string describe() const = 0;
  // Lens focal power in diopters (the lens's own, not the camera's focus distance).
  virtual core::Status set_focal_power(double diopters) = 0;
  virtual core::Result<double> focal_power() = 0;
  virtual core::Status set_current(double milliamps) = 0;
  virtual core::Result<double> current() = 0;
  virtual core::Result<double> temperature_C() = 0;
};

}  // namespace mrfs::rig
