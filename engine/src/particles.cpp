#include "demcal/engine/particles.hpp"

#include <numbers>

namespace demcal::engine {

void Particles::add(std::int64_t pid, const Vec3& pos, const Vec3& vel, const Vec3& spin,
                    double radius, double density, std::int32_t mat) {
  const double mass = density * 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
  x.push_back(pos);
  v.push_back(vel);
  w.push_back(spin);
  f.push_back({});
  t.push_back({});
  r.push_back(radius);
  m.push_back(mass);
  inv_m.push_back(1.0 / mass);
  inv_i.push_back(1.0 / (0.4 * mass * radius * radius));
  material.push_back(mat);
  id.push_back(pid);
  body.push_back(static_cast<std::uint32_t>(body.size()));
  mg.push_back(mass);
}

namespace {
/// out[k] = a[order[k]]; order may list a subset (removed particles), the result has its length.
template <class T> void apply(std::vector<T>& a, const std::vector<std::uint32_t>& order) {
  std::vector<T> out(order.size());
  for (std::size_t s = 0; s < order.size(); ++s)
    out[s] = a[order[s]];
  a.swap(out);
}
} // namespace

void Particles::permute(const std::vector<std::uint32_t>& order) {
  apply(x, order);
  apply(v, order);
  apply(w, order);
  apply(f, order);
  apply(t, order);
  apply(r, order);
  apply(m, order);
  apply(inv_m, order);
  apply(inv_i, order);
  apply(material, order);
  apply(id, order);
  apply(body, order);
  apply(mg, order);
}

void Bodies::permute(const std::vector<std::uint32_t>& order) {
  apply(x, order);
  apply(v, order);
  apply(w, order);
  apply(L, order);
  apply(f, order);
  apply(t, order);
  apply(q, order);
  apply(m, order);
  apply(inv_m, order);
  apply(inertia, order);
  apply(id, order);
  apply(material, order);
  apply(spheres, order);
  apply(slot, order);
  apply(offset, order);
}

PairMassProperties pair_mass_properties(double r, double d, double rho) {
  // Integrate over u = z - d/2 in [-d/2, r] (the half z >= 0), where rho(z)^2 = r^2 - u^2.
  static constexpr double gx[3] = {-0.7745966692414834, 0.0, 0.7745966692414834};
  static constexpr double gw[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  const double a = -0.5 * d, b = r, mid = 0.5 * (a + b), half = 0.5 * (b - a);
  double s2 = 0.0, s4 = 0.0, s2z2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double u = mid + half * gx[k], z = u + 0.5 * d;
    const double r2 = r * r - u * u;
    s2 += gw[k] * half * r2;
    s4 += gw[k] * half * r2 * r2;
    s2z2 += gw[k] * half * r2 * z * z;
  }
  const double pi = std::numbers::pi;
  return {2.0 * pi * rho * s2, pi * rho * s4, 2.0 * pi * rho * (s2z2 + 0.25 * s4)};
}

} // namespace demcal::engine
