// Chung and Ooi (2011) benchmarks, run from the example scenarios in examples/chung_ooi/.
// Closed forms (NOTES.md section 6): delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5),
// F_max = (4/3) E* sqrt(R*) delta_max^(3/2), t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5).
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "support.hpp"

using namespace demcal;
using namespace demcal::engine;
using demcal::testing::run_file;

namespace {

struct Hertz {
  double delta, force, time;
};

Hertz hertz(double estar, double rstar, double mstar, double v) {
  const double d = std::pow(15.0 * mstar * v * v / (16.0 * estar * std::sqrt(rstar)), 0.4);
  return {d, 4.0 / 3.0 * estar * std::sqrt(rstar) * std::pow(d, 1.5),
          2.868 * std::pow(mstar * mstar / (rstar * estar * estar * v), 0.2)};
}

double sphere_mass(double r, double rho) {
  return rho * 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

/// Peak overlap, peak force and contact duration from an overlap history.
Hertz measured(const std::vector<std::pair<double, double>>& overlap, double kcoef) {
  Hertz h{0, 0, 0};
  double t_in = -1, t_out = -1;
  for (std::size_t k = 0; k < overlap.size(); ++k) {
    const auto [t, d] = overlap[k];
    h.delta = std::max(h.delta, d);
    if (d > 0 && t_in < 0 && k > 0) {
      // Interpolate the crossing of zero overlap for a contact time finer than a step.
      const auto [t0, d0] = overlap[k - 1];
      t_in = t0 + (t - t0) * (-d0) / (d - d0);
    }
    if (d <= 0 && t_in >= 0 && t_out < 0) {
      const auto [t0, d0] = overlap[k - 1];
      t_out = t0 + (t - t0) * d0 / (d0 - d);
    }
  }
  h.force = kcoef * std::pow(h.delta, 1.5);
  h.time = t_out - t_in;
  return h;
}

} // namespace

TEST_CASE("Chung-Ooi test 1: two glass spheres match Hertz peak force and overlap and contact time "
          "within 1%",
          "[physics][chung_ooi]") {
  const auto tr = run_file("examples/chung_ooi/test1_two_spheres.json");
  REQUIRE(tr.summary.status == RunStatus::completed);
  const auto &a = tr.of(1), &b = tr.of(2);
  std::vector<std::pair<double, double>> ov;
  for (std::size_t k = 0; k < a.size(); ++k)
    ov.push_back({a[k].t, 0.02 - (b[k].x.x - a[k].x.x)});
  const double estar = 4.8e10 / (2.0 * (1.0 - 0.04));
  const double m = sphere_mass(0.01, 2800);
  const Hertz ref = hertz(estar, 0.005, m / 2, 20.0);
  const Hertz got = measured(ov, 4.0 / 3.0 * estar * std::sqrt(0.005));
  CHECK(ref.delta == Approx(274.1e-6).epsilon(0.001)); // the closed form itself, NOTES.md
  CHECK(ref.force == Approx(10.70e3).epsilon(0.001));
  CHECK(ref.time == Approx(40.34e-6).epsilon(0.001));
  CHECK(got.delta == Approx(ref.delta).epsilon(0.01));
  CHECK(got.force == Approx(ref.force).epsilon(0.01));
  CHECK(got.time == Approx(ref.time).epsilon(0.01));
  CHECK(a.back().v.x == Approx(-10.0).epsilon(1e-4)); // elastic: rebound speed = impact speed
  CHECK(b.back().v.x == Approx(10.0).epsilon(1e-4));
}

TEST_CASE("Chung-Ooi test 2: sphere on a rigid plane within 1% of Hertz", "[physics][chung_ooi]") {
  const auto tr = run_file("examples/chung_ooi/test2_sphere_plane.json");
  REQUIRE(tr.summary.status == RunStatus::completed);
  std::vector<std::pair<double, double>> ov;
  for (const auto& s : tr.of(1))
    ov.push_back({s.t, 0.1 - s.x.z});
  const double estar = 7.0e10 / (1.0 - 0.09); // rigid plane: only the sphere is compliant
  const Hertz ref = hertz(estar, 0.1, sphere_mass(0.1, 2699), 0.2);
  const Hertz got = measured(ov, 4.0 / 3.0 * estar * std::sqrt(0.1));
  CHECK(ref.delta == Approx(49.72e-6).epsilon(0.001));
  CHECK(ref.force == Approx(11.37e3).epsilon(0.001));
  CHECK(ref.time == Approx(731.7e-6).epsilon(0.001));
  CHECK(got.delta == Approx(ref.delta).epsilon(0.01));
  CHECK(got.force == Approx(ref.force).epsilon(0.01));
  CHECK(got.time == Approx(ref.time).epsilon(0.01));
  CHECK(tr.of(1).back().v.z == Approx(0.2).epsilon(1e-4));
}

TEST_CASE("Chung-Ooi test 3: e_out within 0.01 of e_in for e_in = 0.1 ... 1.0",
          "[physics][chung_ooi]") {
  const auto tr = run_file("examples/chung_ooi/test3_restitution.json");
  REQUIRE(tr.summary.status == RunStatus::completed);
  for (int k = 1; k <= 10; ++k) {
    const double e_in = 0.1 * k;
    const double e_out = tr.of(k).back().v.z / 3.9;
    INFO("e_in = " << e_in << ", e_out = " << e_out);
    CHECK(std::abs(e_out - e_in) < 0.01);
  }
}

TEST_CASE("Chung-Ooi test 4: oblique impacts follow the sliding closed form within 2%",
          "[physics][chung_ooi]") {
  const auto tr = run_file("examples/chung_ooi/test4_oblique.json");
  REQUIRE(tr.summary.status == RunStatus::completed);
  const double mu = 0.092, e = 0.98, v = 3.9, r = 0.0025;
  for (int deg : {40, 50, 60, 70, 80}) {
    const double th = deg * std::numbers::pi / 180.0;
    const auto& s = tr.of(deg);
    const double et = s.back().v.x / s.front().v.x;
    const double et_ref = 1.0 - mu * (1.0 + e) / std::tan(th);
    const double w_ref = 2.5 * mu * (1.0 + e) * v * std::cos(th) / r;
    INFO("theta = " << deg << " deg: e_t " << et << " vs " << et_ref << ", spin " << s.back().w.y
                    << " vs " << w_ref);
    CHECK(et == Approx(et_ref).epsilon(0.02));
    CHECK(std::abs(s.back().w.y) == Approx(w_ref).epsilon(0.02));
    CHECK(s.back().v.z / (v * std::cos(th)) == Approx(e).epsilon(0.01));
  }
}

TEST_CASE("Chung-Ooi test 7: opposite spins stay unchanged and same-sense spins change by friction",
          "[physics][chung_ooi]") {
  const auto tr = run_file("examples/chung_ooi/test7_spins.json");
  REQUIRE(tr.summary.status == RunStatus::completed);
  // Ids 1, 2: omega_1 = -omega_2, contact points move together: no tangential force.
  CHECK(tr.of(1).back().w.y == Approx(2.0).epsilon(1e-9));
  CHECK(tr.of(2).back().w.y == Approx(-2.0).epsilon(1e-9));
  CHECK(std::abs(tr.of(1).back().v.z) < 1e-12);
  // Ids 3, 4: equal spins, the contact points slide against each other: friction reduces both.
  const double w3 = tr.of(3).back().w.y, w4 = tr.of(4).back().w.y;
  CHECK(w3 < 1.9);
  CHECK(w4 < 1.9);
  CHECK(w3 == Approx(w4).epsilon(1e-9));       // symmetric impact
  CHECK(std::abs(tr.of(3).back().v.z) > 1e-3); // and tangential velocity is generated
}
