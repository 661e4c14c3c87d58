#pragma once
// The FT4's measurement model (seed section 4; NOTES.md section 4), as pure functions so that
// each piece is testable against a closed form:
//  - helix kinematics: tan(alpha) = v_z / (omega R), v_tip^2 = (omega R)^2 + v_z^2;
//  - 20 Hz sampling, each sample the mean over its 50 ms window (instantaneous DEM forces alias);
//  - flow energy increments E_f = (F + T / (R tan alpha)) dz and E_c(z) = sum of E_f (seed Eqs.
//    2-3), F the tared vertical force on the vessel [N], T the shaft torque [N m], dz [m].
#include <vector>

namespace demcal::experiments {

/// Blade motion on a helix of angle alpha at tip speed v_tip: descent speed v_z [m/s] and
/// angular speed omega [rad/s] (both positive).
struct Helix {
  double v_z = 0.0;
  double omega = 0.0;
};
Helix helix(double tip_speed, double tip_radius, double helix_angle_rad);

/// One averaged sample.
struct WindowMean {
  double t_mid = 0.0;    // window centre [s]
  double depth = 0.0;    // blade depth below the bed surface at the window centre [m]
  double force = 0.0;    // mean vertical force on the vessel, untared [N]
  double torque = 0.0;   // mean shaft torque [N m]
  double blade_fz = 0.0; // mean axial force of the powder on the blade [N]
  long n = 0;            // values averaged
};

/// Accumulates per-step values into consecutive windows of fixed length starting at t0 and
/// emits each window's mean when it is complete.
class WindowAverager {
public:
  WindowAverager(double t0, double window);
  /// Adds the values of a step ending at time t; returns true and fills `out` when a window
  /// closed (the step that crosses a boundary belongs to the window it ends in).
  bool add(double t, double depth, double force, double torque, double blade_fz, WindowMean& out);

private:
  double t0_, window_;
  long index_ = 0;
  WindowMean acc_{};
};

/// Flow-energy increment of one sample [J]: (F + T / (R tan alpha)) dz.
double flow_energy_increment(double force, double torque, double tip_radius, double helix_angle_rad,
                             double dz);

/// Cumulative sums (E_c) of increments.
std::vector<double> cumulative(const std::vector<double>& increments);

} // namespace demcal::experiments
