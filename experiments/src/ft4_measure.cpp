#include "demcal/experiments/ft4_measure.hpp"

#include <cmath>

#include "demcal/util/error.hpp"

namespace demcal::experiments {

Helix helix(double tip_speed, double tip_radius, double helix_angle_rad) {
  DEMCAL_ASSERT(tip_speed > 0.0 && tip_radius > 0.0, "helix needs a positive speed and radius");
  DEMCAL_ASSERT(helix_angle_rad > 0.0 && helix_angle_rad < 1.5707963267948966,
                "helix angle in (0, 90) deg");
  // The tip moves along the helix: its velocity has the vertical part v sin(alpha) and the
  // tangential part omega R = v cos(alpha).
  return {tip_speed * std::sin(helix_angle_rad),
          tip_speed * std::cos(helix_angle_rad) / tip_radius};
}

WindowAverager::WindowAverager(double t0, double window) : t0_(t0), window_(window) {
  DEMCAL_ASSERT(window > 0.0, "window must be positive");
}

bool WindowAverager::add(double t, double depth, double force, double torque, double blade_fz,
                         WindowMean& out) {
  acc_.depth += depth;
  acc_.force += force;
  acc_.torque += torque;
  acc_.blade_fz += blade_fz;
  ++acc_.n;
  // A relative slack keeps a step that lands on the boundary within rounding in its window.
  const double end = t0_ + static_cast<double>(index_ + 1) * window_;
  if (t < end - 1e-9 * window_) return false;
  const double inv = 1.0 / static_cast<double>(acc_.n);
  out = {t0_ + (static_cast<double>(index_) + 0.5) * window_,
         acc_.depth * inv,
         acc_.force * inv,
         acc_.torque * inv,
         acc_.blade_fz * inv,
         acc_.n};
  ++index_;
  acc_ = {};
  return true;
}

double flow_energy_increment(double force, double torque, double tip_radius, double helix_angle_rad,
                             double dz) {
  // Seed Eq. 2: the torque term converts the rotational work T dtheta to a per-depth value with
  // dtheta = dz / (R tan alpha).
  return (force + torque / (tip_radius * std::tan(helix_angle_rad))) * dz;
}

std::vector<double> cumulative(const std::vector<double>& increments) {
  std::vector<double> out(increments.size());
  double sum = 0.0;
  for (std::size_t i = 0; i < increments.size(); ++i)
    out[i] = sum += increments[i];
  return out;
}

} // namespace demcal::experiments
