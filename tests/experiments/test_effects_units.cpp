// The effect library (experiments/effects.hpp, docs/effects.md) without simulation: the
// registration table, reading and validation with JSON paths, and that each effect edits exactly
// the options and parameters it documents and nothing else.
#include <algorithm>
#include <catch2/catch.hpp>
#include <set>
#include <string>

#include "demcal/experiments/effects.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/json_input.hpp"

using namespace demcal;
using namespace demcal::experiments;

namespace {

/// JSON paths whose values differ between a and b (leaves only).
void diff(const nlohmann::json& a, const nlohmann::json& b, const std::string& path,
          std::set<std::string>& out) {
  if (a.is_object() && b.is_object()) {
    std::set<std::string> keys;
    for (const auto& i : a.items())
      keys.insert(i.key());
    for (const auto& i : b.items())
      keys.insert(i.key());
    for (const std::string& k : keys)
      diff(a.contains(k) ? a[k] : nlohmann::json(), b.contains(k) ? b[k] : nlohmann::json(),
           path + "/" + k, out);
    return;
  }
  if (a.is_array() && b.is_array() && a.size() == b.size()) {
    for (std::size_t i = 0; i < a.size(); ++i)
      diff(a[i], b[i], path + "/" + std::to_string(i), out);
    return;
  }
  if (a != b) out.insert(path);
}

nlohmann::json ft4_state(const Ft4Options& o, const Ft4Parameters& p) {
  Ft4Options c = o;
  c.effects.clear();
  return {
      {"options", configuration(c)},
      {"steel_adhesion", {o.steel_adhesion.surface_energy_ratio, o.steel_adhesion.pull_off_ratio}},
      {"radius", {o.radius_scale, o.radius_spread}},
      {"params", to_json(p)}};
}

nlohmann::json mixer_state(const MixerOptions& o, const Ft4Parameters& a, const Ft4Parameters& b) {
  MixerOptions c = o;
  c.effects.clear();
  return {
      {"options", configuration(c)},
      {"steel_adhesion", {o.steel_adhesion.surface_energy_ratio, o.steel_adhesion.pull_off_ratio}},
      {"cross", {o.cross_cohesion_factor, o.cross_friction_factor}},
      {"radius", {o.radius_scale, o.radius_spread}},
      {"a", to_json(a)},
      {"b", to_json(b)}};
}

struct Changes {
  std::set<std::string> ft4, mixer;
};

Changes changes_of(const std::string& effect) {
  const Ft4Parameters pa = load_material("P_32").defaults, pb = load_material("B_30").defaults;
  Changes c;
  {
    Ft4Options o;
    o.tip_speed = 0.04;
    Ft4Parameters p = pa;
    const nlohmann::json before = ft4_state(o, p);
    apply_effects({{effect, {}}}, o, p);
    diff(before, ft4_state(o, p), "", c.ft4);
  }
  {
    MixerOptions o;
    Ft4Parameters a = pa, b = pb;
    const nlohmann::json before = mixer_state(o, a, b);
    apply_effects({{effect, {}}}, o, a, b);
    diff(before, mixer_state(o, a, b), "", c.mixer);
  }
  return c;
}

std::set<std::string> both(const std::string& suffix) {
  return {"/a/parameters/" + suffix, "/b/parameters/" + suffix};
}

} // namespace

