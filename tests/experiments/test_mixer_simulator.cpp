// The "mixer" simulator kind (experiments/mixer_simulator.hpp; docs/calibration.md, "The mixer
// simulator"): reading, identity, response names, the routing of campaign parameters to a
// powder's set or an effect, the refusal of bad names, and one micro run through the simulator
// (responses as declared, deterministic for a seed, the same run as the shared mixing setup).
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <nlohmann/json.hpp>

#include "demcal/experiments/effects.hpp"
#include "demcal/experiments/ft4_simulator.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/experiments/mixer_simulator.hpp"
#include "demcal/experiments/mixing_setup.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/json_input.hpp"
#include "experiment_support.hpp"
#include "temp_dir.hpp"

using namespace demcal;
using namespace demcal::experiments;

namespace {

const char* const kMicro =
    R"({"kind": "mixer", "experiment": "dry_P_5_W_6", "fidelity": "micro", "stops_s": [0, 0.5]})";

std::unique_ptr<calibration::Simulator> mixer(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text);
  return MixerSimulator::from_json(JsonNode(j, "campaign.json", "/simulator"));
}

const MixerSimulator& as_mixer(const std::unique_ptr<calibration::Simulator>& s) {
  return dynamic_cast<const MixerSimulator&>(*s);
}

/// The InputError message of validate(parameters), or "" when it passes.
std::string refusal(const calibration::Simulator& s, const calibration::Parameters& p) {
  return demcal::testing::input_error_of([&] { s.validate(p); });
}

std::string construction_refusal(const std::string& text) {
  return demcal::testing::input_error_of([&] { mixer(text); });
}

} // namespace

TEST_CASE("The mixer simulator reads its file and names its responses per stop and point",
          "[unit]") {
  const auto s = mixer(kMicro);
  CHECK(s->kind() == "mixer");
  CHECK(s->fidelity() == "micro");
  CHECK(s->material() == "P_5+W_6");
  const std::vector<std::string> r = s->responses();
  // fill_level, then per stop 3 RSDs and 8 chroma and 8 concentration values.
  REQUIRE(r.size() == 1 + 2 * (3 + 8 + 8));
  CHECK(r[0] == "fill_level");
  CHECK(r[1] == "rsd_chroma@0s");
  CHECK(r[2] == "rsd_whole@0s");
  CHECK(r[3] == "rsd_central@0s");
  CHECK(r[4] == "chroma@0s/p1");
  CHECK(r[12] == "concentration@0s/p1");
  CHECK(r[20] == "rsd_chroma@0.5s");
  CHECK(r.back() == "concentration@0.5s/p8");
  // The default stops are the experiment's stop times, labelled as fmt_g(t, 6) writes them.
  const auto all = mixer(R"({"kind": "mixer", "experiment": "dry_P_5_W_6"})");
  const MixingExperiment x = find_mixing_experiment("dry_P_5_W_6");
  REQUIRE(as_mixer(all).stops().size() == x.stops.size());
  CHECK(as_mixer(all).stops().back() == x.stops.back().time_s);
  CHECK(all->fidelity() == "quick");
  const auto sixty = mixer(
      R"({"kind": "mixer", "experiment": "dry_P_5_W_6", "fidelity": "micro", "stops_s": [60]})");
  CHECK(sixty->responses()[1] == "rsd_chroma@60s");
  // Registered next to ft4.
  const calibration::SimulatorRegistry registry(
      {calibration::builtin_simulator_kinds(), simulator_kinds()});
  REQUIRE(registry.find("mixer") != nullptr);
  REQUIRE(registry.find("ft4") != nullptr);
  const nlohmann::json j = nlohmann::json::parse(kMicro);
  CHECK(registry.make(JsonNode(j, "campaign.json"))->kind() == "mixer");
}

