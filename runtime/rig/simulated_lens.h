// A lens driver without hardware: the focal power follows the set-points through the lens
// response model of lens_schedule.h (dead time t_r, then the first- or second-order dynamics)
// on an injectable clock, so tests and the synthetic capture step time themselves.
#pragma once

#include <functional>
#include <vector>

#include "runtime/rig/lens_driver.h"
#include "runtime/rig/lens_schedule.h"

namespace mrfs::rig {

class SimulatedLens final : public LensDriver {
 public:
  // now_s: the clock (seconds); focal power = offset_D + D_per_mA * current.
  SimulatedLens(LensResponse response, std::function<double()> now_s, double initial_D = 0,
                double offset_D = -1.5, double D_per_mA = 0.02);

  std::string describe() const override { return "simulated lens"; }
  core::Status set_focal_power(double diopters) override;
  core::Result<double> focal_power() override;
  core::Status set_current(double milliamps) override;
  core::Result<double> current() override;
  core::Result<double> temperature_C() override { return temperature_C_; }
  void set_temperature_C(double t) { temperature_C_ = t; }

 private:
  struct SetPoint {
    double t_s;
    double D;
  };
  double input_at(double t_s) const;  // the set-point in force at t_s - t_r
  void advance_to(double t_s);

  LensResponse response_;
  std::function<double()> now_s_;
  double offset_D_, D_per_mA_;
  std::vector<SetPoint> set_points_;
  double t_ = 0, x_ = 0, v_ = 0;  // integrated state of the lens
  double temperature_C_ = 30.0;
};

}  // namespace mrfs::rig
