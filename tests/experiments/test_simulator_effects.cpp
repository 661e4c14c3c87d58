// Effects of the library (experiments/effects.hpp) in the "ft4" simulator kind
// (ft4_simulator.hpp; docs/calibration.md): fixed effects from the simulator's "effects" object,
// campaign parameters effect.<effect>.<param> switching an effect on, the refusal of bad names
// and values, stored identities kept for simulators without effects, and at the micro preset
// the rate_dependence effect being the identity at its reference speed.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "demcal/calibration/config.hpp"
#include "demcal/experiments/effects.hpp"
#include "demcal/experiments/ft4_calibration.hpp"
#include "demcal/experiments/ft4_simulator.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/json_input.hpp"
#include "experiment_support.hpp"

using namespace demcal;
using namespace demcal::experiments;

namespace {

/// configuration().dump() of {"kind": "ft4", "material": "P_5"} as the code before effects and
/// stroke_mm were added wrote it: the identity of every stored run of such a campaign.
const char* const kDefaultConfiguration =
    R"({"aspect_ratio":1.25,"base_parameters":{"K_tm":0.2857142857142857,"chi":0.6,"e":0.45,)"
    R"("f0":-3.745e-05,"lambda_p":0.9,"mu_pp":0.45,"mu_r":0.01,"n":1.5,"poisson_ratio":0.25,)"
    R"("psi":0.6,"rho_s":1450.0,"surface_energy":0.2737,"x":5.0},)"
    R"("blade":{"geometry":{"chord":0.01,"chord_segments":8,"handedness":"right",)"
    R"("radial_segments":41,"shaft_length":0.09,"shaft_radius":0.0035,"thickness":0.0009,)"
    R"("twist":[[0.006,0.05235987755982989],[0.01,0.2617993877991494],[0.014,)"
    R"(0.5235987755982988],[0.018,0.8203047484373349],[0.022,1.0995574287564276],[0.024,)"
    R"(1.1344640137963142]]},"stl":"","tip_radius":0.024},"conditioning":false,)"
    R"("conditioning_tip_speed":0.06,"experiment":"ft4_bfe","fill_mass":0.0,"fill_pairs":0,)"
    R"("helix_angle_deg":5.0,"preset":{"name":"quick","particle_radius":0.0026,)"
    R"("shear_modulus":500000.0},"sample_rate":20.0,"sequence":[],)"
    R"("settle":{"kinetic_energy":1e-05,"max_time":4.0},"shape":"pair","split":"delete",)"
    R"("split_height":0.08,"stroke":0.07,"sweep":{"ramp":1.0,"speed":0.05},)"
    R"("time_step_fraction":0.07,"tip_speed":0.1,"vessel_radius":0.025})";

std::unique_ptr<calibration::Simulator> ft4(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text);
  return Ft4Simulator::from_json(JsonNode(j, "campaign.json", "/simulator"));
}

const Ft4Simulator& as_ft4(const std::unique_ptr<calibration::Simulator>& s) {
  return dynamic_cast<const Ft4Simulator&>(*s);
}

/// The InputError message of validate(parameters), or "" when it passes.
std::string refusal(const calibration::Simulator& s, const calibration::Parameters& p) {
  return demcal::testing::input_error_of([&] { s.validate(p); });
}

std::string construction_refusal(const std::string& text) {
  return demcal::testing::input_error_of([&] { ft4(text); });
}

} // namespace

TEST_CASE("An ft4 simulator without effects keeps the configuration it always had", "[unit]") {
  CHECK(ft4(R"({"kind": "ft4", "material": "P_5"})")->configuration().dump() ==
        kDefaultConfiguration);
  // The default stroke given explicitly is the same computation and the same identity.
  CHECK(ft4(R"({"kind": "ft4", "material": "P_5", "stroke_mm": 70})")->configuration().dump() ==
        kDefaultConfiguration);
  const auto short_stroke = ft4(R"({"kind": "ft4", "material": "P_5", "stroke_mm": 15})");
  CHECK(short_stroke->configuration()["stroke"] == 0.015);
  CHECK(as_ft4(short_stroke).options().stroke == 0.015);
  // Empty effects are no effects.
  CHECK(ft4(R"({"kind": "ft4", "material": "P_5", "effects": {}})")->configuration().dump() ==
        kDefaultConfiguration);
}

