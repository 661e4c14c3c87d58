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
}

namespace {
template <class T> void apply(std::vector<T>& a, const std::vector<std::uint32_t>& order) {
  std::vector<T> out(a.size());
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
}

} // namespace demcal::engine
