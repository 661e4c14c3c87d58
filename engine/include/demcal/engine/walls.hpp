#pragma once
// Analytic walls: infinite planes, flat discs and inner cylinder walls. Each wall is rigid, has a
// material and a prescribed motion (translation, rotation about an axis, or both at once: a helix),
// and accumulates the force and torque the particles exert on it.
#include <string>

#include "demcal/engine/vec3.hpp"

namespace demcal::engine {

/// Prescribed rigid motion, active for start <= t < end:
///   origin(t)   = origin0 + offset + velocity (t' - start),   t' = clamp(t, start, end)
///   angle(t)    = angle0 + angular_velocity (t' - start) about the unit axis through origin(t)
///   v_surf(x,t) = velocity + angular_velocity axis x (x - origin(t))   (zero outside the window)
/// Units: m/s, rad/s. The rotation axis direction is fixed in space. offset and angle0 are the
/// displacement [m] and rotation [rad] already reached when the motion starts, so a protocol of
/// several phases (Simulation::set_wall_motion) continues from where the previous phase ended.
struct Motion {
  Vec3 velocity{};
  Vec3 offset{};
  double angle0 = 0.0;
  double angular_velocity = 0.0;
  Vec3 axis{0.0, 0.0, 1.0};
  Vec3 origin{};
  double start = 0.0;
  double end = 1e300;

  bool moving() const { return norm2(velocity) > 0.0 || angular_velocity != 0.0; }
  double active_time(double t) const;
  bool active(double t) const { return t >= start && t < end && moving(); }
  /// Displacement of the origin at time t [m] and rotation angle [rad].
  Vec3 shift(double t) const { return offset + velocity * active_time(t); }
  double angle(double t) const { return angle0 + angular_velocity * active_time(t); }
};

enum class WallType { plane, disc, cylinder };

/// Reference geometry (at t = 0) of one wall:
///  plane:    point, normal (particles live on the +normal side)
///  disc:     centre = point, normal, radius (two-sided, with its rim)
///  cylinder: a point on the axis, axis = normal, radius; particles live inside. Optional finite
///            extent along the axis: [axial_min, axial_max] measured from point.
struct WallGeometry {
  WallType type = WallType::plane;
  Vec3 point{};
  Vec3 normal{0.0, 0.0, 1.0};
  double radius = 0.0;
  double axial_min = -1e300;
  double axial_max = 1e300;
};

/// The nearest point of a wall to a sphere centre.
struct WallContact {
  double delta; // overlap r - distance [m]; contact when > 0
  Vec3 n;       // unit normal from the sphere centre towards the wall
  Vec3 point;   // contact point on the wall surface
};

struct Wall {
  std::string name;
  int material = 0;
  WallGeometry geometry;
  Motion motion;
  Vec3 torque_point{}; // torque reported about this point (moves with the wall's translation)
  Vec3 torque_axis{0, 0, 1};

  // Current configuration, updated by place(t).
  WallGeometry current;
  Vec3 current_origin{};
  Vec3 current_torque_point{};
  double time = 0.0;

  // Accumulated over the last force evaluation: force and torque of particles on the wall.
  Vec3 force{};
  Vec3 torque{};

  /// Moves the wall to time t (closed form, so no drift over long runs).
  void place(double t);
  /// Nearest point of the current geometry to a sphere of radius r at x (delta <= 0: no contact).
  WallContact closest(const Vec3& x, double r) const;
  /// Surface velocity of the wall at point p, current time.
  Vec3 surface_velocity(const Vec3& p) const;
  /// Angular velocity vector of the wall (for rolling resistance against it).
  Vec3 angular_velocity() const;
  /// Torque component about torque_axis [N m].
  double axial_torque() const { return dot(torque, torque_axis); }
};

} // namespace demcal::engine