TEST_CASE("The mixer simulator's identity holds what changes a result and never the threads",
          "[unit]") {
  const nlohmann::json c = mixer(kMicro)->configuration();
  CHECK(c["experiment"] == "mlh12_mixer");
  CHECK(c["preset"]["name"] == "micro");
  CHECK(c["cross_rule"] == "average");
  CHECK(c["stops_s"] == nlohmann::json::array({0.5}));
  CHECK(c["reported_stops_s"] == nlohmann::json::array({0.0, 0.5}));
  CHECK(c["mixing_experiment"]["name"] == "dry_P_5_W_6");
  CHECK(c["mixing_experiment"]["powders"][0]["mass_g"] == 600.0);
  CHECK(c["mixing_experiment"]["powders"][0]["side"] == "low_x");
  CHECK(c["mixing_experiment"]["sampling_points_mm"].size() == 8);
  CHECK(c["powders"][0]["name"] == "P_5");
  CHECK(c["powders"][1]["name"] == "W_6");
  CHECK(c["base_parameters"]["P_5"]["mu_pp"] ==
        rescaled(load_material("P_5").defaults, ft4_preset("micro"), nullptr).mu_pp);
  CHECK_FALSE(c.contains("effects"));
  CHECK_FALSE(c.contains("threads"));
  CHECK(mixer(R"({"kind": "mixer", "experiment": "dry_P_5_W_6", "fidelity": "micro",
                  "stops_s": [0, 0.5], "threads": 2})")
            ->configuration() == c);
  // Fixed effects, another rule, other stops: other computations, other identities.
  const nlohmann::json e = mixer(R"({"kind": "mixer", "experiment": "dry_P_5_W_6",
      "fidelity": "micro", "stops_s": [0, 0.5], "effects": {"cross_material": {}}})")
                               ->configuration();
  CHECK(e["effects"] ==
        nlohmann::json::parse(
            R"({"cross_material": {"cohesion_factor": 0.5, "friction_factor": 1.0}})"));
  CHECK(mixer(R"({"kind": "mixer", "experiment": "dry_P_5_W_6", "fidelity": "micro",
                  "stops_s": [0, 0.5], "cross_rule": "geometric"})")
            ->configuration()["cross_rule"] == "geometric");
  CHECK(mixer(R"({"kind": "mixer", "experiment": "dry_P_5_W_6", "fidelity": "micro",
                  "stops_s": [0.5]})")
            ->configuration() != c);

  // A base set from a parameter file.
  demcal::testing::TempDir dir;
  Ft4Parameters p = load_material("P_5").defaults;
  p.preset = "micro";
  p.mu_pp = 0.33;
  save_parameters(p, dir.file("p5.json"));
  const auto f = mixer(R"({"kind": "mixer", "experiment": "dry_P_5_W_6", "fidelity": "micro",
      "stops_s": [0, 0.5], "materials": {"P_5": {"params": ")" +
                       dir.file("p5.json") + R"("}}})");
  CHECK(as_mixer(f).bases().at("P_5").mu_pp == 0.33);
  CHECK(as_mixer(f).bases().at("W_6").mu_pp == load_material("W_6").defaults.mu_pp);
  CHECK(f->configuration()["base_parameters"]["P_5"]["mu_pp"] == 0.33);
}

