// Analytic unit checks of the contact-law structs and helper formulas.
#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>
#include <random>

#include "demcal/engine/contact_laws.hpp"
#include "demcal/engine/simulation.hpp"

using namespace demcal::engine;

TEST_CASE("Effective moduli follow Hertz and Mindlin", "[unit][laws]") {
  const Material a{"a", 1e9, 0.25, 2500, false}, b{"b", 3e9, 0.3, 2500, false};
  const double ea = a.youngs_modulus(), eb = b.youngs_modulus();
  CHECK(ea == Approx(2.5e9));
  CHECK(effective_youngs(a, b) == Approx(1.0 / ((1 - 0.0625) / ea + (1 - 0.09) / eb)));
  CHECK(effective_shear(a, b) == Approx(1.0 / ((2 - 0.25) / 1e9 + (2 - 0.3) / 3e9)));
  const Material rigid{"r", 0, 0.3, 1, true};
  CHECK(effective_youngs(a, rigid) == Approx(ea / (1 - 0.0625)));
}

TEST_CASE("Dashpot factor limits and value", "[unit][laws]") {
  CHECK(dashpot_factor(1.0) == 0.0);
  CHECK(dashpot_factor(0.0) == Approx(2.0 * std::sqrt(5.0 / 6.0)));
  const double l = std::log(0.5);
  CHECK(dashpot_factor(0.5) ==
        Approx(2 * std::sqrt(5.0 / 6.0) * -l / std::sqrt(l * l + M_PI * M_PI)));
}

TEST_CASE("Hertz-Mindlin normal force and tangential spring and Coulomb limit", "[unit][laws]") {
  const Material m{"m", 1e9, 0.3, 2500, false};
  Interaction in{"m", "m", "hertz_mindlin", 1.0, 0.5, 0.0};
  const auto p = HertzMindlin::make(m, m, in);
  const double estar = effective_youngs(m, m), gstar = effective_shear(m, m);
  const double R = 0.5e-3, delta = 1e-6, dt = 1e-7;
  HertzMindlin::History h{};
  SECTION("normal, elastic") {
    const ContactKinematics c{delta, {1, 0, 0}, {0, 0, 0}, R, 1e-6, dt};
    const ContactForce f = HertzMindlin::eval(p, c, h);
    const double fn = 4.0 / 3.0 * estar * std::sqrt(R) * std::pow(delta, 1.5);
    CHECK(f.fn == Approx(fn));
    CHECK(f.f.x == Approx(-fn)); // pushes i away from j
    CHECK(HertzMindlin::elastic_energy(p, delta, R, h) ==
          Approx(8.0 / 15.0 * estar * std::sqrt(R) * std::pow(delta, 2.5)));
  }
  SECTION("tangential stick, then sliding at mu F_n") {
    const Vec3 vt{0, 1e-3, 0};
    const ContactKinematics c{delta, {1, 0, 0}, vt, R, 1e-6, dt};
    const ContactForce f = HertzMindlin::eval(p, c, h);
    const double st = 8.0 * gstar * std::sqrt(R * delta);
    CHECK(h.xi.y == Approx(1e-3 * dt));
    CHECK(f.f.y == Approx(-st * 1e-3 * dt));
    ContactForce g{};
    for (int k = 0; k < 100000; ++k)
      g = HertzMindlin::eval(p, c, h);
    CHECK(std::abs(g.f.y) == Approx(0.5 * g.fn).epsilon(1e-12));
    CHECK(g.f.y < 0);
  }
  SECTION("contact time matches the Chung-Ooi closed form") {
    CHECK(HertzMindlin::contact_time(p, R, 1e-6, 1.0) ==
          Approx(2.868 * std::pow(1e-12 / (R * estar * estar), 0.2)));
  }
}

TEST_CASE("Rolling torque opposes relative rotation and never exceeds the stopping torque",
          "[unit][laws]") {
  const Vec3 w{0, 2.0, 0};
  const Vec3 m = rolling_torque(0.1, 10.0, 0.001, w, 1e-6, 1e-5);
  CHECK(m.y == Approx(-0.1 * 10.0 * 0.001));
  CHECK(m.x == 0.0);
  // Nearly at rest: the cap I* |w| / dt takes over, so one step stops the rotation exactly.
  const Vec3 slow{0, 1e-6, 0};
  const Vec3 c = rolling_torque(0.1, 10.0, 0.001, slow, 1e-6, 1e-5);
  CHECK(c.y == Approx(-1e-6 * 1e-6 / 1e-5));
  CHECK(rolling_torque(0.1, 10.0, 0.001, {0, 0, 0}, 1e-6, 1e-5).y == 0.0);
}

TEST_CASE("Rayleigh time step of seed Eq. 16", "[unit][laws]") {
  const double r = 0.0015, rho = 2500, G = 5e6 / 2.6, nu = 0.3;
  CHECK(rayleigh_time(r, rho, G, nu) ==
        Approx(M_PI * r * std::sqrt(rho / G) / (0.1631 * nu + 0.8766)));
  CHECK(rayleigh_time(r, rho, G, nu) == Approx(1.836e-4).epsilon(1e-3));
}

