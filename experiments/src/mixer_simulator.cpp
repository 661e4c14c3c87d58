#include "demcal/experiments/mixer_simulator.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>

#include "demcal/experiments/effects.hpp"
#include "demcal/experiments/ft4_simulator.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::experiments {

namespace {

/// Derived quantities a campaign may define (chi mu_pp and psi mu_pp, bare or per powder); the
/// sets form them from chi, psi and mu_pp, so they are not inputs.
bool derived_name(const std::string& parameter) {
  return parameter == "mu_pg" || parameter == "mu_pb";
}

/// A stop's label in response names: "60" for 60 s, "0.5" for 0.5 s.
std::string stop_label(double t) {
  return fmt_g(t, 6);
}

/// "@<t>s", the stop part of a response name (appended piecewise: GCC 12 warns falsely on
/// `"x" + std::string + "y"` chains).
std::string at_stop(double t) {
  std::string s = "@";
  s += stop_label(t);
  s += "s";
  return s;
}

/// "<what>@<t>s/p<k>": a scoop's response at a stop.
std::string point_response(const char* what, const std::string& at, std::size_t point) {
  std::string s = what;
  s += at;
  s += "/p";
  s += std::to_string(point);
  return s;
}

/// Comma-separated (appended piecewise: GCC 12 warns falsely on `"" + std::string` chains).
void append_item(std::string& list, const std::string& item) {
  if (!list.empty()) list += ", ";
  list += item;
}

std::string powder_list(const MixingExperiment& x) {
  std::string s;
  for (const MixingPowder& p : x.powders)
    append_item(s, p.material);
  return s;
}

/// What run_mixer checks before simulating, with the effects applied and the sets rescaled to
/// the mixer's particles as it does.
void check_run(const MixingRun& run) {
  MixerOptions o = run.options;
  MixerPowder a = run.a, b = run.b;
  experiments::validate(o.effects, "mixer options");
  apply_effects(o.effects, o, a.parameters, b.parameters);
  o.effects.clear();
  const MixerPreset pre = effective_mixer_preset(o);
  a.parameters = rescaled_to_mixer(a.parameters, pre, nullptr);
  b.parameters = rescaled_to_mixer(b.parameters, pre, nullptr);
  experiments::validate(o, a, b);
}

} // namespace

MixerSimulator::MixerSimulator(MixingExperiment experiment,
                               std::map<std::string, Ft4Parameters> bases, std::string preset,
                               std::vector<double> stops, EffectSet effects, CrossRule cross_rule,
                               int threads)
    : experiment_(std::move(experiment)), stops_(std::move(stops)) {
  mixer_preset(preset);
  const Ft4Preset& scale = ft4_preset(preset);
  if (experiment_.powders.size() != 2)
    throw InputError("mixing experiment " + experiment_.name + " must have two powders");
  for (const MixingPowder& p : experiment_.powders) {
    const auto it = bases.find(p.material);
    if (it == bases.end())
      throw InputError("no parameter set for the powder " + p.material +
                       " of the mixing experiment " + experiment_.name);
    bases_[p.material] = rescaled(it->second, scale, nullptr);
  }
  for (const auto& [material, set] : bases) {
    (void)set;
    if (!bases_.count(material))
      throw InputError("parameter set for " + material + ", which is not a powder of the mixing " +
                       "experiment " + experiment_.name +
                       " (its powders: " + powder_list(experiment_) + ")");
  }
  if (stops_.empty()) throw InputError("the mixer simulator needs at least one stop");
  for (std::size_t k = 0; k < stops_.size(); ++k) {
    if (!(stops_[k] >= 0.0 && stops_[k] <= 3600.0))
      throw InputError("stop " + std::to_string(k + 1) + " at " + fmt_g(stops_[k], 6) +
                       " s is outside [0, 3600] s");
    if (k > 0 && !(stops_[k] > stops_[k - 1]))
      throw InputError("stop times must be strictly increasing (stop " + std::to_string(k + 1) +
                       " at " + fmt_g(stops_[k], 6) + " s)");
  }
  // Without a positive stop the mixer would turn for its preset's default schedule instead.
  if (!(stops_.back() > 0.0))
    throw InputError("at least one stop must be after 0 s (the agitator turns until the last)");
  for (const EffectSpec& s : effects)
    if (!effect_acts_on(s.name, EffectTarget::mixer))
      throw InputError("effect " + s.name + " does not act on the mixer (docs/effects.md)");
  run_ = mixing_run(experiment_, bases_, preset, stops_);
  run_.options.effects = canonical(effects);
  run_.options.cross_rule = cross_rule;
  run_.options.threads = threads;
  points_ = run_.options.sampling_points.empty()
                ? default_sampling_points(run_.options.geometry.vessel_length).size()
                : run_.options.sampling_points.size();
  check_run(run_);
}

