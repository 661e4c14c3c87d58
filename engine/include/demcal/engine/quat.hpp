#pragma once
// Unit quaternions for the orientation of rigid non-spherical bodies (paired particles).
// Convention: q = (w, x, y, z), body-to-world rotation v_world = q v_body q*.
#include <cmath>

#include "demcal/engine/vec3.hpp"

namespace demcal::engine {

struct Quat {
  double w = 1.0, x = 0.0, y = 0.0, z = 0.0;
};

constexpr Quat operator*(const Quat& a, const Quat& b) {
  return {
      a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
      a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

inline Quat normalized(const Quat& q) {
  const double l = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w / l, q.x / l, q.y / l, q.z / l};
}

/// v' = q v q* for a unit quaternion (expanded form: v + 2 w (u x v) + 2 u x (u x v), u = vector
/// part).
inline Vec3 rotate(const Quat& q, const Vec3& v) {
  const Vec3 u{q.x, q.y, q.z};
  const Vec3 t = cross(u, v) * 2.0;
  return v + t * q.w + cross(u, t);
}

/// q* v q: world to body.
inline Vec3 rotate_inverse(const Quat& q, const Vec3& v) {
  return rotate(Quat{q.w, -q.x, -q.y, -q.z}, v);
}

/// The rotation taking the body z axis onto the unit vector a (shortest arc).
inline Quat from_z_axis(const Vec3& a) {
  const Vec3 z{0.0, 0.0, 1.0};
  const double c = dot(z, a);
  if (c < -1.0 + 1e-15) return {0.0, 1.0, 0.0, 0.0}; // half turn about x
  const Vec3 axis = cross(z, a);
  return normalized(Quat{1.0 + c, axis.x, axis.y, axis.z});
}

} // namespace demcal::engine