TEST_CASE("A fixed effect that changes nothing in the run is left out of its identity", "[unit]") {
  // rate_dependence at its reference speed multiplies f0, Delta_gamma and mu_pp by exactly 1:
  // the run is the one without it (the micro case below checks the results bit for bit).
  const auto plain = ft4(R"({"kind": "ft4", "material": "P_5", "fidelity": "micro"})");
  const auto inert = ft4(R"({"kind": "ft4", "material": "P_5", "fidelity": "micro",
      "effects": {"rate_dependence": {"exponent": 0.8, "friction_log_slope": 0.2}}})");
  CHECK(inert->configuration() == plain->configuration());
  // With another effect that acts, only the inert one is left out.
  const auto both = ft4(R"({"kind": "ft4", "material": "P_5", "fidelity": "micro",
      "effects": {"rate_dependence": {"exponent": 0.8}, "wall_adhesion": {"pull_off_ratio": 2}}})");
  REQUIRE(both->configuration().contains("effects"));
  CHECK(both->configuration()["effects"] ==
        nlohmann::json::parse(
            R"({"wall_adhesion": {"pull_off_ratio": 2.0, "surface_energy_ratio": 1.0}})"));
  // Away from the reference speed it acts and stays.
  const auto slow = ft4(R"({"kind": "ft4", "material": "P_5", "fidelity": "micro",
      "tip_speed_mm_s": 40, "effects": {"rate_dependence": {"exponent": 0.8}}})");
  REQUIRE(slow->configuration().contains("effects"));
  CHECK(slow->configuration()["effects"].contains("rate_dependence"));
  // A zero exponent and slope make it inert at every speed.
  const auto zero = ft4(R"({"kind": "ft4", "material": "P_5", "fidelity": "micro",
      "tip_speed_mm_s": 40, "effects": {"rate_dependence": {"exponent": 0}}})");
  CHECK_FALSE(zero->configuration().contains("effects"));
}

TEST_CASE("Fixed effects enter the ft4 identity and campaign parameters switch effects on",
          "[unit]") {
  const auto s = ft4(R"({"kind": "ft4", "material": "P_5", "fidelity": "micro",
                        "effects": {"wall_adhesion": {"pull_off_ratio": 2}}})");
  const nlohmann::json c = s->configuration();
  REQUIRE(c.contains("effects"));
  CHECK(c["effects"] ==
        nlohmann::json::parse(
            R"({"wall_adhesion": {"pull_off_ratio": 2.0, "surface_energy_ratio": 1.0}})"));
  const Ft4Simulator& f = as_ft4(s);
  // Without effect parameters a run switches on the fixed set.
  CHECK(f.effects_for({{"mu_pp", 0.5}}) == canonical(f.options().effects));
  // effect.rate_dependence.exponent adds that effect with the others at their defaults.
  const EffectSet added = f.effects_for({{"mu_pp", 0.5}, {"effect.rate_dependence.exponent", 0.7}});
  REQUIRE(added.size() == 2);
  CHECK(added[0] ==
        EffectSpec{"wall_adhesion", {{"pull_off_ratio", 2.0}, {"surface_energy_ratio", 1.0}}});
  CHECK(added[1] ==
        EffectSpec{
            "rate_dependence",
            {{"exponent", 0.7}, {"friction_log_slope", 0.0}, {"reference_speed_mm_s", 100.0}}});
  // A campaign value replaces the fixed one of the same parameter only.
  const EffectSet replaced = f.effects_for({{"effect.wall_adhesion.surface_energy_ratio", 0.25}});
  REQUIRE(replaced.size() == 1);
  CHECK(replaced[0] ==
        EffectSpec{"wall_adhesion", {{"pull_off_ratio", 2.0}, {"surface_energy_ratio", 0.25}}});
  // The DEM set ignores effect parameters and the derived frictions.
  const Ft4Parameters p =
      f.parameters_for({{"mu_pp", 0.55}, {"mu_pg", 0.3}, {"effect.rate_dependence.exponent", 0.7}});
  CHECK(p.mu_pp == 0.55);
  CHECK(p.chi == f.base().chi);
  CHECK(refusal(*s, {{"mu_pp", 0.55}, {"effect.rate_dependence.exponent", 0.7}}).empty());
}

