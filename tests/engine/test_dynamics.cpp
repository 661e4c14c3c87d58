// Analytic dynamics checks: sliding to rolling, rolling resistance at rest, energy conservation of
// velocity Verlet, moving walls, and the carrying of tangential history across list rebuilds.
#include <catch2/catch.hpp>
#include <cmath>

#include "support.hpp"

using namespace demcal;
using namespace demcal::engine;
using demcal::testing::parse;
using demcal::testing::run_recorded;
using nlohmann::json;

namespace {

json sphere_on_plane(double v0, double mu, double mu_r, double radius = 0.005) {
  // Start at the static Hertz overlap under gravity so that no impact disturbs the test:
  // m g = (4/3) E* sqrt(R) delta^(3/2), rigid plane, E = 1e8 Pa, nu = 0.3, rho = 2500.
  const double m = 2500.0 * 4.0 / 3.0 * M_PI * std::pow(radius, 3);
  const double estar = 1e8 / (1.0 - 0.09);
  const double d = std::pow(m * 9.81 / (4.0 / 3.0 * estar * std::sqrt(radius)), 2.0 / 3.0);
  return {{"domain", {{"min", {-0.1, -0.1, -0.01}}, {"max", {1.0, 0.1, 0.1}}}},
          {"materials",
           {{{"name", "ball"}, {"youngs_modulus", 1e8}, {"poisson_ratio", 0.3}, {"density", 2500}},
            {{"name", "floor"}, {"rigid", true}, {"poisson_ratio", 0.3}}}},
          {"interactions",
           {{{"materials", {"ball", "floor"}},
             {"restitution", 0.5},
             {"friction", mu},
             {"rolling_friction", mu_r}}}},
          {"particles",
           {{{"id", 1},
             {"position", {0.0, 0.0, radius - d}},
             {"velocity", {v0, 0.0, 0.0}},
             {"radius", radius},
             {"material", "ball"}}}},
          {"walls",
           {{{"name", "floor"},
             {"type", "plane"},
             {"point", {0, 0, 0}},
             {"normal", {0, 0, 1}},
             {"material", "floor"}}}},
          {"time_step", 1e-5},
          {"duration", 0.2}};
}

} // namespace

TEST_CASE("A sphere launched sliding starts rolling at 5/7 v0 after 2 v0/(7 mu g) within 1%",
          "[physics]") {
  const double v0 = 1.0, mu = 0.3, g = 9.81, r = 0.005;
  const Scenario sc = parse(sphere_on_plane(v0, mu, 0.0, r));
  const auto tr = run_recorded(sc.setup, sc.duration);
  REQUIRE(tr.summary.status == RunStatus::completed);
  const auto& s = tr.of(1);
  // Slip speed of the contact point, v - w r, falls linearly (7/2) mu g t until it reaches zero.
  double t_roll = -1;
  for (std::size_t k = 1; k < s.size(); ++k) {
    const double u0 = s[k - 1].v.x - s[k - 1].w.y * r, u1 = s[k].v.x - s[k].w.y * r;
    if (u0 > 0 && u1 <= 1e-4 * v0) {
      t_roll = s[k - 1].t + (s[k].t - s[k - 1].t) * u0 / (u0 - u1);
      break;
    }
  }
  const double t_ref = 2.0 * v0 / (7.0 * mu * g);
  CHECK(t_roll == Approx(t_ref).epsilon(0.01));
  CHECK(s.back().v.x == Approx(5.0 / 7.0 * v0).epsilon(0.01));
  CHECK(s.back().w.y * r == Approx(5.0 / 7.0 * v0).epsilon(0.01));
}

