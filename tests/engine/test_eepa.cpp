// EEPA (Thakur et al. 2014): the three branches against their closed forms, the Hertz limit, and a
// cohesive bed that settles without gaining energy.
#include <catch2/catch.hpp>
#include <cmath>

#include "demcal/engine/contact_laws.hpp"
#include "demcal/util/error.hpp"
#include "support.hpp"

using namespace demcal;
using namespace demcal::engine;
using nlohmann::json;

namespace {

struct Loop {
  Eepa::Params p;
  Eepa::History h{};
  double R = 1e-3;
  /// Normal hysteretic force at overlap d with no relative velocity (no damping).
  double at(double d) {
    const ContactKinematics c{d, {1, 0, 0}, {0, 0, 0}, R, 1e-6, 1e-7};
    return Eepa::eval(p, c, h).f.x * -1.0;
  }
};

Interaction eepa(double lp, double n, double f0, double gamma, double k1 = -1) {
  Interaction in{"m", "m", "eepa", 0.5, 0.5, 0.0, {}};
  in.eepa.plasticity_ratio = lp;
  in.eepa.overlap_exponent = n;
  in.eepa.pull_off_force = f0;
  in.eepa.surface_energy = gamma;
  in.eepa.loading_stiffness = k1;
  return in;
}

} // namespace

TEST_CASE("EEPA loading-unloading-reloading loop matches the closed-form branches",
          "[unit][eepa]") {
  const Material m{"m", 1e7, 0.3, 2500, false};
  for (double n : {1.5, 1.0}) {
    INFO("n = " << n);
    const double lp = 0.9, f0 = -1e-4, gamma = 0.5;
    Loop L{Eepa::make(m, m, eepa(lp, n, f0, gamma, n == 1.0 ? 2e4 : -1)), {}, 1e-3};
    const double k1 = n == 1.5 ? 4.0 / 3.0 * effective_youngs(m, m) * std::sqrt(L.R) : 2e4;
    const double k2 = k1 / (1 - lp);
    // Loading to delta_max: f0 + k1 delta^n.
    const double dmax = 2e-5;
    for (int k = 1; k <= 20; ++k) {
      const double d = dmax * k / 20;
      CHECK(L.at(d) == Approx(f0 + k1 * std::pow(d, n)).epsilon(1e-12));
    }
    // Plastic overlap delta_p = lambda_p^(1/n) delta_max (0.932 delta_max for n = 1.5).
    const double dp = std::pow(lp, 1.0 / n) * dmax;
    if (n == 1.5) CHECK(dp / dmax == Approx(0.932).epsilon(1e-3));
    // Maximum adhesive force f_min = -(3/2) pi gamma a, a = sqrt(R* delta_p), reached where the
    // unloading line meets the adhesive branch.
    const double fmin = -1.5 * M_PI * gamma * std::sqrt(L.R * dp);
    const double dstar = std::pow(std::pow(dp, n) + fmin / k2, 1.0 / n);
    REQUIRE(dstar > 0);
    const double kadh = -fmin / std::pow(dstar, 5.0);
    // Unloading: f0 + k2 (delta^n - delta_p^n) down to delta*, then f0 - k_adh delta^x.
    for (int k = 19; k >= 1; --k) {
      const double d = dmax * k / 20;
      const double fu = k2 * (std::pow(d, n) - std::pow(dp, n));
      const double expect = d > dstar ? f0 + fu : f0 - kadh * std::pow(d, 5.0);
      CHECK(L.at(d) == Approx(expect).epsilon(1e-9));
    }
    CHECK(L.at(dstar * (1 + 1e-9)) == Approx(f0 + fmin).epsilon(1e-5)); // the pull-off extreme
    // Reloading retraces the unloading line (no new plasticity) ...
    const double d_re = 0.98 * dmax;
    CHECK(L.at(d_re) == Approx(f0 + k2 * (std::pow(d_re, n) - std::pow(dp, n))).epsilon(1e-9));
    // ... and beyond delta_max rejoins the loading curve with a new, larger delta_p.
    const double d_new = 1.2 * dmax;
    CHECK(L.at(d_new) == Approx(f0 + k1 * std::pow(d_new, n)).epsilon(1e-12));
    CHECK(L.h.delta_max == d_new);
    const double d_back = 1.19 * dmax; // above the new delta_p = 0.9^(1/n) 1.2 delta_max
    CHECK(L.at(d_back) ==
          Approx(f0 + k2 * (std::pow(d_back, n) - lp * std::pow(d_new, n))).epsilon(1e-9));
  }
}

TEST_CASE("EEPA with lambda_p = 0 and no adhesion is Hertz", "[unit][eepa]") {
  const Material m{"m", 1e7, 0.3, 2500, false};
  const auto pe = Eepa::make(m, m, eepa(0.0, 1.5, 0.0, 0.0));
  Interaction hm{"m", "m", "hertz_mindlin", 0.5, 0.5, 0.0, {}};
  const auto ph = HertzMindlin::make(m, m, hm);
  Eepa::History he{};
  HertzMindlin::History hh{};
  for (double d : {1e-6, 5e-6, 2e-5, 1e-5, 3e-6}) {
    const ContactKinematics c{d, {0, 0, 1}, {0.01, 0, -0.02}, 1e-3, 1e-5, 1e-6};
    const ContactForce a = Eepa::eval(pe, c, he), b = HertzMindlin::eval(ph, c, hh);
    CHECK(a.f.z == Approx(b.f.z).epsilon(1e-12));
  }
}