TEST_CASE("The effect library lists every effect of the issue once with its role") {
  const std::vector<std::string> candidates = effect_names(EffectRole::candidate);
  const std::vector<std::string> truth_only = effect_names(EffectRole::truth_only);
  CHECK(std::set<std::string>(candidates.begin(), candidates.end()) ==
        std::set<std::string>{"wall_adhesion", "mixer_wall_friction", "cross_material",
                              "particle_size", "rate_dependence", "chroma_nonlinearity",
                              "sampling_depth"});
  CHECK(std::set<std::string>(truth_only.begin(), truth_only.end()) ==
        std::set<std::string>{"paddle_angle_error", "shaft_speed_error", "blade_twist_error"});
  for (const EffectDefinition& d : effect_library()) {
    INFO(d.name);
    CHECK(!d.represents.empty());
    CHECK((d.ft4 || d.mixer));
    for (const EffectParameter& p : d.params) {
      CHECK(p.lo <= p.default_value);
      CHECK(p.default_value <= p.hi);
      CHECK(!p.unit.empty());
    }
    // What the diagnosis refits with the effect: factors of the calibrated set, and none for an
    // effect on the measurement alone (it cannot have been compensated by the particles).
    const std::vector<std::string>& factors = ft4_factor_names();
    for (const std::string& f : d.interacts_with)
      CHECK(std::find(factors.begin(), factors.end(), f) != factors.end());
    if (d.measurement_only) CHECK(d.interacts_with.empty());
  }
  CHECK(find_effect("rate_dependence").interacts_with == std::vector<std::string>{"mu_pp"});
  CHECK(find_effect("chroma_nonlinearity").measurement_only);
  CHECK(find_effect("sampling_depth").measurement_only);
  CHECK_FALSE(find_effect("wall_adhesion").measurement_only);
  CHECK(effect_table_markdown().find("| `rate_dependence` | candidate | yes | yes | no |") !=
        std::string::npos);
}