TEST_CASE("Rolling resistance stops a rolling sphere and leaves a sphere at rest without jitter",
          "[physics]") {
  SECTION("at rest") {
    // A small initial spin about every axis is braked to zero and stays exactly zero. Without the
    // cap, the constant torque mu_r F_n R would flip sign each step and leave |w| ~ mu_r F_n R dt /
    // I (about 5 rad/s here) of jitter.
    json j = sphere_on_plane(0.0, 0.5, 0.1);
    j["particles"][0]["spin"] = {0.3, -0.2, 0.5};
    const Scenario sc = parse(j);
    const auto tr = run_recorded(sc.setup, 0.05);
    const auto& s = tr.of(1);
    double wmax = 0, vmax = 0;
    for (std::size_t k = s.size() / 2; k < s.size(); ++k) {
      wmax = std::max(wmax, norm(s[k].w));
      vmax = std::max(vmax, std::hypot(s[k].v.x, s[k].v.y));
    }
    INFO("max |w| " << wmax << " rad/s, max |v| " << vmax << " m/s");
    CHECK(wmax < 1e-8);
    CHECK(vmax < 1e-9);
  }
  SECTION("rolling") {
    // Constant torque mu_r F_n R on a rolling sphere (I = 2/5 m r^2 about the centre, 7/5 m r^2
    // about the contact): deceleration a = mu_r g R*/(7/5 r) with R* = r at a wall: 5/7 mu_r g.
    const double v0 = 0.05, mu_r = 0.02, r = 0.005;
    json j = sphere_on_plane(v0, 0.5, mu_r, r);
    j["particles"][0]["spin"] = {0.0, v0 / r, 0.0};
    const Scenario sc = parse(j);
    const auto tr = run_recorded(sc.setup, 0.6);
    const auto& s = tr.of(1);
    const double t_stop = v0 / (5.0 / 7.0 * mu_r * 9.81);
    double t_seen = -1;
    for (const auto& q : s)
      if (t_seen < 0 && q.v.x <= 1e-6) t_seen = q.t;
    CHECK(t_seen == Approx(t_stop).epsilon(0.02));
    // Once stopped it stays stopped: no sign-flipping torque.
    CHECK(std::abs(s.back().w.y) < 1e-9);
    CHECK(std::abs(s.back().v.x) < 1e-9);
  }
}

namespace {

/// Elastic, frictionless spheres in a closed box without gravity: only kinetic and Hertz elastic
/// energy, so total energy is conserved up to the integrator's error.
double max_energy_drift(double dt) {
  json parts = json::array();
  int id = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k, ++id) {
        const double vx = 0.3 * std::sin(1.7 * id + 0.3), vy = 0.3 * std::cos(2.3 * id),
                     vz = 0.3 * std::sin(0.7 * id + 1.1);
        parts.push_back({{"id", id},
                         {"position", {0.0021 * (i - 1), 0.0021 * (j - 1), 0.0021 * (k - 1)}},
                         {"velocity", {vx, vy, vz}},
                         {"radius", 0.001},
                         {"material", "glass"}});
      }
  json walls = json::array();
  const char* names[] = {"xlo", "xhi", "ylo", "yhi", "zlo", "zhi"};
  for (int a = 0; a < 3; ++a)
    for (int s = 0; s < 2; ++s) {
      json p = {0.0, 0.0, 0.0}, n = {0.0, 0.0, 0.0};
      p[a] = s ? 0.0035 : -0.0035;
      n[a] = s ? -1.0 : 1.0;
      walls.push_back({{"name", names[2 * a + s]},
                       {"type", "plane"},
                       {"point", p},
                       {"normal", n},
                       {"material", "glass"}});
    }
  json j = {
      {"domain", {{"min", {-0.004, -0.004, -0.004}}, {"max", {0.004, 0.004, 0.004}}}},
      {"gravity", {0, 0, 0}},
      {"materials",
       {{{"name", "glass"}, {"youngs_modulus", 1e8}, {"poisson_ratio", 0.25}, {"density", 2500}}}},
      {"interactions",
       {{{"materials", {"glass", "glass"}}, {"restitution", 1.0}, {"friction", 0.0}}}},
      {"particles", parts},
      {"walls", walls},
      {"time_step", {{"dt", dt}, {"max_contact_fraction", 0.5}}},
      {"duration", 0.02}};
  const Scenario sc = parse(j);
  Simulation sim(sc.setup);
  const double e0 = sim.energies().total();
  double drift = 0.0;
  sim.run(sc.duration, [&](const Simulation& s) {
    drift = std::max(drift, std::abs(s.energies().total() - e0) / e0);
    return true;
  });
  return drift;
}

} // namespace

