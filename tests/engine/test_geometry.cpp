// Walls, prescribed motion and the neighbour list against brute force.
#include <catch2/catch.hpp>
#include <cmath>
#include <set>

#include "demcal/engine/neighbor.hpp"
#include "demcal/engine/scenario.hpp"
#include "demcal/engine/walls.hpp"

using namespace demcal::engine;

TEST_CASE("Plane and disc and cylinder contacts", "[unit][walls]") {
  Wall plane;
  plane.geometry = {WallType::plane, {0, 0, 1}, {0, 0, 1}, 0, -1e300, 1e300};
  plane.place(0);
  auto c = plane.closest({0.3, 0.2, 1.0005}, 0.001);
  CHECK(c.delta == Approx(0.0005));
  CHECK(c.n.z == Approx(-1));

  Wall disc;
  disc.geometry = {WallType::disc, {0, 0, 0}, {0, 0, 1}, 0.1, -1e300, 1e300};
  disc.place(0);
  CHECK(disc.closest({0.05, 0, -0.0005}, 0.001).delta == Approx(0.0005)); // both faces
  CHECK(disc.closest({0.05, 0, -0.0005}, 0.001).n.z == Approx(1));
  CHECK(disc.closest({0.1005, 0, 0}, 0.001).delta == Approx(0.0005)); // rim
  CHECK(disc.closest({0.2, 0, 0}, 0.001).delta < 0);

  Wall cyl;
  cyl.geometry = {WallType::cylinder, {0, 0, 0}, {0, 0, 1}, 0.04, 0.0, 0.1};
  cyl.place(0);
  auto k = cyl.closest({0.0395, 0, 0.05}, 0.001);
  CHECK(k.delta == Approx(0.0005));
  CHECK(k.n.x == Approx(1));
  CHECK(cyl.closest({0.0395, 0, 0.2}, 0.001).delta < 0); // beyond its extent
}

TEST_CASE("Helical motion: translation plus rotation and surface velocity", "[unit][walls]") {
  Wall w;
  w.geometry = {WallType::disc, {0.01, 0, 0.1}, {0, 0, 1}, 0.02, -1e300, 1e300};
  w.motion.velocity = {0, 0, -0.01};
  w.motion.angular_velocity = 4.0;
  w.motion.axis = {0, 0, 1};
  w.motion.origin = {0, 0, 0.1};
  w.place(0.5);
  CHECK(w.current.point.z == Approx(0.1 - 0.005));
  CHECK(w.current.point.x == Approx(0.01 * std::cos(2.0)));
  CHECK(w.current.point.y == Approx(0.01 * std::sin(2.0)));
  const Vec3 v = w.surface_velocity(w.current.point);
  CHECK(v.z == Approx(-0.01));
  CHECK(std::hypot(v.x, v.y) == Approx(4.0 * 0.01));
  w.motion.end = 0.25;
  w.place(0.5);
  CHECK(w.current.point.z == Approx(0.1 - 0.0025)); // stopped at the end of its window
  CHECK(norm(w.surface_velocity(w.current.point)) == 0.0);
}

TEST_CASE("Verlet list equals the brute-force pair set and is sorted", "[unit][neighbor]") {
  Particles p;
  Random rng(7);
  for (int i = 0; i < 800; ++i)
    p.add(i, {rng.uniform(0, 0.05), rng.uniform(0, 0.05), rng.uniform(0, 0.05)}, {}, {},
          rng.uniform(0.0005, 0.0015), 2500, 0);
  const double skin = 0.0004;
  const CellGrid g = CellGrid::make({0, 0, 0}, {0.05, 0.05, 0.05}, 2 * 0.0015 + skin, 100000);
  NeighborList L;
  build_neighbor_list(p, g, skin, L);
  std::set<std::pair<std::uint32_t, std::uint32_t>> brute, listed;
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t j = i + 1; j < p.size(); ++j) {
      const double cut = p.r[i] + p.r[j] + skin;
      if (norm2(p.x[j] - p.x[i]) < cut * cut) brute.insert({i, j});
    }
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t k = L.offset[i]; k < L.offset[i + 1]; ++k) {
      listed.insert({i, L.j[k]});
      if (k > L.offset[i]) CHECK(L.j[k] > L.j[k - 1]);
    }
  CHECK(listed == brute);
  // The transposed index covers every pair exactly once.
  std::size_t covered = 0;
  for (std::uint32_t j = 0; j < p.size(); ++j)
    for (std::uint32_t q = L.t_offset[j]; q < L.t_offset[j + 1]; ++q)
      covered += L.j[L.t_pair[q]] == j;
  CHECK(covered == L.pairs());
  // Spatial order is a permutation.
  auto order = spatial_order(p, g);
  std::set<std::uint32_t> uniq(order.begin(), order.end());
  CHECK(uniq.size() == p.size());
}