TEST_CASE("The ft4 simulator refuses bad effect names and values with InputError", "[unit]") {
  const auto s = ft4(R"({"kind": "ft4", "material": "P_5", "fidelity": "micro"})");
  CHECK_THAT(refusal(*s, {{"effect.static_charge.charge", 1.0}}),
             Catch::Contains("campaign parameter \"effect.static_charge.charge\"") &&
                 Catch::Contains("unknown effect \"static_charge\"") &&
                 Catch::Contains("rate_dependence"));
  CHECK_THAT(refusal(*s, {{"effect.wall_adhesion.stickiness", 1.0}}),
             Catch::Contains("effect wall_adhesion has no parameter \"stickiness\"") &&
                 Catch::Contains("pull_off_ratio"));
  CHECK_THAT(refusal(*s, {{"effect.wall_adhesion.pull_off_ratio", 9.0}}),
             Catch::Contains("pull_off_ratio = 9 is outside its range [0, 3]"));
  CHECK_THAT(refusal(*s, {{"effect.cross_material.cohesion_factor", 1.0}}),
             Catch::Contains("effect cross_material does not act on the FT4 test"));
  CHECK_THAT(refusal(*s, {{"effect.wall_adhesion", 1.0}}),
             Catch::Contains("effect.<effect>.<param>"));
  CHECK_THAT(refusal(*s, {{"effect.wall_adhesion.pull_off_ratio.x", 1.0}}),
             Catch::Contains("effect.<effect>.<param>"));
  CHECK_THAT(refusal(*s, {{"mu_pq", 0.5}}), Catch::Contains("campaign parameter \"mu_pq\"") &&
                                                Catch::Contains("unknown DEM parameter"));
  // Fixed effects: the JSON path of the offending entry.
  CHECK_THAT(construction_refusal(
                 R"({"kind": "ft4", "material": "P_5", "effects": {"static_charge": {}}})"),
             Catch::Contains("campaign.json: /simulator/effects/static_charge: unknown effect"));
  CHECK_THAT(
      construction_refusal(
          R"({"kind": "ft4", "material": "P_5", "effects": {"wall_adhesion": {"pull_off_ratio": 4}}})"),
      Catch::Contains("/simulator/effects/wall_adhesion/pull_off_ratio"));
  CHECK_THAT(construction_refusal(
                 R"({"kind": "ft4", "material": "P_5", "effects": {"cross_material": {}}})"),
             Catch::Contains("/simulator/effects/cross_material") &&
                 Catch::Contains("does not act on the FT4 test"));
  CHECK_THAT(construction_refusal(R"({"kind": "ft4", "material": "P_5", "stroke_mm": 90})"),
             Catch::Contains("/simulator/stroke_mm"));
  CHECK_THAT(construction_refusal(R"({"kind": "ft4", "material": "P_5", "stroke_mm": 79})"),
             Catch::Contains("lower than the stroke"));
}

TEST_CASE("rate_dependence through a campaign parameter is the identity at 100 mm/s",
          "[integration]") {
  // Its reference speed is the test's tip speed, so the set is unchanged (effects.hpp):
  // E_T and the bed must be the run without the effect, bit for bit.
  const auto s = ft4(R"({"kind": "ft4", "material": "P_32", "fidelity": "micro",
                        "tip_speed_mm_s": 100, "stroke_mm": 15})");
  const calibration::SimulationResult plain = s->run({{"mu_pp", 0.5}}, 3);
  const calibration::SimulationResult with =
      s->run({{"mu_pp", 0.5}, {"effect.rate_dependence.exponent", 0.8}}, 3);
  INFO(plain.reason << with.reason);
  REQUIRE(plain.status == calibration::SimulationResult::Status::done);
  REQUIRE(with.status == calibration::SimulationResult::Status::done);
  CHECK(plain.scalars.at("E_T") > 0.0);
  CHECK(with.scalars.at("E_T") == plain.scalars.at("E_T"));
  CHECK(with.scalars.at("bulk_density") == plain.scalars.at("bulk_density"));
  CHECK(with.curves.at("E_c") == plain.curves.at("E_c"));
}

TEST_CASE("calibrate's replicates reach the campaign and the default keeps its identity",
          "[unit]") {
  const MaterialFile m = load_material("P_32");
  const Ft4Measurements targets = ft4_targets(m.data);
  const calibration::SimulatorRegistry registry(
      {calibration::builtin_simulator_kinds(), simulator_kinds()});
  auto campaign_of = [&](int replicates) {
    CalibrateSettings s;
    s.fidelity = "micro";
    s.replicates = replicates;
    return calibration::parse_campaign(ft4_campaign_document(m, targets, s), "calibrate", registry);
  };
  const calibration::CampaignFile one = campaign_of(1), four = campaign_of(4);
  CHECK(one.options.replicates == 1);
  CHECK(four.options.replicates == 4);
  const calibration::Campaign c1 = calibration::make_campaign(one);
  const calibration::Campaign c4 = calibration::make_campaign(four);
  // Four seeds per point: four times the design's runs, and another campaign.
  CHECK(c4.initial_runs() == 4 * c1.initial_runs());
  CHECK(c4.name() != c1.name());
  // The document without replicates (every campaign stored before the option) is the same
  // campaign as replicates 1.
  nlohmann::json legacy = ft4_campaign_document(m, targets, CalibrateSettings{.fidelity = "micro"});
  legacy.erase("replicates");
  CHECK(calibration::make_campaign(calibration::parse_campaign(legacy, "old", registry)).name() ==
        c1.name());
}
