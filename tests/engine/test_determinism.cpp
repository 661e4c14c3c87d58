// Reproducibility (Box2D v3 style determinism test) and a golden regression of a frictional bed.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>

#include "support.hpp"

using namespace demcal;
using namespace demcal::engine;
using nlohmann::json;

namespace {

json small_bed(int threads) {
  return {
      {"seed", 42},
      {"threads", threads},
      {"domain", {{"min", {-0.025, -0.025, -0.001}}, {"max", {0.025, 0.025, 0.1}}}},
      {"materials",
       {{{"name", "powder"}, {"youngs_modulus", 5e6}, {"poisson_ratio", 0.3}, {"density", 2500}}}},
      {"interactions",
       {{{"materials", {"powder", "powder"}},
         {"restitution", 0.5},
         {"friction", 0.5},
         {"rolling_friction", 0.1}}}},
      {"generate",
       {{{"count", 600},
         {"material", "powder"},
         {"radius_min", 0.0012},
         {"radius_max", 0.0018},
         {"region",
          {{"type", "cylinder"},
           {"center", {0, 0, 0}},
           {"radius", 0.018},
           {"z_min", 0.002},
           {"z_max", 0.09}}}}}},
      {"walls",
       {{{"name", "base"},
         {"type", "plane"},
         {"point", {0, 0, 0}},
         {"normal", {0, 0, 1}},
         {"material", "powder"}},
        {{"name", "vessel"},
         {"type", "cylinder"},
         {"point", {0, 0, 0}},
         {"radius", 0.02},
         {"material", "powder"},
         {"motion", {{"angular_velocity", 3.0}}}}}},
      {"time_step", 1e-5},
      {"duration", 0.08}};
}

struct Fingerprint {
  std::vector<double> state; // x, v, w of every particle in id order, then wall force and torque
};

/// small_bed with a second material for half the spheres (stiffer, other friction): three
/// material pairs, one parameter set each.
json two_material_bed(int threads) {
  json b = small_bed(threads);
  b["materials"].push_back(
      {{"name", "grain"}, {"youngs_modulus", 2e7}, {"poisson_ratio", 0.25}, {"density", 1500}});
  b["interactions"].push_back({{"materials", {"powder", "grain"}},
                               {"restitution", 0.4},
                               {"friction", 0.3},
                               {"rolling_friction", 0.05}});
  b["interactions"].push_back({{"materials", {"grain", "grain"}},
                               {"restitution", 0.6},
                               {"friction", 0.7},
                               {"rolling_friction", 0.2}});
  json grain = b["generate"][0];
  grain["material"] = "grain";
  b["generate"][0]["count"] = 300;
  grain["count"] = 300;
  b["generate"].push_back(grain);
  return b;
}

/// small_bed with EEPA between the spheres (and at the walls, which are of the same material):
/// plastic, adhesive; with a general adhesion exponent (std::pow) and a pull-off force if odd.
json eepa_bed(int threads, bool odd) {
  json b = small_bed(threads);
  json& in = b["interactions"][0];
  in["model"] = "eepa";
  in["plasticity_ratio"] = 0.8;
  in["surface_energy"] = 0.05;
  in["adhesion_exponent"] = odd ? 1.7 : 1.5;
  if (odd) in["pull_off_force"] = -1e-4;
  return b;
}

enum class Bed { hertz, hertz_two_materials, eepa, eepa_general };

Fingerprint run_bed(int threads, bool energy_budget = false, Bed bed = Bed::hertz) {
  const json input = bed == Bed::hertz_two_materials ? two_material_bed(threads)
                     : bed == Bed::eepa              ? eepa_bed(threads, false)
                     : bed == Bed::eepa_general      ? eepa_bed(threads, true)
                                                     : small_bed(threads);
  Scenario sc = demcal::testing::parse(input);
  sc.setup.energy_budget = energy_budget;
  Simulation sim(sc.setup);
  const RunSummary s = sim.run(sc.duration);
  REQUIRE(s.status == RunStatus::completed);
  const Particles& p = sim.particles();
  std::vector<std::size_t> slot(p.size());
  for (std::size_t i = 0; i < p.size(); ++i)
    slot[static_cast<std::size_t>(p.id[i])] = i;
  Fingerprint f;
  for (std::size_t id = 0; id < p.size(); ++id) {
    const std::size_t i = slot[id];
    for (const Vec3* q : {&p.x[i], &p.v[i], &p.w[i]})
      f.state.insert(f.state.end(), {q->x, q->y, q->z});
  }
  for (const Wall& w : sim.walls())
    f.state.insert(f.state.end(), {w.force.z, w.axial_torque()});
  return f;
}

} // namespace

