#include "demcal/engine/walls.hpp"

#include <algorithm>
#include <cmath>

namespace demcal::engine {

double Motion::active_time(double t) const {
  return std::clamp(t, start, end) - start;
}

void Wall::place(double t) {
  time = t;
  const Vec3 shift = motion.shift(t);
  const double theta = motion.angle(t);
  current_origin = motion.origin + shift;
  current_torque_point = torque_point + shift;
  current = geometry;
  current.point = current_origin + rotate(geometry.point - motion.origin, motion.axis, theta);
  current.normal = normalized(rotate(geometry.normal, motion.axis, theta));
}

WallContact Wall::closest(const Vec3& x, double r) const {
  const WallGeometry& g = current;
  switch (g.type) {
  case WallType::plane: {
    const double d = dot(x - g.point, g.normal);
    return {r - d, -g.normal, x - g.normal * d};
  }
  case WallType::disc: {
    const Vec3 rel = x - g.point;
    const double d = dot(rel, g.normal);
    const Vec3 in_plane = rel - g.normal * d;
    const double rho = norm(in_plane);
    if (rho <= g.radius) {
      const Vec3 n = d >= 0.0 ? -g.normal : g.normal;
      return {r - std::abs(d), n, x - g.normal * d};
    }
    // Beyond the rim: the nearest point is on the rim circle.
    const Vec3 p = g.point + in_plane * (g.radius / rho);
    const Vec3 to = p - x;
    const double dist = norm(to);
    return {r - dist, dist > 0.0 ? to * (1.0 / dist) : -g.normal, p};
  }
  case WallType::cylinder: {
    const Vec3 rel = x - g.point;
    const double s = dot(rel, g.normal);
    if (s < g.axial_min || s > g.axial_max) return {-1.0, {}, {}};
    const Vec3 radial = rel - g.normal * s;
    const double rho = norm(radial);
    if (rho <= 0.0) return {r - g.radius, {1.0, 0.0, 0.0}, x};
    const Vec3 out = radial * (1.0 / rho);
    return {r - (g.radius - rho), out, x + out * (g.radius - rho)};
  }
  }
  return {-1.0, {}, {}};
}

Vec3 Wall::surface_velocity(const Vec3& p) const {
  if (!motion.active(time)) return {};
  return motion.velocity + cross(motion.axis * motion.angular_velocity, p - current_origin);
}

Vec3 Wall::angular_velocity() const {
  return motion.active(time) ? motion.axis * motion.angular_velocity : Vec3{};
}

} // namespace demcal::engine