namespace {

json impact(const json& extra) {
  json inter = {
      {"materials", {"p", "p"}}, {"model", "eepa"}, {"restitution", 0.5}, {"friction", 0.0}};
  for (auto& [k, v] : extra.items())
    inter[k] = v;
  return {{"domain", {{"min", {-0.01, -0.01, -0.01}}, {"max", {0.01, 0.01, 0.01}}}},
          {"gravity", {0, 0, 0}},
          {"materials",
           {{{"name", "p"}, {"shear_modulus", 1e7}, {"poisson_ratio", 0.3}, {"density", 2500}}}},
          {"interactions", {inter}},
          {"particles",
           {{{"id", 1},
             {"position", {-0.00101, 0, 0}},
             {"velocity", {0.5, 0, 0}},
             {"radius", 0.001},
             {"material", "p"}},
            {{"id", 2},
             {"position", {0.00101, 0, 0}},
             {"velocity", {-0.5, 0, 0}},
             {"radius", 0.001},
             {"material", "p"}}}},
          {"time_step", 5e-8},
          {"duration", 5e-4}};
}

double rebound(const json& extra) {
  const auto sc = demcal::testing::parse(impact(extra));
  const auto tr = demcal::testing::run_recorded(sc.setup, sc.duration, 1000);
  return (tr.of(2).back().v.x - tr.of(1).back().v.x) / 1.0;
}

} // namespace

TEST_CASE("EEPA impacts: Hertz restitution at lambda_p = 0 and plastic dissipation at 0.9",
          "[physics][eepa]") {
  CHECK(rebound({{"plasticity_ratio", 0.0}}) == Approx(0.5).margin(0.01));
  // Without damping (e = 1) the rebound is what the unloading line returns of the loading work:
  // e^2 = (k2/k1) [(1 - l^((n+1)/n)) - (n+1) l (1 - l^(1/n))], l = lambda_p, k2/k1 = 1/(1 - l).
  const double l = 0.9, n = 1.5;
  const double e_ref = std::sqrt(
      ((1 - std::pow(l, (n + 1) / n)) - (n + 1) * l * (1 - std::pow(l, 1 / n))) / (1 - l));
  CHECK(e_ref == Approx(0.29).margin(0.005)); // NOTES.md: at most about 0.29 as e -> 1
  CHECK(rebound({{"plasticity_ratio", 0.9}, {"restitution", 1.0}}) == Approx(e_ref).epsilon(0.01));
  // With e = 0.5 the dashpot takes more (a 1D integration of this law gives 0.151).
  const double e_plastic = rebound({{"plasticity_ratio", 0.9}});
  CHECK(e_plastic == Approx(0.151).margin(0.01));
}

TEST_CASE("A cohesive EEPA bed of 2000 particles at e = 0.5 settles without gaining energy",
          "[physics][eepa]") {
  json j = {
      {"seed", 5},
      {"domain", {{"min", {-0.02, -0.02, -0.001}}, {"max", {0.02, 0.02, 0.12}}}},
      {"materials",
       {{{"name", "powder"}, {"shear_modulus", 5e5}, {"poisson_ratio", 0.3}, {"density", 1500}},
        {{"name", "glass"},
         {"shear_modulus", 2.6e10},
         {"poisson_ratio", 0.22},
         {"density", 2500}}}},
      {"interactions",
       {{{"materials", {"powder", "powder"}},
         {"model", "eepa"},
         {"restitution", 0.5},
         {"friction", 0.5},
         {"rolling_friction", 0.01},
         {"plasticity_ratio", 0.9},
         {"pull_off_force", -2e-5},
         {"surface_energy", 0.05}},
        {{"materials", {"powder", "glass"}}, {"restitution", 0.5}, {"friction", 0.3}}}},
      {"generate",
       {{{"count", 2000},
         {"material", "powder"},
         {"radius_min", 0.0009},
         {"radius_max", 0.0011},
         {"region",
          {{"type", "box"}, {"min", {-0.015, -0.015, 0.001}}, {"max", {0.015, 0.015, 0.11}}}}}}},
      {"walls", demcal::testing::vessel_walls(0.0195, "glass")},
      {"time_step", 1e-5},
      {"duration", 0.35}};
  const auto sc = demcal::testing::parse(j);
  Simulation sim(sc.setup);
  double e_prev = sim.energies().total(), e0 = e_prev, worst_gain = 0;
  const RunSummary s = sim.run(sc.duration, [&](const Simulation& q) {
    if (q.steps() % 500 == 0) {
      const double e = q.energies().total();
      worst_gain = std::max(worst_gain, e - e_prev);
      e_prev = e;
    }
    return true;
  });
  REQUIRE(s.status == RunStatus::completed);
  INFO("initial " << e0 << " J, final " << s.energies.total() << " J, largest gain between samples "
                  << worst_gain << " J, final KE " << s.energies.kinetic << " J");
  CHECK(worst_gain <= 1e-4 * std::abs(e0));
  CHECK(s.energies.total() < e0);
  CHECK(s.energies.kinetic < 1e-5);
  CHECK(sim.particles().size() == 2000);
}

TEST_CASE("EEPA input limits: lambda_p >= 1 and a positive f0 are rejected", "[unit][eepa]") {
  auto message = [](const json& extra) {
    try {
      (void)parse_scenario(impact(extra), "eepa.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK_THAT(message({{"plasticity_ratio", 1.0}}),
             Catch::Contains("/interactions/0/plasticity_ratio") && Catch::Contains("[0, 1)"));
  CHECK_THAT(message({{"pull_off_force", 1e-4}}),
             Catch::Contains("/interactions/0/pull_off_force") && Catch::Contains("<= 0"));
  CHECK_THAT(message({{"overlap_exponent", 1.0}}), Catch::Contains("loading_stiffness"));
  CHECK(message({{"plasticity_ratio", 0.5}}).empty());
}
