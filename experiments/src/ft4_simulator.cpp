#include "demcal/experiments/ft4_simulator.hpp"

#include <algorithm>
#include <chrono>

#include "demcal/experiments/effects.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/experiments/mixer_simulator.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::experiments {

namespace {
// Derived quantities a campaign may define (particle-wall frictions chi mu_pp and psi mu_pp);
// the FT4 forms them itself from chi, psi and mu_pp, so they are not inputs.
bool derived_name(const std::string& n) {
  return n == "mu_pg" || n == "mu_pb";
}

constexpr const char* kEffectPrefix = "effect.";

/// What run_ft4 checks before simulating, with the effects applied as it applies them.
void check_run(Ft4Options o, Ft4Parameters p) {
  experiments::validate(o.effects, "FT4 options");
  apply_effects(o.effects, o, p);
  o.effects.clear();
  experiments::validate(o, rescaled(p, ft4_preset(o.preset), nullptr));
}

/// What the engine is given once the effects are applied: the options' configuration without
/// the effects, and the parameter set.
nlohmann::json applied_inputs(Ft4Options o, Ft4Parameters p) {
  apply_effects(o.effects, o, p);
  o.effects.clear();
  return {configuration(o), to_json(p)};
}

/// The fixed effects less those whose removal leaves the engine's inputs as they are, bit for
/// bit (rate_dependence at its reference speed, where both of its factors are exactly 1): such an
/// effect changes nothing in the run, so the run's identity leaves it out and the run is the
/// stored one without it (the diagnosis's effect search asks for many such runs).
EffectSet acting_effects(const Ft4Options& o, const Ft4Parameters& p) {
  const nlohmann::json all = applied_inputs(o, p);
  EffectSet kept = o.effects;
  for (std::size_t k = kept.size(); k-- > 0;) {
    Ft4Options without = o;
    without.effects = kept;
    without.effects.erase(without.effects.begin() + static_cast<std::ptrdiff_t>(k));
    if (applied_inputs(without, p) == all) kept = without.effects;
  }
  return kept;
}
} // namespace

const char* to_string(EffectTarget t) {
  return t == EffectTarget::ft4 ? "the FT4 test" : "the mixer";
}

bool effect_acts_on(const std::string& effect, EffectTarget target) {
  const EffectDefinition& d = find_effect(effect);
  return target == EffectTarget::ft4 ? static_cast<bool>(d.ft4) : static_cast<bool>(d.mixer);
}

bool is_effect_parameter(const std::string& name) {
  return name.rfind(kEffectPrefix, 0) == 0;
}

EffectSet effects_with_parameters(const EffectSet& fixed, const calibration::Parameters& parameters,
                                  EffectTarget target) {
  EffectSet set = fixed;
  for (const auto& [name, value] : parameters) {
    if (!is_effect_parameter(name)) continue;
    const std::string where = "campaign parameter \"" + name + "\"";
    const std::string rest = name.substr(std::char_traits<char>::length(kEffectPrefix));
    const std::size_t dot = rest.find('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == rest.size() ||
        rest.find('.', dot + 1) != std::string::npos)
      throw InputError(where + ": an effect parameter is named effect.<effect>.<param>, e.g. "
                               "effect.wall_adhesion.pull_off_ratio");
    const std::string effect = rest.substr(0, dot);
    const std::string param = rest.substr(dot + 1);
    const auto& library = effect_library();
    if (std::none_of(library.begin(), library.end(),
                     [&](const EffectDefinition& d) { return d.name == effect; })) {
      std::string known;
      for (const EffectDefinition& d : library) {
        if (!known.empty()) known += ", ";
        known += d.name;
      }
      throw InputError(where + ": unknown effect \"" + effect + "\" (known effects: " + known +
                       ")");
    }
    if (!effect_acts_on(effect, target))
      throw InputError(where + ": effect " + effect + " does not act on " + to_string(target) +
                       " (docs/effects.md)");
    // The parameter alone, so that an unknown name or a value out of range names it.
    effect_values(EffectSpec{effect, {{param, value}}}, where);
    const auto it =
        std::find_if(set.begin(), set.end(), [&](const EffectSpec& s) { return s.name == effect; });
    if (it == set.end())
      set.push_back({effect, {{param, value}}});
    else
      it->params[param] = value;
  }
  return canonical(set);
}

