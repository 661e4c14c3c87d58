#pragma once
// Particle state as structure-of-arrays: one contiguous array per quantity, indexed by an integer
// slot. Slots are permuted for spatial locality at neighbour-list rebuilds; the stable user id of a
// particle is id[slot].
#include <cstdint>
#include <vector>

#include "demcal/engine/vec3.hpp"

namespace demcal::engine {

struct Particles {
  std::vector<Vec3> x;   // position [m]
  std::vector<Vec3> v;   // velocity [m/s]
  std::vector<Vec3> w;   // angular velocity [rad/s]
  std::vector<Vec3> f;   // force [N]
  std::vector<Vec3> t;   // torque [N m]
  std::vector<double> r; // radius [m]
  std::vector<double> m; // mass [kg]
  std::vector<double> inv_m;
  std::vector<double> inv_i; // 1 / moment of inertia, sphere I = (2/5) m r^2
  std::vector<std::int32_t> material;
  std::vector<std::int64_t> id;

  std::size_t size() const { return x.size(); }
  void add(std::int64_t pid, const Vec3& pos, const Vec3& vel, const Vec3& spin, double radius,
           double density, std::int32_t mat);
  /// Reorders every array: new slot s holds old slot order[s].
  void permute(const std::vector<std::uint32_t>& order);
};

} // namespace demcal::engine