TEST_CASE("Campaign parameters reach a powder's set or switch an effect on", "[unit]") {
  const auto s = mixer(kMicro);
  const MixerSimulator& m = as_mixer(s);
  const MixingRun base = m.run_for({}, 1);
  CHECK(base.a.name == "P_5");
  CHECK(base.b.name == "W_6");
  CHECK(base.options.effects.empty());

  const MixingRun run = m.run_for({{"P_5.mu_pp", 0.7}, {"W_6.e", 0.35}, {"P_5.mu_pg", 0.2}}, 9);
  CHECK(run.options.seed == 9);
  CHECK(run.a.parameters.mu_pp == 0.7);
  CHECK(run.b.parameters.mu_pp == base.b.parameters.mu_pp);
  CHECK(run.b.parameters.e == 0.35);
  CHECK(run.a.parameters.e == base.a.parameters.e);
  CHECK(run.a.parameters.chi == base.a.parameters.chi);

  const MixingRun cross = m.run_for({{"effect.cross_material.cohesion_factor", 2.0}}, 1);
  REQUIRE(cross.options.effects.size() == 1);
  CHECK(cross.options.effects[0] ==
        EffectSpec{"cross_material", {{"cohesion_factor", 2.0}, {"friction_factor", 1.0}}});
  CHECK(cross.a.parameters.f0 == base.a.parameters.f0);
  CHECK(refusal(*s, {{"P_5.mu_pp", 0.7}, {"effect.cross_material.cohesion_factor", 2.0}}).empty());

  // The shared setup: what synth simulates for the same description and sets.
  const MixingRun shared =
      mixing_run(find_mixing_experiment("dry_P_5_W_6", false), m.bases(), "micro", {0.0, 0.5});
  CHECK(configuration(shared.options) == configuration(base.options));
  CHECK(shared.a.mass == 0.6);
  CHECK(shared.options.sampling_points.front() == Approx(21.875e-3 - 0.175));
  CHECK(shared.options.scoop.depth == Approx(0.020));
}

TEST_CASE("The mixer simulator refuses bad names and values with InputError", "[unit]") {
  const auto s = mixer(kMicro);
  CHECK_THAT(refusal(*s, {{"mu_pp", 0.5}}), Catch::Contains("campaign parameter \"mu_pp\"") &&
                                                Catch::Contains("<material>.<parameter>"));
  CHECK_THAT(refusal(*s, {{"P_9.mu_pp", 0.5}}),
             Catch::Contains("P_9 is not a powder of the mixing experiment dry_P_5_W_6") &&
                 Catch::Contains("P_5, W_6"));
  CHECK_THAT(refusal(*s, {{"P_5.mu_pq", 0.5}}),
             Catch::Contains("campaign parameter \"P_5.mu_pq\"") &&
                 Catch::Contains("unknown DEM parameter"));
  CHECK_THAT(refusal(*s, {{"P_5.e", 1.5}}), Catch::Contains("DEM parameter e = 1.5 is outside"));
  CHECK_THAT(refusal(*s, {{"effect.blade_twist_error.factor", 1.0}}),
             Catch::Contains("effect blade_twist_error does not act on the mixer"));
  CHECK_THAT(refusal(*s, {{"effect.cross_material.cohesion_factor", 9.0}}),
             Catch::Contains("cohesion_factor = 9 is outside its range [0, 4]"));
  CHECK_THAT(refusal(*s, {{"effect.cross_material.glue", 1.0}}),
             Catch::Contains("has no parameter \"glue\""));
  CHECK_THAT(refusal(*s, {{"effect.static_charge.charge", 1.0}}),
             Catch::Contains("unknown effect \"static_charge\""));

  const std::string head =
      R"({"kind": "mixer", "experiment": "dry_P_5_W_6", "fidelity": "micro", )";
  CHECK_THAT(construction_refusal(head + R"("stops_s": [0.5], "rpm": 30})"),
             Catch::Contains("/simulator") && Catch::Contains("rpm"));
  CHECK_THAT(construction_refusal(R"({"kind": "mixer", "experiment": "no_such_experiment"})"),
             Catch::Contains("/simulator/experiment"));
  CHECK_THAT(
      construction_refusal(R"({"kind": "mixer", "experiment": "dry_P_5_W_6", "fidelity": "huge"})"),
      Catch::Contains("/simulator/fidelity"));
  CHECK_THAT(construction_refusal(head + R"("stops_s": [0.5, 0.2]})"),
             Catch::Contains("/simulator/stops_s/1") && Catch::Contains("strictly increasing"));
  CHECK_THAT(construction_refusal(head + R"("stops_s": [0]})"),
             Catch::Contains("/simulator/stops_s") && Catch::Contains("after 0 s"));
  CHECK_THAT(construction_refusal(head + R"("materials": {"P_9": {}}})"),
             Catch::Contains("/simulator/materials/P_9") &&
                 Catch::Contains("not a powder of the mixing experiment"));
  CHECK_THAT(construction_refusal(head + R"("materials": {"P_5": {"file": "x"}}})"),
             Catch::Contains("/simulator/materials/P_5"));
  CHECK_THAT(construction_refusal(head + R"("effects": {"blade_twist_error": {}}})"),
             Catch::Contains("/simulator/effects/blade_twist_error") &&
                 Catch::Contains("does not act on the mixer"));
  CHECK_THAT(construction_refusal(head + R"("effects": {"cross_material": {"glue": 1}}})"),
             Catch::Contains("/simulator/effects/cross_material/glue"));
  CHECK_THAT(construction_refusal(head + R"("cross_rule": "median"})"),
             Catch::Contains("/simulator/cross_rule") && Catch::Contains("average, geometric"));
}