TEST_CASE("An elastic frictionless packing conserves energy with the dt^2 error of velocity Verlet",
          "[physics]") {
  const double e1 = max_energy_drift(4e-6), e2 = max_energy_drift(2e-6),
               e3 = max_energy_drift(1e-6);
  INFO("max relative energy error: " << e1 << ", " << e2 << ", " << e3);
  CHECK(e1 < 1e-2);
  // Halving dt divides the error by about 4 (second order): observed order log2(e1/e2).
  CHECK(std::log2(e1 / e2) == Approx(2.0).margin(0.5));
  CHECK(std::log2(e2 / e3) == Approx(2.0).margin(0.5));
}

TEST_CASE("Moving walls: a rotating disc carries a sphere and a translating plane launches one",
          "[physics][walls]") {
  SECTION("rotating disc") {
    const double omega = 2.0, r0 = 0.05;
    json j = sphere_on_plane(0.0, 0.5, 0.3);
    j["particles"][0]["position"][0] = r0;
    j["walls"] = {
        {{"name", "disc"},
         {"type", "disc"},
         {"point", {0, 0, 0}},
         {"normal", {0, 0, 1}},
         {"radius", 0.1},
         {"material", "floor"},
         {"motion", {{"angular_velocity", omega}, {"axis", {0, 0, 1}}, {"origin", {0, 0, 0}}}}}};
    j["duration"] = 2.0;
    const Scenario sc = parse(j);
    const auto tr = run_recorded(sc.setup, sc.duration, 100);
    const auto& s = tr.of(1);
    // Over the second half the sphere turns with the disc at its radius.
    const auto& a = s[s.size() / 2];
    const auto& b = s.back();
    double dphi = std::atan2(b.x.y, b.x.x) - std::atan2(a.x.y, a.x.x);
    const double turns = omega * (b.t - a.t);
    dphi += 2 * M_PI * std::round((turns - dphi) / (2 * M_PI));
    CHECK(dphi == Approx(turns).epsilon(0.01));
    CHECK(std::hypot(b.x.x, b.x.y) == Approx(r0).epsilon(0.02));
    CHECK(b.w.z == Approx(omega).epsilon(0.02));
    // The disc feels the sphere's weight.
    CHECK(-tr.walls[0].force.z == Approx(0.0).margin(1.0));
    CHECK(tr.walls[0].force.z < 0.0);
  }
  SECTION("translating plane") {
    for (double e : {1.0, 0.5}) {
      const double V = 0.5, r = 0.005;
      json j = sphere_on_plane(0.0, 0.0, 0.0, r);
      j["gravity"] = {0, 0, 0};
      j["interactions"][0]["restitution"] = e;
      j["particles"][0]["position"] = {0.0, 0.0, r + 1e-4};
      j["walls"][0]["motion"] = {{"velocity", {0, 0, V}}};
      j["duration"] = 0.01;
      const Scenario sc = parse(j);
      const auto tr = run_recorded(sc.setup, sc.duration);
      INFO("e = " << e);
      CHECK(tr.of(1).back().v.z == Approx((1.0 + e) * V).epsilon(0.01));
    }
  }
}