TEST_CASE("Same inputs and thread count give bit-identical results", "[physics][determinism]") {
  const Fingerprint a = run_bed(2), b = run_bed(2);
  REQUIRE(a.state.size() == b.state.size());
  std::size_t differ = 0;
  for (std::size_t k = 0; k < a.state.size(); ++k)
    differ += a.state[k] != b.state[k];
  CHECK(differ == 0);
}

TEST_CASE("Results are also bit-identical across thread counts (1 vs 2)",
          "[physics][determinism]") {
  // Pair forces go to a per-pair buffer and are gathered per particle in list order; reductions
  // use fixed-size blocks: the summation order never depends on the thread count.
  const Fingerprint a = run_bed(1), b = run_bed(2);
  std::size_t differ = 0;
  for (std::size_t k = 0; k < a.state.size(); ++k)
    differ += a.state[k] != b.state[k];
  CHECK(differ == 0);
}

TEST_CASE("The contact lanes give the scalar loop's bits", "[physics][determinism][lanes]") {
  // Without the energy budget the touching pairs run in lanes (lanes.hpp); with it, one at a time.
  // The budget only books work, so the two runs must agree bit for bit: positions, velocities,
  // spins and the wall loads, after 8000 steps of a polydisperse, frictional bed with rolling
  // resistance in a turning vessel. With two materials the touching pairs are grouped by
  // material pair first; EEPA takes its loading, unloading and adhesive branches as selects.
  const Bed bed = GENERATE(Bed::hertz, Bed::hertz_two_materials, Bed::eepa, Bed::eepa_general);
  const Fingerprint lanes = run_bed(2, false, bed), scalar = run_bed(2, true, bed);
  REQUIRE(lanes.state.size() == scalar.state.size());
  std::size_t differ = 0;
  for (std::size_t k = 0; k < lanes.state.size(); ++k)
    differ += lanes.state[k] != scalar.state[k];
  CHECK(differ == 0);
}

TEST_CASE("Golden regression: frictional bed in a rotating vessel", "[physics][golden]") {
  // Reference values from tests/engine/golden_hertz_bed.json, produced by this engine (Release,
  // x86-64, GCC 12). Tolerance: 1e-6 relative on the aggregates. A change beyond it is a change of
  // physics or numerics and must be explained, then the file regenerated with
  // DEMCAL_WRITE_GOLDEN=1.
  const Fingerprint f = run_bed(2);
  double sum_z = 0, sum_v2 = 0, sum_w2 = 0;
  const std::size_t n = (f.state.size() - 4) / 9;
  for (std::size_t i = 0; i < n; ++i) {
    sum_z += f.state[9 * i + 2];
    sum_v2 += f.state[9 * i + 3] * f.state[9 * i + 3] + f.state[9 * i + 4] * f.state[9 * i + 4] +
              f.state[9 * i + 5] * f.state[9 * i + 5];
    sum_w2 += f.state[9 * i + 6] * f.state[9 * i + 6] + f.state[9 * i + 7] * f.state[9 * i + 7] +
              f.state[9 * i + 8] * f.state[9 * i + 8];
  }
  const json got = {{"mean_z", sum_z / static_cast<double>(n)},
                    {"sum_v2", sum_v2},
                    {"sum_w2", sum_w2},
                    {"base_fz", f.state[f.state.size() - 4]},
                    {"vessel_torque", f.state.back()}};
  const std::string path = demcal::testing::source_path("tests/engine/golden_hertz_bed.json");
  if (std::getenv("DEMCAL_WRITE_GOLDEN")) std::ofstream(path) << got.dump(2) << "\n";
  std::ifstream in(path);
  REQUIRE(in.good());
  const json ref = json::parse(in);
  for (const auto& [key, value] : ref.items()) {
    INFO(key << ": got " << got[key].get<double>() << ", golden " << value.get<double>());
    CHECK(got[key].get<double>() == Approx(value.get<double>()).epsilon(1e-6));
  }
}