TEST_CASE("A micro mixer run through the simulator returns every response, deterministically",
          "[integration]") {
  const auto s = mixer(kMicro);
  const calibration::Parameters p = {{"P_5.mu_pp", 0.5},
                                     {"effect.cross_material.cohesion_factor", 1.0}};
  s->validate(p);
  const calibration::SimulationResult a = s->run(p, 7);
  INFO(a.reason);
  REQUIRE(a.status == calibration::SimulationResult::Status::done);
  std::vector<std::string> names;
  for (const auto& [name, v] : a.scalars) {
    names.push_back(name);
    CHECK(std::isfinite(v));
  }
  std::vector<std::string> declared = s->responses();
  std::sort(declared.begin(), declared.end());
  CHECK(names == declared);
  CHECK(a.scalars.at("fill_level") > 1.0);
  // Segregated after the fill: powder A fills the low-x end, B the high-x end.
  CHECK(a.scalars.at("concentration@0s/p1") > 0.9);
  CHECK(a.scalars.at("concentration@0s/p8") < 0.1);
  const calibration::Curve& curve = a.curves.at("rsd_chroma");
  REQUIRE(curve.size() == 2);
  CHECK(curve[1].first == 0.5);
  CHECK(curve[1].second == a.scalars.at("rsd_chroma@0.5s"));

  // The same seed and parameters: the same result, bit for bit.
  const calibration::SimulationResult b = s->run(p, 7);
  REQUIRE(b.status == calibration::SimulationResult::Status::done);
  CHECK(b.scalars == a.scalars);
  CHECK(b.curves == a.curves);

  // The measurement-only effects change no particle's motion: the run re-measured from its
  // scoop depth profiles is, bit for bit, a run simulated with them (docs/diagnosis.md,
  // "Screening").
  const auto measured = mixer(R"({"kind": "mixer", "experiment": "dry_P_5_W_6",
      "fidelity": "micro", "stops_s": [0, 0.5], "effects": {"sampling_depth": {"depth_mm":
      42.5}, "chroma_nonlinearity": {"exponent": 2.2}}})");
  const calibration::SimulationResult simulated = measured->run(p, 7);
  REQUIRE(simulated.status == calibration::SimulationResult::Status::done);
  const auto remeasured = measured->remeasure(p, a.scalars, a.curves);
  REQUIRE(remeasured.has_value());
  REQUIRE(remeasured->status == calibration::SimulationResult::Status::done);
  CHECK(remeasured->scalars == simulated.scalars);
  CHECK(remeasured->curves == simulated.curves);
  CHECK(remeasured->scalars.at("rsd_chroma@0.5s") != a.scalars.at("rsd_chroma@0.5s"));
  // Not at a depth of the profile (0.5 mm steps to 80 mm), or without profiles: no answer.
  CHECK_FALSE(mixer(R"({"kind": "mixer", "experiment": "dry_P_5_W_6", "fidelity": "micro",
      "stops_s": [0, 0.5], "effects": {"sampling_depth": {"depth_mm": 42.3}}})")
                  ->remeasure(p, a.scalars, a.curves)
                  .has_value());
  CHECK_FALSE(measured->remeasure(p, a.scalars, {}).has_value());
}