TEST_CASE("The registration table lists the Hertz-Mindlin law", "[unit][laws]") {
  CHECK(is_contact_law("hertz_mindlin"));
  CHECK_FALSE(is_contact_law("hooke"));
}

TEST_CASE("Hertz-Mindlin in lanes gives each lane the scalar law's bits", "[unit][laws][lanes]") {
  // Contacts that take every branch of the law: sticking, sliding, a spring to turn into the
  // tangent plane, an empty spring, a tensile (damped) normal force, rolling at and below its cap.
  const Material m{"m", 5e6, 0.3, 2500, false};
  const Interaction in{"m", "m", "hertz_mindlin", 0.5, 0.5, 0.1};
  const auto prm = HertzMindlin::make(m, m, in);
  const double dt = 1e-5;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  constexpr std::size_t W = kLanes;
  std::size_t slid = 0, stuck = 0, capped = 0;
  for (int round = 0; round < 200; ++round) {
    ContactKinematics one[W];
    HertzMindlin::History hist[W];
    std::array<double, W> delta{}, rs{}, ms{}, is{};
    Vec3 n[W], v[W], wr[W];
    for (std::size_t l = 0; l < W; ++l) {
      delta[l] = 1e-7 * (1.0 + 50.0 * (0.5 + 0.5 * u(rng)));
      n[l] = normalized(Vec3{u(rng), u(rng), u(rng)});
      v[l] = Vec3{u(rng), u(rng), u(rng)} * (round % 3 == 0 ? 1.0 : 1e-3);
      wr[l] = Vec3{u(rng), u(rng), u(rng)} * (round % 2 == 0 ? 10.0 : 1e-4);
      rs[l] = 7.5e-4;
      ms[l] = 1e-5 * (1.0 + 0.5 * u(rng));
      is[l] = 1e-12;
      one[l] = {delta[l], n[l], v[l], rs[l], ms[l], dt};
      // Every other lane carries a spring out of the tangent plane, a few an empty one.
      hist[l].xi = (l + static_cast<std::size_t>(round)) % 3 == 0
                       ? Vec3{}
                       : Vec3{u(rng), u(rng), u(rng)} * 1e-6;
    }
    const auto load = [&](auto get) { return Lanes([&](auto l) { return get(l); }); };
    const auto load3 = [&](const Vec3* a) {
      return Vec3L<Lanes>{load([&](std::size_t l) { return a[l].x; }),
                          load([&](std::size_t l) { return a[l].y; }),
                          load([&](std::size_t l) { return a[l].z; })};
    };
    const ContactKinematicsT<Lanes> lanes{load([&](std::size_t l) { return delta[l]; }),
                                          load3(n),
                                          load3(v),
                                          load([&](std::size_t l) { return rs[l]; }),
                                          load([&](std::size_t l) { return ms[l]; }),
                                          dt};
    std::uint32_t idx[W];
    for (std::size_t l = 0; l < W; ++l)
      idx[l] = static_cast<std::uint32_t>(l);
    HertzMindlin::HistoryL<Lanes> hl = HertzMindlin::load(hist, idx);
    const ContactForceT<Lanes> fl = HertzMindlin::eval(prm, lanes, hl);
    const Vec3L<Lanes> mrl = rolling_torque(prm.mu_r, fl.fn, lanes.Rstar, load3(wr),
                                            load([&](std::size_t l) { return is[l]; }), dt);
    HertzMindlin::History out[W];
    HertzMindlin::store(out, idx, hl);
    for (std::size_t l = 0; l < W; ++l) {
      HertzMindlin::History h = hist[l];
      const ContactForce f = HertzMindlin::eval(prm, one[l], h);
      const Vec3 mr = rolling_torque(prm.mu_r, f.fn, rs[l], wr[l], is[l], dt);
      CHECK(lane(fl.f, l).x == f.f.x);
      CHECK(lane(fl.f, l).y == f.f.y);
      CHECK(lane(fl.f, l).z == f.f.z);
      CHECK(fl.fn[l] == f.fn);
      CHECK(fl.pt_damp[l] == f.pt_damp);
      CHECK(out[l].xi.x == h.xi.x);
      CHECK(out[l].xi.y == h.xi.y);
      CHECK(out[l].xi.z == h.xi.z);
      CHECK(lane(mrl, l).x == mr.x);
      CHECK(lane(mrl, l).y == mr.y);
      CHECK(lane(mrl, l).z == mr.z);
      (f.pt_damp == 0.0 ? slid : stuck) += 1;
      capped += norm(mr) < prm.mu_r * std::max(f.fn, 0.0) * rs[l] * (1.0 - 1e-12) ? 1 : 0;
    }
  }
  // The draws covered both sides of each branch.
  CHECK(slid > 0);
  CHECK(stuck > 0);
  CHECK(capped > 0);
}