std::unique_ptr<calibration::Simulator> MixerSimulator::from_json(const JsonNode& node) {
  node.allow_keys({"kind", "experiment", "fidelity", "stops_s", "materials", "effects",
                   "cross_rule", "threads"});
  const std::string preset = node.string("fidelity", "quick");
  try {
    mixer_preset(preset);
    ft4_preset(preset);
  } catch (const InputError& e) {
    node.child("fidelity").fail(e.what());
  }
  MixingExperiment x;
  try {
    x = find_mixing_experiment(node.string("experiment"), /*require_stops=*/false);
  } catch (const InputError& e) {
    node.child("experiment").fail(e.what());
  }
  std::vector<double> stops;
  if (node.has("stops_s")) {
    double last = -1.0;
    for (const JsonNode& v : node.array("stops_s", 1)) {
      const double s = v.as_number(Range::closed(0.0, 3600.0));
      if (!(s > last)) v.fail("stop times must be strictly increasing");
      last = s;
      stops.push_back(s);
    }
    if (!(last > 0.0))
      node.child("stops_s").fail("at least one stop must be after 0 s (the agitator turns until "
                                 "the last)");
  } else {
    for (const MixingStop& s : x.stops)
      stops.push_back(s.time_s);
    if (stops.empty() || !(stops.back() > 0.0))
      node.fail("the experiment " + x.name + " has no stop after 0 s: give \"stops_s\"");
  }
  std::map<std::string, Ft4Parameters> bases;
  if (node.has("materials")) {
    const JsonNode materials = node.child("materials");
    materials.require_object();
    for (const auto& item : materials.raw().items()) {
      const JsonNode m = materials.child(item.key());
      const bool known =
          std::any_of(x.powders.begin(), x.powders.end(),
                      [&](const MixingPowder& p) { return p.material == item.key(); });
      if (!known)
        m.fail("not a powder of the mixing experiment " + x.name +
               " (its powders: " + powder_list(x) + ")");
      m.require_object();
      m.allow_keys({"params"});
      if (!m.has("params")) continue;
      try {
        // A parameter file, or its content inline (ft4_simulator.cpp).
        Ft4Parameters p = m.child("params").raw().is_object()
                              ? parameters_from_json(m.child("params"))
                              : load_parameters(m.string("params"));
        p.material = item.key();
        bases[item.key()] = std::move(p);
      } catch (const InputError& e) {
        m.child("params").fail(e.what());
      }
    }
  }
  for (const MixingPowder& p : x.powders)
    if (!bases.count(p.material)) {
      try {
        bases[p.material] = load_material(p.material).defaults;
      } catch (const InputError& e) {
        node.child("experiment").fail(e.what());
      }
    }
  EffectSet effects;
  if (node.has("effects")) {
    const JsonNode e = node.child("effects");
    effects = parse_effects(e);
    for (const EffectSpec& s : effects)
      if (!effect_acts_on(s.name, EffectTarget::mixer))
        e.child(s.name).fail("effect " + s.name + " does not act on the mixer (docs/effects.md)");
  }
  CrossRule rule = CrossRule::average;
  try {
    rule = parse_cross_rule(node.string("cross_rule", "average"));
  } catch (const InputError& e) {
    node.child("cross_rule").fail(e.what());
  }
  const int threads = static_cast<int>(node.integer("threads", 0, 1024, 1));
  try {
    return std::make_unique<MixerSimulator>(std::move(x), std::move(bases), preset,
                                            std::move(stops), std::move(effects), rule, threads);
  } catch (const InputError& e) {
    node.fail(e.what());
  }
}