Ft4Simulator::Ft4Simulator(Ft4Options options, Ft4Parameters base) : options_(std::move(options)) {
  base_ = rescaled(base, ft4_preset(options_.preset), nullptr);
  for (const EffectSpec& s : options_.effects)
    if (!effect_acts_on(s.name, EffectTarget::ft4))
      throw InputError("effect " + s.name + " does not act on the FT4 test (docs/effects.md)");
  check_run(options_, base_);
}

std::unique_ptr<calibration::Simulator> Ft4Simulator::from_json(const JsonNode& node) {
  node.allow_keys({"kind", "material", "params", "fidelity", "tip_speed_mm_s", "stroke_mm",
                   "conditioning", "split", "fill", "effects", "threads", "seed_offset"});
  Ft4Options o;
  o.preset = node.string("fidelity", "quick");
  try {
    ft4_preset(o.preset);
  } catch (const InputError& e) {
    node.child("fidelity").fail(e.what());
  }
  o.tip_speed = node.number("tip_speed_mm_s", {0.0, 1000.0, true, false}, 100.0) * 1e-3;
  // Divided, not multiplied by 1e-3: 70 / 1000 is the default 0.07 to the last bit.
  if (node.has("stroke_mm")) o.stroke = node.number("stroke_mm", {0.0, 80.0, true, false}) / 1000.0;
  o.conditioning = node.boolean("conditioning", false);
  o.split = node.choice("split", {"delete", "sweep"}, "");
  o.fill_pairs = node.integer("fill", 1, 100'000'000, 0);
  o.threads = static_cast<int>(node.integer("threads", 0, 1024, 1));
  if (node.has("effects")) {
    const JsonNode effects = node.child("effects");
    o.effects = parse_effects(effects);
    for (const EffectSpec& s : o.effects)
      if (!effect_acts_on(s.name, EffectTarget::ft4))
        effects.child(s.name).fail("effect " + s.name +
                                   " does not act on the FT4 test (docs/effects.md)");
  }
  Ft4Parameters base;
  if (node.has("params")) {
    // A parameter file, or its content inline (what diagnose and synth send to MPI worker ranks,
    // so that a run's description needs no file of its own).
    base = node.child("params").raw().is_object() ? parameters_from_json(node.child("params"))
                                                  : load_parameters(node.string("params"));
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
  // The fixed effects that act on this run are in the options' configuration, and only when
  // there are some.
  Ft4Options o = options_;
  o.effects = acting_effects(options_, base_);
  nlohmann::json c = experiments::configuration(o);
  // The base set's fixed values change results; the campaign's factors override their entries.
  c["base_parameters"] = to_json(base_)["parameters"];
  return c;
}

Ft4Parameters Ft4Simulator::parameters_for(const calibration::Parameters& parameters) const {
  Ft4Parameters p = base_;
  for (const auto& [name, v] : parameters) {
    if (derived_name(name) || is_effect_parameter(name)) continue;
    try {
      set_parameter(p, name, v);
    } catch (const InputError& e) {
      throw InputError(std::string("campaign parameter \"") + name + "\": " + e.what() +
                       "; effect parameters are named effect.<effect>.<param>");
    }
  }
  return p;
}

EffectSet Ft4Simulator::effects_for(const calibration::Parameters& parameters) const {
  return effects_with_parameters(options_.effects, parameters, EffectTarget::ft4);
}

void Ft4Simulator::validate(const calibration::Parameters& parameters) const {
  Ft4Options o = options_;
  o.effects = effects_for(parameters);
  check_run(o, parameters_for(parameters));
}

calibration::SimulationResult Ft4Simulator::run(const calibration::Parameters& parameters,
                                                std::int64_t seed) const {
  const auto t0 = std::chrono::steady_clock::now();
  Ft4Options o = options_;
  o.seed = static_cast<std::uint64_t>(seed);
  o.effects = effects_for(parameters);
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
      {"mixer", "MLH12 paddle mixer from a described mixing experiment (docs/mixer.md)",
       &MixerSimulator::from_json},
  };
  return kinds;
}

} // namespace demcal::experiments