TEST_CASE("Effect files are read with defaults and rejected with the JSON path and range") {
  const nlohmann::json good =
      nlohmann::json::parse(R"({"sampling_depth": {}, "wall_adhesion": {"pull_off_ratio": 2}})");
  const EffectSet set = parse_effects(JsonNode(good, "t.json", "/effects"));
  // Registration order, defaults filled in.
  REQUIRE(set.size() == 2);
  CHECK(set[0].name == "wall_adhesion");
  CHECK(set[0].params.at("pull_off_ratio") == 2.0);
  CHECK(set[0].params.at("surface_energy_ratio") == 1.0);
  CHECK(set[1].params.at("depth_mm") == 40.0);
  CHECK(to_json(set) == nlohmann::json::parse(
                            R"({"wall_adhesion": {"pull_off_ratio": 2, "surface_energy_ratio": 1},
                                "sampling_depth": {"depth_mm": 40}})"));

  auto message = [](const char* text) {
    const nlohmann::json j = nlohmann::json::parse(text);
    try {
      parse_effects(JsonNode(j, "t.json", "/effects"));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string unknown = message(R"({"wall_stickiness": {}})");
  CHECK(unknown.find("t.json") != std::string::npos);
  CHECK(unknown.find("/effects/wall_stickiness") != std::string::npos);
  CHECK(unknown.find("known effects: paddle_angle_error") != std::string::npos);
  const std::string param = message(R"({"rate_dependence": {"beta": 0.2}})");
  CHECK(param.find("/effects/rate_dependence/beta") != std::string::npos);
  CHECK(param.find("exponent, friction_log_slope, reference_speed_mm_s") != std::string::npos);
  const std::string range = message(R"({"particle_size": {"coarse_graining_ratio": 3}})");
  CHECK(range.find("/effects/particle_size/coarse_graining_ratio") != std::string::npos);
  CHECK(range.find("[1, 1.6]") != std::string::npos);
  CHECK_THROWS_AS(validate(EffectSet{{"shaft_speed_error", {}}, {"shaft_speed_error", {}}}, "x"),
                  InputError);
  CHECK_THROWS_WITH(validate(EffectSet{{"cross_material", {{"cohesion_factor", -1.0}}}}, "x"),
                    Catch::Contains("outside its range [0, 4]"));
}

TEST_CASE("Each effect edits what it documents and nothing else") {
  SECTION("wall_adhesion") {
    const Changes c = changes_of("wall_adhesion");
    CHECK(c.ft4 == std::set<std::string>{"/steel_adhesion/0", "/steel_adhesion/1",
                                         "/options/steel_adhesion"});
    CHECK(c.mixer == std::set<std::string>{"/steel_adhesion/0", "/steel_adhesion/1",
                                           "/options/steel_adhesion"});
  }
  SECTION("mixer_wall_friction") {
    const Changes c = changes_of("mixer_wall_friction");
    CHECK(c.ft4.empty());
    CHECK(c.mixer == both("psi"));
  }
  SECTION("cross_material") {
    const Changes c = changes_of("cross_material");
    CHECK(c.ft4.empty());
    CHECK(c.mixer == std::set<std::string>{"/cross/0", "/options/cross_factors"});
  }
  SECTION("particle_size") {
    const Changes c = changes_of("particle_size");
    CHECK(c.ft4 == std::set<std::string>{"/radius/0", "/options/preset/particle_radius"});
    CHECK(c.mixer == std::set<std::string>{"/radius/0", "/options/preset/particle_radius"});
  }
  SECTION("rate_dependence") {
    const Changes c = changes_of("rate_dependence");
    // Cohesion only (friction_log_slope defaults to 0).
    CHECK(c.ft4 ==
          std::set<std::string>{"/params/parameters/f0", "/params/parameters/surface_energy"});
    std::set<std::string> m = both("f0");
    m.merge(both("surface_energy"));
    CHECK(c.mixer == m);
  }
  SECTION("chroma_nonlinearity") {
    const Changes c = changes_of("chroma_nonlinearity");
    CHECK(c.ft4.empty());
    CHECK(c.mixer == std::set<std::string>{"/options/colour_mixing", "/options/colour_exponent"});
  }
  SECTION("sampling_depth") {
    const Changes c = changes_of("sampling_depth");
    CHECK(c.ft4.empty());
    CHECK(c.mixer == std::set<std::string>{"/options/scoop/depth_mm"});
  }
  SECTION("paddle_angle_error") {
    const Changes c = changes_of("paddle_angle_error");
    CHECK(c.ft4.empty());
    REQUIRE(c.mixer.size() == 6); // one angle per paddle
    for (const std::string& path : c.mixer) {
      CHECK(path.rfind("/options/geometry/paddles/", 0) == 0);
      CHECK(path.find("angle") != std::string::npos);
    }
  }
  SECTION("shaft_speed_error") {
    const Changes c = changes_of("shaft_speed_error");
    CHECK(c.ft4.empty());
    CHECK(c.mixer == std::set<std::string>{"/options/rpm"});
  }
  SECTION("blade_twist_error") {
    const Changes c = changes_of("blade_twist_error");
    CHECK(!c.ft4.empty());
    for (const std::string& path : c.ft4)
      CHECK(path.rfind("/options/blade/geometry/twist/", 0) == 0);
    CHECK(c.ft4.size() == 6); // the angle of each of the six table nodes
    CHECK(c.mixer.empty());
  }
}

TEST_CASE("rate_dependence leaves a parameter set unchanged at its reference speed") {
  const Ft4Parameters p0 = load_material("P_5").defaults;
  Ft4Options o;
  o.tip_speed = 0.1;
  Ft4Parameters p = p0;
  apply_effects({{"rate_dependence", {{"exponent", 0.7}, {"friction_log_slope", 0.2}}}}, o, p);
  CHECK(to_json(p) == to_json(p0));
  o.tip_speed = 0.01;
  apply_effects({{"rate_dependence", {{"exponent", 0.5}, {"friction_log_slope", 0.1}}}}, o, p);
  CHECK(p.f0 == Approx(p0.f0 * std::sqrt(10.0)).epsilon(1e-12));
  CHECK(p.surface_energy == Approx(p0.surface_energy * std::sqrt(10.0)).epsilon(1e-12));
  CHECK(p.mu_pp == Approx(p0.mu_pp * (1.0 + 0.1 * std::log(10.0))).epsilon(1e-12));
  // One bed carries one speed: a sequence of several is refused before anything runs.
  o.sequence = {0.1, 0.01};
  Ft4Parameters q = p0;
  CHECK_THROWS_WITH(apply_effects({{"rate_dependence", {}}}, o, q),
                    Catch::Contains("one tip speed per bed"));
}
