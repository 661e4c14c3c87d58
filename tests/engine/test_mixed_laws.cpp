// Several contact laws in one run: every material pair, particle-wall pairs included, uses the law
// its interaction names; each contact follows its own law, and the run stays deterministic.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>

#include "support.hpp"

using namespace demcal;
using namespace demcal::engine;
using nlohmann::json;

namespace {

json material(const std::string& name) {
  return {{"name", name}, {"shear_modulus", 1e7}, {"poisson_ratio", 0.3}, {"density", 2500}};
}

json hertz(const std::string& a, const std::string& b, double e) {
  return {{"materials", {a, b}}, {"restitution", e}, {"friction", 0.0}};
}

json eepa(const std::string& a, const std::string& b, double lambda_p) {
  return {{"materials", {a, b}},
          {"model", "eepa"},
          {"restitution", 1.0},
          {"friction", 0.0},
          {"plasticity_ratio", lambda_p}};
}

/// Undamped EEPA rebound (test_eepa.cpp): e^2 = (k2/k1) [(1 - l^((n+1)/n)) - (n+1) l (1 -
/// l^(1/n))].
double eepa_rebound(double l) {
  const double n = 1.5;
  return std::sqrt(((1 - std::pow(l, (n + 1) / n)) - (n + 1) * l * (1 - std::pow(l, 1 / n))) /
                   (1 - l));
}

json sphere(int id, const std::string& mat, const json& x, const json& v) {
  return {{"id", id}, {"position", x}, {"velocity", v}, {"radius", 0.001}, {"material", mat}};
}

} // namespace

TEST_CASE("Each material pair follows its own contact law within one run", "[physics][laws]") {
  // Five impacts far apart in one run: A-A Hertz (e = 0.5), B-B EEPA (lambda_p = 0.9), A-B EEPA
  // (lambda_p = 0.5), A on the wall with Hertz, B on the wall with EEPA (lambda_p = 0.9).
  const double v = 0.5;
  const json j = {{"domain", {{"min", {-0.1, -0.1, -0.1}}, {"max", {0.1, 0.1, 0.1}}}},
                  {"gravity", {0, 0, 0}},
                  {"materials", {material("A"), material("B"), material("W")}},
                  {"interactions",
                   {hertz("A", "A", 0.5), eepa("B", "B", 0.9), eepa("A", "B", 0.5),
                    hertz("A", "W", 0.5), eepa("B", "W", 0.9)}},
                  {"particles",
                   {sphere(1, "A", {-0.00101, 0, 0.05}, {v, 0, 0}),
                    sphere(2, "A", {0.00101, 0, 0.05}, {-v, 0, 0}),
                    sphere(3, "B", {-0.00101, 0.02, 0.05}, {v, 0, 0}),
                    sphere(4, "B", {0.00101, 0.02, 0.05}, {-v, 0, 0}),
                    sphere(5, "A", {-0.00101, 0.04, 0.05}, {v, 0, 0}),
                    sphere(6, "B", {0.00101, 0.04, 0.05}, {-v, 0, 0}),
                    sphere(7, "A", {0, 0, -0.0490}, {0, 0, -v}),
                    sphere(8, "B", {0.02, 0, -0.0490}, {0, 0, -v})}},
                  {"walls",
                   {{{"name", "floor"},
                     {"type", "plane"},
                     {"point", {0, 0, -0.05}},
                     {"normal", {0, 0, 1}},
                     {"material", "W"}}}},
                  {"time_step", {{"dt", 5e-8}, {"force", true}}},
                  {"duration", 3e-3}};
  const auto tr = demcal::testing::run_recorded(demcal::testing::parse(j).setup, 3e-3, 1000);
  auto pair_rebound = [&](int a, int b) {
    return (tr.of(b).back().v.x - tr.of(a).back().v.x) / (2 * v);
  };
  CHECK(pair_rebound(1, 2) == Approx(0.5).margin(0.01));
  CHECK(pair_rebound(3, 4) == Approx(eepa_rebound(0.9)).epsilon(0.01));
  CHECK(pair_rebound(5, 6) == Approx(eepa_rebound(0.5)).epsilon(0.01));
  CHECK(tr.of(7).back().v.z / v == Approx(0.5).margin(0.01));
  CHECK(tr.of(8).back().v.z / v == Approx(eepa_rebound(0.9)).epsilon(0.01));
  // The laws differ enough that a contact using the wrong one would fail the checks above.
  CHECK(eepa_rebound(0.5) > 0.6);
  CHECK(eepa_rebound(0.9) < 0.3);
}

