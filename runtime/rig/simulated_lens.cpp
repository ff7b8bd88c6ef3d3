#include "runtime/rig/simulated_lens.h"

#include <cmath>

namespace mrfs::rig {

SimulatedLens::SimulatedLens(LensResponse response, std::function<double()> now_s, double initial_D,
                             double offset_D, double D_per_mA)
    : response_(response),
      now_s_(std::move(now_s)),
      offset_D_(offset_D),
      D_per_mA_(D_per_mA),
      set_points_{{-1e9, initial_D}},
      t_(now_s_()),
      x_(initial_D) {}

core::Status SimulatedLens::set_focal_power(double diopters) {
  if (!std::isfinite(diopters)) return core::make_error("simulated lens: focal power not finite");
  const double now = now_s_();
  advance_to(now);
  set_points_.push_back({now, diopters});
  return core::ok_status();
}

core::Status SimulatedLens::set_current(double milliamps) {
  return set_focal_power(offset_D_ + D_per_mA_ * milliamps);
}

core::Result<double> SimulatedLens::current() {
  auto d = focal_power();
  if (!d) return d.error();
  return (d.value() - offset_D_) / D_per_mA_;
}

double SimulatedLens::input_at(double t_s) const {
  const double t = t_s - response_.response_ms * 1e-3;
  double d = set_points_.front().D;
  for (const SetPoint& p : set_points_)
    if (p.t_s <= t) d = p.D;
  return d;
}

void SimulatedLens::advance_to(double t_s) {
  constexpr double step = 10e-6;
  while (t_ < t_s) {
    const double dt = std::min(step, t_s - t_);
    const double u = input_at(t_ + dt);
    switch (response_.model) {
      case LensResponseModel::delay:
        x_ = u;
        break;
      case LensResponseModel::first_order:
        x_ += (u - x_) * (1.0 - std::exp(-dt / (response_.tau_ms * 1e-3)));
        break;
      case LensResponseModel::second_order: {
        const double w = 2.0 * M_PI * response_.natural_hz;
        v_ += dt * (w * w * (u - x_) - 2.0 * response_.damping * w * v_);
        x_ += dt * v_;
        break;
      }
    }
    t_ += dt;
  }
}

core::Result<double> SimulatedLens::focal_power() {
  advance_to(now_s_());
  return x_;
}

}  // namespace mrfs::rig