nlohmann::json MixerSimulator::configuration() const {
  // The mixer's own configuration: preset, geometry, rpm, schedule, cross rule, sampling and
  // the fixed effects (only when there are some); never the threads.
  nlohmann::json c = experiments::configuration(run_.options);
  nlohmann::json powders = nlohmann::json::array();
  for (const MixerPowder* p : {&run_.a, &run_.b})
    powders.push_back({{"name", p->name},
                       {"mass_kg", p->mass},
                       {"colour_lab", {p->colour.L, p->colour.a, p->colour.b}}});
  c["powders"] = powders;
  nlohmann::json described = {{"name", experiment_.name}};
  nlohmann::json sides = nlohmann::json::array();
  for (const MixingPowder& p : experiment_.powders)
    sides.push_back({{"material", p.material}, {"mass_g", p.mass_g}, {"side", p.side}});
  described["powders"] = sides;
  nlohmann::json points = nlohmann::json::array();
  for (const SamplingPoint& p : experiment_.sampling_points)
    points.push_back(p.position_mm);
  described["sampling_points_mm"] = points;
  if (experiment_.sampling_depth_mm)
    described["sampling_depth_mm"] = experiment_.sampling_depth_mm->value;
  c["mixing_experiment"] = described;
  c["reported_stops_s"] = stops_;
  nlohmann::json sets = nlohmann::json::object();
  for (const auto& [material, p] : bases_)
    sets[material] = to_json(p)["parameters"];
  c["base_parameters"] = sets;
  return c;
}

std::vector<std::string> MixerSimulator::responses() const {
  std::vector<std::string> r = {"fill_level"};
  for (double t : stops_) {
    const std::string at = at_stop(t);
    r.push_back("rsd_chroma" + at);
    r.push_back("rsd_whole" + at);
    r.push_back("rsd_central" + at);
    for (std::size_t k = 1; k <= points_; ++k)
      r.push_back(point_response("chroma", at, k));
    for (std::size_t k = 1; k <= points_; ++k)
      r.push_back(point_response("concentration", at, k));
  }
  return r;
}

MixingRun MixerSimulator::run_for(const calibration::Parameters& parameters,
                                  std::int64_t seed) const {
  MixingRun run = run_;
  run.options.effects =
      effects_with_parameters(run_.options.effects, parameters, EffectTarget::mixer);
  run.options.seed = static_cast<std::uint64_t>(seed);
  for (const auto& [name, value] : parameters) {
    if (is_effect_parameter(name) || derived_name(name)) continue;
    const std::string where = "campaign parameter \"" + name + "\"";
    const std::size_t dot = name.find('.');
    if (dot == std::string::npos)
      throw InputError(where +
                       ": the mixer's parameters are named <material>.<parameter> "
                       "(e.g. " +
                       run_.a.name + ".mu_pp) or effect.<effect>.<param>");
    const std::string material = name.substr(0, dot);
    const std::string parameter = name.substr(dot + 1);
    if (derived_name(parameter)) continue;
    MixerPowder* targets[] = {&run.a, &run.b};
    bool found = false;
    for (MixerPowder* p : targets)
      if (p->name == material) {
        found = true;
        try {
          set_parameter(p->parameters, parameter, value);
        } catch (const InputError& e) {
          throw InputError(where + ": " + e.what());
        }
      }
    if (!found)
      throw InputError(where + ": " + material + " is not a powder of the mixing experiment " +
                       experiment_.name + " (its powders: " + powder_list(experiment_) + ")");
  }
  return run;
}

void MixerSimulator::validate(const calibration::Parameters& parameters) const {
  check_run(run_for(parameters, 1));
}