namespace {

json mixed_bed(int threads) {
  json inter = {{{"materials", {"A", "A"}},
                 {"restitution", 0.5},
                 {"friction", 0.5},
                 {"rolling_friction", 0.05}},
                {{"materials", {"B", "B"}},
                 {"model", "eepa"},
                 {"restitution", 0.5},
                 {"friction", 0.5},
                 {"rolling_friction", 0.05},
                 {"surface_energy", 0.02}},
                {{"materials", {"A", "B"}},
                 {"model", "eepa"},
                 {"restitution", 0.6},
                 {"friction", 0.4},
                 {"plasticity_ratio", 0.5}},
                {{"materials", {"A", "W"}}, {"restitution", 0.5}, {"friction", 0.4}},
                {{"materials", {"B", "W"}},
                 {"model", "eepa"},
                 {"restitution", 0.5},
                 {"friction", 0.4},
                 {"plasticity_ratio", 0.7}}};
  auto region = [](double z0, double z1) {
    return json{{"type", "cylinder"},
                {"center", {0, 0, 0}},
                {"radius", 0.018},
                {"z_min", z0},
                {"z_max", z1}};
  };
  return {{"seed", 7},
          {"threads", threads},
          {"energy_budget", true},
          {"domain", {{"min", {-0.025, -0.025, -0.001}}, {"max", {0.025, 0.025, 0.1}}}},
          {"materials",
           {{{"name", "A"}, {"youngs_modulus", 5e6}, {"poisson_ratio", 0.3}, {"density", 2500}},
            {{"name", "B"}, {"youngs_modulus", 5e6}, {"poisson_ratio", 0.3}, {"density", 2000}},
            {{"name", "W"}, {"youngs_modulus", 2e11}, {"poisson_ratio", 0.3}, {"density", 7800}}}},
          {"interactions", inter},
          {"generate",
           {{{"count", 300},
             {"material", "A"},
             {"radius_min", 0.0012},
             {"radius_max", 0.0016},
             {"velocity", {0, 0, -0.5}},
             {"region", region(0.002, 0.035)}},
            {{"count", 300},
             {"material", "B"},
             {"radius_min", 0.0012},
             {"radius_max", 0.0016},
             {"velocity", {0, 0, -0.5}},
             {"region", region(0.035, 0.07)}}}},
          {"walls",
           {{{"name", "base"},
             {"type", "mesh"},
             {"material", "W"},
             {"shape",
              {{"type", "disc"}, {"center", {0, 0, 0}}, {"normal", {0, 0, 1}}, {"radius", 0.024}}},
             {"motion", {{"angular_velocity", 3.0}}}},
            {{"name", "vessel"},
             {"type", "cylinder"},
             {"point", {0, 0, 0}},
             {"radius", 0.02},
             {"material", "W"}}}},
          {"time_step", 1e-5},
          {"duration", 0.08}};
}

std::vector<double> fingerprint(const Simulation& sim) {
  const Bodies& b = sim.bodies();
  std::vector<double> f;
  for (std::size_t i = 0; i < b.size(); ++i)
    f.insert(f.end(), {b.x[i].x, b.x[i].y, b.x[i].z, b.v[i].x, b.v[i].y, b.v[i].z, b.w[i].x});
  const Energies e = sim.energies();
  f.insert(f.end(), {sim.meshes()[0].force.z, sim.meshes()[0].axial_torque(), e.elastic,
                     e.normal_damping, e.friction, e.rolling, e.plastic, e.wall_work});
  return f;
}

std::size_t differ(const std::vector<double>& a, const std::vector<double>& b) {
  std::size_t d = a.size() == b.size() ? 0 : 1;
  for (std::size_t k = 0; k < std::min(a.size(), b.size()); ++k)
    d += a[k] != b[k];
  return d;
}

} // namespace

TEST_CASE("A bed of two materials with three laws is bit-identical across thread counts",
          "[physics][laws][determinism]") {
  std::vector<double> f[2];
  for (int t : {1, 2}) {
    const auto sc = demcal::testing::parse(mixed_bed(t));
    Simulation sim(sc.setup);
    const RunSummary s = sim.run(sc.duration);
    REQUIRE(s.status == RunStatus::completed);
    REQUIRE(sim.particles().size() >= 512); // above the parallel threshold
    f[t - 1] = fingerprint(sim);
    const Energies e = sim.energies();
    INFO("threads " << t << ": closure " << std::abs(e.residual()) / e.dissipated());
    CHECK(e.plastic > 0.0);
    CHECK(e.wall_work != 0.0);
    CHECK(std::abs(e.residual()) < 1e-3 * (e.dissipated() + std::abs(e.wall_work)));
    CHECK(sim.contact_count() > 300);
  }
  CHECK(differ(f[0], f[1]) == 0);
}

TEST_CASE("A run with several laws restarts from a checkpoint bit for bit", "[physics][laws]") {
  const auto sc = demcal::testing::parse(mixed_bed(2));
  Simulation a(sc.setup);
  a.run(0.05);
  const std::string file = std::string(DEMCAL_BINARY_DIR) + "/test_mixed_laws.bin";
  a.save_checkpoint(file);
  a.run(0.01);
  Simulation b(sc.setup);
  b.load_checkpoint(file);
  b.run(0.01);
  CHECK(differ(fingerprint(a), fingerprint(b)) == 0);
}

TEST_CASE("A scenario file may name a different contact model per interaction", "[unit][laws]") {
  const std::string path = std::string(DEMCAL_BINARY_DIR) + "/test_mixed_laws.json";
  std::ofstream(path) << mixed_bed(1).dump(2);
  const Scenario sc = load_scenario(path);
  std::vector<std::string> models;
  for (const Interaction& in : sc.setup.interactions)
    models.push_back(in.model);
  CHECK(models ==
        std::vector<std::string>{"hertz_mindlin", "eepa", "eepa", "hertz_mindlin", "eepa"});
  CHECK(sc.setup.interactions[2].eepa.plasticity_ratio == 0.5);
  CHECK_NOTHROW(Simulation(sc.setup));
}
