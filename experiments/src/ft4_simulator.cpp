#include "demcal/experiments/ft4_simulator.hpp"

#include <chrono>

#include "demcal/experiments/materials.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::experiments {

namespace {
// Derived quantities a campaign may define (particle-wall frictions chi mu_pp and psi mu_pp);
// the FT4 forms them itself from chi, psi and mu_pp, so they are not inputs.
bool derived_name(const std::string& n) {
  return n == "mu_pg" || n == "mu_pb";
}
} // namespace

Ft4Simulator::Ft4Simulator(Ft4Options options, Ft4Parameters base) : options_(std::move(options)) {
  base_ = rescaled(base, ft4_preset(options_.preset), nullptr);
  experiments::validate(options_, base_);
}

std::unique_ptr<calibration::Simulator> Ft4Simulator::from_json(const JsonNode& node) {
  node.allow_keys({"kind", "material", "params", "fidelity", "tip_speed_mm_s", "conditioning",
                   "split", "fill", "threads", "seed_offset"});
  Ft4Options o;
  o.preset = node.string("fidelity", "quick");
  try {
    ft4_preset(o.preset);
  } catch (const InputError& e) {
    node.child("fidelity").fail(e.what());
  }
  o.tip_speed = node.number("tip_speed_mm_s", {0.0, 1000.0, true, false}, 100.0) * 1e-3;
  o.conditioning = node.boolean("conditioning", false);
  o.split = node.choice("split", {"delete", "sweep"}, "");
  o.fill_pairs = node.integer("fill", 1, 100'000'000, 0);
  o.threads = static_cast<int>(node.integer("threads", 0, 1024, 1));
  Ft4Parameters base;
  if (node.has("params")) {
    base = load_parameters(node.string("params"));
    if (node.has("material")) base.material = node.string("material");
  } else {
    base = load_material(node.string("material")).defaults;
  }
  if (base.material.empty()) node.fail("the FT4 simulator needs a \"material\" name");
  try {
    return std::make_unique<Ft4Simulator>(o, base);
  } catch (const InputError& e) {
    node.fail(e.what());
  }
}

nlohmann::json Ft4Simulator::configuration() const {
  nlohmann::json c = experiments::configuration(options_);
  // The base set's fixed values change results; the campaign's factors override their entries.
  c["base_parameters"] = to_json(base_)["parameters"];
  return c;
}

Ft4Parameters Ft4Simulator::parameters_for(const calibration::Parameters& parameters) const {
  Ft4Parameters p = base_;
  for (const auto& [name, v] : parameters)
    if (!derived_name(name)) set_parameter(p, name, v);
  return p;
}

void Ft4Simulator::validate(const calibration::Parameters& parameters) const {
  const Ft4Parameters p = parameters_for(parameters);
  experiments::validate(options_, p);
}

calibration::SimulationResult Ft4Simulator::run(const calibration::Parameters& parameters,
                                                std::int64_t seed) const {
  const auto t0 = std::chrono::steady_clock::now();
  Ft4Options o = options_;
  o.seed = static_cast<std::uint64_t>(seed);
  const Ft4Result r = run_ft4(o, parameters_for(parameters));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!r.ok) return calibration::SimulationResult::failure(r.reason, wall);
  calibration::SimulationResult out;
  out.wall_time_s = wall;
  out.scalars["E_T"] = r.tests.back().E_T_mJ;
  out.scalars["bulk_density"] = r.bulk_density;
  out.scalars["bed_mass_g"] = r.bed_mass_kg * 1e3;
  calibration::Curve ec;
  for (const Ft4Sample& s : r.tests.back().curve)
    ec.emplace_back(s.depth_mm, s.Ec_mJ);
  out.curves["E_c"] = std::move(ec);
  return out;
}

std::span<const calibration::SimulatorKind> simulator_kinds() {
  static const calibration::SimulatorKind kinds[] = {
      {"ft4", "FT4 Basic Flow Energy test on the DEM engine (docs/ft4.md)",
       &Ft4Simulator::from_json},
  };
  return kinds;
}

} // namespace demcal::experiments