calibration::SimulationResult MixerSimulator::run(const calibration::Parameters& parameters,
                                                  std::int64_t seed) const {
  const auto t0 = std::chrono::steady_clock::now();
  const MixingRun m = run_for(parameters, seed);
  const MixerResult r = run_mixer(m.options, m.a, m.b);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!r.ok) return calibration::SimulationResult::failure(r.reason, wall);
  calibration::SimulationResult out;
  out.wall_time_s = wall;
  out.scalars["fill_level"] = r.fill_level_percent;
  calibration::Curve rsd;
  for (double t : stops_) {
    // run_mixer samples after the fill (t = 0) and at every stop of the options.
    const auto s = std::find_if(r.stops.begin(), r.stops.end(),
                                [&](const MixerStop& x) { return std::abs(x.t_s - t) < 1e-9; });
    if (s == r.stops.end())
      throw InvariantError("mixer simulator: the run has no stop at " + stop_label(t) + " s");
    if (s->samples.size() != points_)
      throw InvariantError("mixer simulator: " + std::to_string(s->samples.size()) +
                           " scoop samples at " + stop_label(t) + " s, expected " +
                           std::to_string(points_));
    const std::string at = at_stop(t);
    for (std::size_t k = 0; k < points_; ++k) {
      const ScoopSample& sc = s->samples[k];
      // An empty scoop has no colour: the colorimeter would have nothing to read there.
      if (sc.count == 0 || !std::isfinite(sc.concentration))
        return calibration::SimulationResult::failure(
            "the scoop at sampling point " + std::to_string(k + 1) +
                " (x = " + fmt_g((sc.x + 0.5 * m.options.geometry.vessel_length) * 1e3, 6) +
                " mm from the end wall) is empty at " + stop_label(t) +
                " s: no chroma or concentration to report",
            wall);
      out.scalars[point_response("chroma", at, k + 1)] = sc.chroma;
      out.scalars[point_response("concentration", at, k + 1)] = sc.concentration;
      calibration::Curve count, count_a;
      for (int b = 0; b < kScoopProfileBins; ++b) {
        const double depth_mm = kScoopProfileBinMm * (b + 1);
        count.emplace_back(depth_mm, static_cast<double>(sc.profile_count[b]));
        count_a.emplace_back(depth_mm, static_cast<double>(sc.profile_count_a[b]));
      }
      out.curves[point_response("scoop_count", at, k + 1)] = std::move(count);
      out.curves[point_response("scoop_count_a", at, k + 1)] = std::move(count_a);
    }
    out.scalars["rsd_chroma" + at] = s->rsd_chroma;
    out.scalars["rsd_whole" + at] = s->whole.rsd;
    out.scalars["rsd_central" + at] = s->central.rsd;
    rsd.emplace_back(t, s->rsd_chroma);
  }
  for (const auto& [name, v] : out.scalars)
    if (!std::isfinite(v))
      return calibration::SimulationResult::failure(
          name + " is not finite (the lattice or the scoops hold too few particles to measure "
                 "it at this fidelity)",
          wall);
  out.curves["rsd_chroma"] = std::move(rsd);
  return out;
}

std::optional<calibration::SimulationResult>
MixerSimulator::remeasure(const calibration::Parameters& parameters,
                          const std::map<std::string, double>& scalars,
                          const std::map<std::string, calibration::Curve>& curves) const {
  // The measurement as run_mixer would apply it: the run's options with its effects in.
  MixingRun m = run_for(parameters, 1);
  apply_effects(m.options.effects, m.options, m.a.parameters, m.b.parameters);
  // The profile's depth equal to the scoop's, bit for bit, or none.
  int depth = 0;
  for (int b = 1; b <= kScoopProfileBins; ++b)
    if (scoop_profile_depth(b) == m.options.scoop.depth) depth = b;
  if (depth == 0) return std::nullopt;
  const ColourModel colours{m.a.colour, m.b.colour, m.options.colour_mixing,
                            m.options.colour_exponent};
  calibration::SimulationResult out;
  out.scalars = scalars;
  out.curves = curves;
  calibration::Curve rsd;
  for (double t : stops_) {
    const std::string at = at_stop(t);
    std::vector<ScoopSample> samples;
    for (std::size_t k = 0; k < points_; ++k) {
      const auto n = curves.find(point_response("scoop_count", at, k + 1));
      const auto n_a = curves.find(point_response("scoop_count_a", at, k + 1));
      if (n == curves.end() || n_a == curves.end() ||
          n->second.size() != static_cast<std::size_t>(kScoopProfileBins) ||
          n_a->second.size() != n->second.size())
        return std::nullopt;
      ScoopSample sc;
      sc.count = std::lround(n->second[depth - 1].second);
      sc.count_a = std::lround(n_a->second[depth - 1].second);
      measure_scoop(sc, colours);
      if (sc.count == 0)
        return calibration::SimulationResult::failure(
            "the scoop at sampling point " + std::to_string(k + 1) + " is empty at " +
            stop_label(t) + " s at a depth of " + fmt_g(m.options.scoop.depth * 1e3, 6) +
            " mm: no chroma or concentration to report");
      out.scalars[point_response("chroma", at, k + 1)] = sc.chroma;
      out.scalars[point_response("concentration", at, k + 1)] = sc.concentration;
      samples.push_back(sc);
    }
    const double r = chroma_rsd(samples);
    out.scalars["rsd_chroma" + at] = r;
    rsd.emplace_back(t, r);
  }
  out.curves["rsd_chroma"] = std::move(rsd);
  for (const auto& [name, v] : out.scalars)
    if (!std::isfinite(v))
      return calibration::SimulationResult::failure(name + " is not finite after re-measuring");
  return out;
}

} // namespace demcal::experiments
