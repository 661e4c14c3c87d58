#pragma once
// Particle state as structure-of-arrays: one contiguous array per quantity, indexed by an integer
// slot. Two levels (as in multi-sphere DEM): spheres are the contact elements, permuted for
// spatial locality at neighbour-list rebuilds; bodies are what is integrated (a free sphere is a
// one-sphere body, a paired particle a rigid two-sphere body). The stable user id is id[slot].
#include <array>
#include <cstdint>
#include <vector>

#include "demcal/engine/quat.hpp"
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
  std::vector<std::uint32_t> body; // owning body
  std::vector<double> mg;          // share of the body's weight applied at this sphere [kg]

  std::size_t size() const { return x.size(); }
  /// A free sphere (its own body).
  void add(std::int64_t pid, const Vec3& pos, const Vec3& vel, const Vec3& spin, double radius,
           double density, std::int32_t mat);
  /// Reorders every array: new slot k holds old slot order[k]; an order listing a subset of the
  /// slots drops the others (Simulation::remove_bodies).
  void permute(const std::vector<std::uint32_t>& order);
};

/// A rigid two-sphere ("paired") particle: equal spheres of radius r whose centres are d apart
/// along the body axis; aspect ratio AR = (2 r + d) / (2 r), so d = 2 r (AR - 1) (AR = 1.25: d =
/// 0.5 r, NOTES.md section 3). 1 <= AR <= 2 (the spheres overlap or touch).
struct PairParticle {
  std::int64_t id = 0;
  Vec3 x{};            // centre of mass [m]
  Vec3 v{};            // [m/s]
  Vec3 w{};            // angular velocity [rad/s]
  Vec3 axis{0, 0, 1};  // body axis in the world frame
  double radius = 0.0; // sphere radius r [m]
  double aspect_ratio = 1.25;
  std::int32_t material = 0;
};

/// Exact mass properties of the union of two equal spheres (the lens where they overlap counted
/// once), density rho [kg/m^3]: mass [kg], principal moments about the centre of mass [kg m^2]
/// (axial I3 and transverse I1), from the axial integrals of the union's cross-section
/// rho(z)^2 = r^2 - (z - d/2)^2 (z >= 0, mirrored): m = 2 pi rho int rho^2, I3 = pi rho int rho^4,
/// I1 = 2 pi rho int (rho^2 z^2 + rho^4 / 4). The integrands are polynomials of degree 4, so
/// 3-point Gauss-Legendre is exact.
struct PairMassProperties {
  double mass, axial, transverse;
};
PairMassProperties pair_mass_properties(double radius, double distance, double density);

/// Bodies: what the integrator moves. Their order follows the spheres' spatial order (it changes at
/// neighbour-list rebuilds); identify a body by id. Free spheres integrate w directly (isotropic
/// inertia); a paired particle carries its world angular momentum L and orientation q.
struct Bodies {
  std::vector<Vec3> x, v, w, L, f, t;
  std::vector<Quat> q;
  std::vector<double> m, inv_m;
  std::vector<Vec3> inertia; // principal moments in the body frame (body axis = z)
  std::vector<std::int64_t> id;
  std::vector<std::int32_t> material;
  std::vector<std::uint8_t> spheres;              // 1 or 2
  std::vector<std::array<std::uint32_t, 2>> slot; // sphere slots
  std::vector<std::array<Vec3, 2>> offset;        // sphere centres in the body frame

  std::size_t size() const { return x.size(); }
  bool spherical(std::size_t b) const { return spheres[b] == 1; }
  /// Reorders every array: new body k holds old body order[k].
  void permute(const std::vector<std::uint32_t>& order);
};

} // namespace demcal::engine