TEST_CASE("Tangential history survives neighbour-list rebuilds and slot reordering",
          "[physics][neighbor]") {
  // Sphere A slides over sphere B, which rests on a floor: a long frictional A-B contact. A tiny
  // skin forces a rebuild (and a spatial reorder that swaps A and B) every few steps; a huge skin
  // never rebuilds. If the history were lost or mis-signed the trajectories would differ.
  auto make = [](double skin) {
    json j = sphere_on_plane(0.0, 0.5, 0.0);
    j["particles"] = {
        {{"id", 1}, {"position", {0.0, 0.0, 0.005}}, {"radius", 0.005}, {"material", "ball"}},
        {{"id", 2},
         {"position", {0.0015, 0.0003, 0.0149}},
         {"velocity", {0.05, 0.02, 0.0}},
         {"radius", 0.005},
         {"material", "ball"}}};
    j["interactions"].push_back(
        {{"materials", {"ball", "ball"}}, {"restitution", 0.5}, {"friction", 0.5}});
    j["neighbor"] = {{"skin", skin}};
    j["duration"] = 0.05;
    return parse(j);
  };
  const Scenario frequent = make(2e-6), never = make(0.05);
  Simulation a(frequent.setup), b(never.setup);
  a.run(frequent.duration);
  b.run(never.duration);
  CHECK(a.neighbor_list().builds > 50);
  CHECK(b.neighbor_list().builds == 1);
  auto by_id = [](const Simulation& s, std::int64_t id) {
    for (std::size_t i = 0; i < s.particles().size(); ++i)
      if (s.particles().id[i] == id) return i;
    return std::size_t(0);
  };
  for (std::int64_t id : {1, 2}) {
    const std::size_t ia = by_id(a, id), ib = by_id(b, id);
    CHECK(a.particles().x[ia].x == b.particles().x[ib].x);
    CHECK(a.particles().x[ia].z == b.particles().x[ib].z);
    CHECK(a.particles().w[ia].y == b.particles().w[ib].y);
  }
  // The test only means something if the contact lasted and carried a tangential spring.
  CHECK(a.particles().x[by_id(a, 2)].z > 0.012);
}

TEST_CASE("Failures stop the run with a status and a reason", "[physics][failure]") {
  SECTION("a particle leaving the domain") {
    json j = sphere_on_plane(0.0, 0.3, 0.0);
    j["particles"][0]["velocity"] = {20.0, 0.0, 0.0}; // crosses x = 1 m after about 0.05 s
    const Scenario sc = parse(j);
    Simulation sim(sc.setup);
    const RunSummary s = sim.run(sc.duration);
    CHECK(s.status == RunStatus::lost_particles);
    CHECK_THAT(s.reason, Catch::Contains("particle 1 left the domain"));
    CHECK(s.steps < 20000); // stopped early
  }
  SECTION("a forced time step far above the contact limit blows up") {
    // Two stiff spheres pressed into each other with a step 10x the Hertz contact time: the
    // overlap overshoots every step and the energy explodes.
    json j = {
        {"domain", {{"min", {-1, -1, -1}}, {"max", {1, 1, 1}}}},
        {"gravity", {0, 0, 0}},
        {"materials",
         {{{"name", "g"}, {"youngs_modulus", 1e9}, {"poisson_ratio", 0.3}, {"density", 2500}}}},
        {"interactions", {{{"materials", {"g", "g"}}, {"restitution", 1.0}}}},
        {"particles",
         {{{"id", 1},
           {"position", {-0.0009, 0, 0}},
           {"velocity", {1, 0, 0}},
           {"radius", 0.001},
           {"material", "g"}},
          {{"id", 2},
           {"position", {0.0009, 0, 0}},
           {"velocity", {-1, 0, 0}},
           {"radius", 0.001},
           {"material", "g"}}}},
        {"time_step", {{"dt", 1e-4}, {"force", true}}},
        {"failure", {{"check_interval", 1}}},
        {"duration", 0.1}};
    const Scenario sc = parse(j);
    Simulation sim(sc.setup);
    const RunSummary s = sim.run(sc.duration);
    CHECK(s.status != RunStatus::completed);
    CHECK_FALSE(s.reason.empty());
    INFO("status " << to_string(s.status) << ": " << s.reason);
    CHECK((s.status == RunStatus::blowup || s.status == RunStatus::lost_particles ||
           s.status == RunStatus::nan));
  }
}
