#include "demcal/diagnosis/diagnose.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <limits>
#include <set>
#include <sstream>

#include "demcal/calibration/batch.hpp"
#include "demcal/calibration/compare.hpp"
#include "demcal/calibration/config.hpp"
#include "demcal/db/store.hpp"
#include "demcal/diagnosis/effect_search.hpp"
#include "demcal/diagnosis/holdout.hpp"
#include "demcal/diagnosis/identifiability.hpp"
#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/effects.hpp"
#include "demcal/experiments/ft4_calibration.hpp"
#include "demcal/experiments/ft4_simulator.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/experiments/mixer_observables.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"
#include "demcal/util/svg.hpp"

namespace demcal::diagnosis {

namespace fs = std::filesystem;
using experiments::Ft4Parameters;

namespace {

using Clock = std::chrono::steady_clock;

// Measurement uncertainties the datasets do not carry (docs/diagnosis.md, "Measurement
// uncertainty"): the FT4's repeatability when a speed has a single test and the dataset states
// no CV; the split-bed bulk density (one value per material in every dataset); the
// colorimeter's chroma (one reading per scoop); the fill level (read off a ruler).
constexpr double kDefaultFt4Cv = 0.03;
constexpr double kBulkDensityCv = 0.01;
constexpr double kChromaU = 0.5;
constexpr double kFillLevelU = 1.0; // % of the vessel volume

struct Ft4Condition {
  std::string material;
  double tip_speed = 100.0; // mm/s
};

/// What the dataset says, as observations with D and u_meas (S filled in later).
struct Measured {
  std::vector<Observation> obs;
  std::vector<Ft4Condition> ft4; // conditions to simulate
  std::vector<const experiments::MixingExperiment*> mixing;
};

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v)
    s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

double interpolate(const calibration::Curve& c, double x) {
  if (c.empty()) return std::nan("");
  if (x <= c.front().first) return c.front().second;
  for (std::size_t i = 1; i < c.size(); ++i)
    if (c[i].first >= x) {
      const double w =
          c[i].first > c[i - 1].first ? (x - c[i - 1].first) / (c[i].first - c[i - 1].first) : 1.0;
      return c[i - 1].second + w * (c[i].second - c[i - 1].second);
    }
  return c.back().second;
}

std::string speed_text(double v) {
  return fmt_g(v, 6);
}

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const std::string& x : v) {
    if (!out.empty()) out += ", ";
    out += x;
  }
  return out;
}

/// Part 2's candidates: --candidates as given (none: "none"), else every candidate effect of the
/// library that acts on an experiment the data hold.
/// --effects FILE: the effects the model carries, {effect: {param: value}} (docs/effects.md,
/// "In files"); InputError naming the file, the JSON path and the allowed names or range.
experiments::EffectSet model_effects(const DiagnoseOptions& o) {
  if (o.effects_file.empty()) return {};
  return experiments::parse_effects(JsonNode(JsonNode::load_file(o.effects_file), o.effects_file));
}

bool in_set(const experiments::EffectSet& set, const std::string& name) {
  return std::any_of(set.begin(), set.end(),
                     [&](const experiments::EffectSpec& s) { return s.name == name; });
}

/// Part 2's candidates: --candidates, else every candidate effect of the library acting on an
/// experiment of the data; never one the model already carries.
std::vector<std::string> candidate_effects(const DiagnoseOptions& o,
                                           const experiments::EffectSet& model, bool ft4,
                                           bool mixing) {
  if (o.candidates) return *o.candidates;
  std::vector<std::string> out;
  for (const std::string& name : experiments::effect_names(experiments::EffectRole::candidate))
    if (!in_set(model, name) &&
        ((ft4 && experiments::effect_acts_on(name, experiments::EffectTarget::ft4)) ||
         (mixing && experiments::effect_acts_on(name, experiments::EffectTarget::mixer))))
      out.push_back(name);
  return out;
}

Measured measured_observations(const experiments::Dataset& d,
                               const std::vector<std::string>& materials, double segment_mm) {
  Measured m;
  for (const std::string& name : materials) {
    const experiments::MaterialData& md = d.material(name);
    std::map<double, std::vector<const experiments::Ft4BfeResult*>> by_speed;
    for (const experiments::Ft4BfeResult& t : md.measurements.ft4_bfe)
      by_speed[t.tip_speed_mm_s].push_back(&t);
    // The FT4's repeatability: the repeats at the calibration speed, else a stated CV.
    double cv = kDefaultFt4Cv;
    // Its degrees of freedom (Eq. 3c): n - 1 from n repeats; a stated CV is known.
    double cv_dof = std::numeric_limits<double>::infinity();
    if (auto it = by_speed.find(100.0); it != by_speed.end()) {
      std::vector<double> e;
      for (const auto* t : it->second)
        e.push_back(t->E_T_mJ);
      if (e.size() >= 2) {
        cv = replica_sd(e) / mean(e);
        cv_dof = static_cast<double>(e.size() - 1);
      } else if (it->second.front()->cv_percent) {
        cv = *it->second.front()->cv_percent / 100.0;
      }
    }
    for (const auto& [v, tests] : by_speed) {
      const std::string block = "ft4/" + name + "@" + speed_text(v);
      std::vector<double> e;
      for (const auto* t : tests)
        e.push_back(t->E_T_mJ);
      Observation o;
      o.id = ft4_energy_id(name, v);
      o.measured = mean(e);
      o.u_meas = e.size() >= 2 ? measurement_u(e) : cv * std::abs(o.measured);
      o.dof_meas = e.size() >= 2 ? static_cast<double>(e.size() - 1) : cv_dof;
      o.block = block;
      m.obs.push_back(o);
      // E_f per depth segment from the mean E_c(z) of the repeats that have a curve.
      std::vector<const experiments::Ft4BfeResult*> curves;
      for (const auto* t : tests)
        if (t->Ec_curve.size() >= 2) curves.push_back(t);
      if (!curves.empty()) {
        double depth = 1e300;
        for (const auto* t : curves)
          depth = std::min(depth, t->Ec_curve.back().first);
        for (double z0 = 0.0; z0 + segment_mm <= depth + 1e-9; z0 += segment_mm) {
          std::vector<double> ef;
          for (const auto* t : curves) {
            const calibration::Curve c(t->Ec_curve.begin(), t->Ec_curve.end());
            ef.push_back(interpolate(c, z0 + segment_mm) - (z0 > 0.0 ? interpolate(c, z0) : 0.0));
          }
          Observation s;
          s.id = ft4_segment_id(name, v, z0, z0 + segment_mm);
          s.measured = mean(ef);
          s.u_meas = cv * std::abs(s.measured) / std::sqrt(static_cast<double>(ef.size()));
          s.dof_meas = cv_dof;
          s.block = block;
          m.obs.push_back(s);
        }
      }
      m.ft4.push_back({name, v});
    }
    if (md.measurements.bulk_density_kg_m3) {
      Observation o;
      o.id = bulk_density_id(name);
      o.measured = md.measurements.bulk_density_kg_m3->value;
      o.u_meas = kBulkDensityCv * o.measured;
      o.block = "ft4/" + name + "@100";
      m.obs.push_back(o);
    }
  }
  for (const experiments::MixingExperiment& x : d.mixing) {
    const bool ours = std::all_of(x.powders.begin(), x.powders.end(), [&](const auto& p) {
      return std::find(materials.begin(), materials.end(), p.material) != materials.end();
    });
    if (!ours) continue;
    m.mixing.push_back(&x);
    const std::string block = "mix/" + x.name;
    for (const experiments::MixingStop& s : x.stops) {
      std::vector<double> chroma;
      for (const experiments::LabReading& r : s.readings) {
        Observation o;
        o.id = chroma_id(x.name, s.time_s, r.point);
        o.measured = std::hypot(r.a, r.b); // seed Eq. 20
        o.u_meas = kChromaU;
        o.block = block;
        m.obs.push_back(o);
        chroma.push_back(o.measured);
      }
      Observation o;
      o.id = rsd_id(x.name, s.time_s);
      o.measured = experiments::rsd_population(chroma); // seed Eq. 21
      // Standard error of a coefficient of variation of n normal readings, CV / sqrt(2 (n - 1)),
      // plus the colorimeter noise carried through the mean.
      const double n = static_cast<double>(chroma.size());
      o.u_meas = std::hypot(o.measured / std::sqrt(2.0 * (n - 1.0)), kChromaU / mean(chroma));
      o.block = block;
      if (std::isfinite(o.measured)) m.obs.push_back(o);
    }
    Observation f;
    f.id = fill_level_id(x.name);
    f.measured = x.fill_level_percent.value;
    f.u_meas = kFillLevelU;
    f.block = block;
    m.obs.push_back(f);
  }
  return m;
}

std::vector<std::string> dataset_materials(const experiments::Dataset& d,
                                           const DiagnoseOptions& o) {
  if (!o.materials.empty()) {
    for (const std::string& name : o.materials)
      d.material(name); // InputError when the dataset lacks it
    return o.materials;
  }
  std::vector<std::string> out;
  for (const experiments::MaterialData& m : d.materials)
    if (!m.measurements.ft4_bfe.empty()) out.push_back(m.name);
  if (out.empty()) throw InputError(o.data + ": the dataset has no FT4 measurements to diagnose");
  return out;
}

/// A calibrated set and where it comes from.
struct Calibrated {
  Ft4Parameters parameters;
  std::string source;
  std::optional<db::CampaignId> campaign;
  /// Calibration ranges of the factors (the material file's; empty for a material without one).
  std::map<std::string, std::pair<double, double>> ranges;
};

/// Adds the base-factor shifts of an effect's point (keys kBasePrefix + factor) to `shifts` and
/// returns the effect's own parameters.
std::map<std::string, double> split_base_shifts(const std::map<std::string, double>& params,
                                                std::map<std::string, double>& shifts) {
  const std::string prefix = kBasePrefix;
  std::map<std::string, double> own;
  for (const auto& [key, value] : params)
    if (key.rfind(prefix, 0) == 0)
      shifts[key.substr(prefix.size())] += value;
    else
      own[key] = value;
  return own;
}

/// Half-width of a base parameter's refit box as a fraction of its calibration range (a quarter:
/// the calibrated value is trusted to that much, the effect may move it no further).
constexpr double kBaseShiftFraction = 0.25;

/// The set with part 2's base-parameter shifts applied: factor f moves by t times a quarter of
/// its calibration range [lo, hi] (t the coded shift of effect_search.hpp in [-1, 1]; without a
/// range, a quarter of the calibrated value), clipped to the range and to the physical one.
Ft4Parameters shifted(const Calibrated& c, const std::map<std::string, double>& shifts) {
  Ft4Parameters p = c.parameters;
  for (const auto& [factor, t] : shifts) {
    const double v = experiments::get_parameter(p, factor);
    double lo = -std::numeric_limits<double>::infinity(), hi = -lo, width = std::abs(v);
    if (const auto it = c.ranges.find(factor); it != c.ranges.end()) {
      lo = it->second.first;
      hi = it->second.second;
      width = hi - lo;
    }
    double value = std::clamp(v + t * kBaseShiftFraction * width, lo, hi);
    // The ratios chi and psi are at most 1 (NOTES.md section 3); friction is positive.
    if (factor == "chi" || factor == "psi") value = std::min(value, 1.0);
    experiments::set_parameter(p, factor, std::max(value, 0.0));
  }
  return p;
}

} // namespace

double preset_u_num(const std::string& fidelity, Observable kind) {
  // docs/diagnosis.md, "u_num". At micro, the change from micro to quick with the same
  // parameters: the mixer convergence table of docs/mixer.md (the dry baseline, 4 micro seeds
  // against the quick prediction) for the mixing observables; the FT4 table of docs/ft4.md for
  // the bulk density (3.4 %). E_T and E_f keep an estimate: they move by 35 % from micro to quick
  // at fixed parameters, most of which a calibration at the preset absorbs, and no held-out
  // comparison of calibrations at two presets exists yet. No preset finer than quick has been
  // run (a standard FT4 test is 8-14 hours on 2 cores): quick and above are estimates.
  if (fidelity == "micro") {
    switch (kind) {
    case Observable::ft4_energy:
    case Observable::ft4_segment:
      return 0.15;
    case Observable::bulk_density:
      return 0.034;
    case Observable::chroma:
      return 0.24;
    case Observable::rsd:
      return 0.14;
    case Observable::fill_level:
      return 0.23;
    }
  }
  if (fidelity == "quick") return 0.08;
  if (fidelity == "standard") return 0.04;
  return 0.02;
}

void validate(const DiagnoseOptions& o) {
  if (o.replicas < 1 || o.replicas > 50) throw InputError("--replicas must be in [1, 50]");
  if (o.search_replicas < 1 || o.search_replicas > o.replicas)
    throw InputError("--search-replicas " + std::to_string(o.search_replicas) + " is outside [1, " +
                     std::to_string(o.replicas) +
                     "]: each point's seeds must be seeds of the predictions (--replicas " +
                     std::to_string(o.replicas) + ")");
  if (o.candidates)
    for (const std::string& name : *o.candidates) {
      const experiments::EffectDefinition& d = experiments::find_effect(name); // names the known
      if (d.role != experiments::EffectRole::candidate)
        throw InputError("--candidates: " + name +
                         " is a truth-only perturbation (docs/effects.md), not a candidate; "
                         "candidates: " +
                         join(experiments::effect_names(experiments::EffectRole::candidate)));
    }
  if (!o.test_split.empty()) parse_part2_split(o.test_split);
  const experiments::EffectSet model = model_effects(o);
  if (o.candidates)
    for (const std::string& name : *o.candidates)
      if (in_set(model, name))
        throw InputError("--candidates: " + name + " is already in the model (--effects " +
                         o.effects_file + ")");
  if (o.input_samples < 0 || o.input_samples > 50)
    throw InputError("--input-samples must be in [0, 50]");
  if (o.jobs < 1) throw InputError("--jobs must be >= 1");
  if (!(o.segment_mm > 0.0)) throw InputError("--segment must be > 0 mm");
  if (!(o.stroke_mm >= 5.0 && o.stroke_mm <= 75.0))
    throw InputError("--stroke " + fmt_g(o.stroke_mm, 6) + " mm is outside [5, 75] mm");
  experiments::ft4_preset(o.fidelity);
  const experiments::Dataset d = experiments::load_dataset(o.data);
  const std::vector<std::string> materials = dataset_materials(d, o);
  for (const auto& [name, file] : o.parameter_files) {
    if (std::find(materials.begin(), materials.end(), name) == materials.end())
      throw InputError("--parameters " + name + "=" + file + ": " + name +
                       " is not a material being diagnosed");
    experiments::load_parameters(file);
  }
  const Measured m = measured_observations(d, materials, o.segment_mm);
  validate_observations([&] {
    std::vector<Observation> v = m.obs;
    for (Observation& x : v)
      x.predicted = x.measured;
    return v;
  }());
  const HoldoutSpec spec = o.holdout.empty() ? default_holdout_spec() : parse_holdout(o.holdout);
  const HoldoutSplit split = split_observations(m.obs, spec);
  if (split.holdout.empty())
    throw InputError(o.data + ": the dataset has no held-out data under the holdout split (" +
                     (o.holdout.empty() ? std::string("default: calibration on E_T at 100 mm/s "
                                                      "and the bulk density")
                                        : o.holdout) +
                     "): nothing to diagnose beyond what the calibration fitted");
  if (!o.calibrations.empty()) {
    if (!fs::exists(o.db)) throw InputError(o.db + ": no store to read --calibration from");
    db::Store store(o.db, db::OpenMode::read_only);
    std::set<std::int64_t> seen;
    for (std::int64_t id : o.calibrations) {
      if (!seen.insert(id).second)
        throw InputError("--calibration " + std::to_string(id) + " is given twice");
      if (!store.calibration(db::CalibrationId{id}))
        throw InputError("--calibration " + std::to_string(id) + ": no such calibration in " +
                         o.db);
    }
    if (o.calibrations.size() == 1 && materials.size() != 1)
      throw InputError("--calibration " + std::to_string(o.calibrations.front()) +
                       " calibrates one material: give --material too, or one id per material "
                       "(--calibration ID,ID,...)");
  }
}

DiagnoseResult diagnose(const DiagnoseOptions& o, const calibration::SimulatorRegistry& registry,
                        const std::function<void(const DiagnoseProgress&)>& progress) {
  const Clock::time_point start = Clock::now();
  auto say = [&](const std::string& s) {
    if (progress) progress({s});
  };
  validate(o);
  const experiments::Dataset d = experiments::load_dataset(o.data);
  const std::vector<std::string> materials = dataset_materials(d, o);
  Measured m = measured_observations(d, materials, o.segment_mm);
  const HoldoutSpec spec = o.holdout.empty() ? default_holdout_spec() : parse_holdout(o.holdout);
  const HoldoutSplit split = split_observations(m.obs, spec);
  // The effects the model carries (--effects), as the FT4 and mixer simulators read them: every
  // prediction, part 1's and part 2's, simulates with them.
  const experiments::EffectSet model = model_effects(o);
  nlohmann::json model_ft4 = nlohmann::json::object(), model_mixer = nlohmann::json::object();
  for (const experiments::EffectSpec& e : model) {
    if (experiments::effect_acts_on(e.name, experiments::EffectTarget::ft4))
      model_ft4[e.name] = e.params;
    if (experiments::effect_acts_on(e.name, experiments::EffectTarget::mixer))
      model_mixer[e.name] = e.params;
  }
  db::Store store(o.db);
  std::vector<db::RunId> runs;
  // Where every number used comes from (docs/datasets.md), for the terminal and the report.
  std::vector<std::string> provenance;
  for (const std::string& name : materials)
    for (const std::string& line : experiments::provenance_lines(d.material(name)))
      provenance.push_back(line);
  for (const experiments::MixingExperiment* x : m.mixing)
    for (const std::string& line : experiments::provenance_lines(*x))
      provenance.push_back(line);

  // 1. The calibrated parameter sets. The stored calibrations by the material they calibrate,
  // checked before anything is simulated.
  struct Stored {
    std::int64_t id = 0;
    db::CampaignId campaign;
    Ft4Parameters parameters;
  };
  std::map<std::string, Stored> stored_calibrations;
  for (std::int64_t id : o.calibrations) {
    const std::string which = "--calibration " + std::to_string(id);
    const auto rec = store.calibration(db::CalibrationId{id});
    const auto camp = store.campaign(rec->campaign);
    auto sim = calibration::rebuild_simulator(*camp, registry);
    const auto* ft4 = dynamic_cast<const experiments::Ft4Simulator*>(sim.get());
    if (!ft4) throw InputError(which + ": its campaign is not an FT4 calibration");
    const std::string material = ft4->material();
    if (std::find(materials.begin(), materials.end(), material) == materials.end())
      throw InputError(which + " calibrates " + material + ", not " +
                       (materials.size() == 1
                            ? materials.front()
                            : "a material of the data (" + join(materials) + ")"));
    if (ft4->fidelity() != o.fidelity)
      throw InputError(which + " was made at the " + ft4->fidelity() + " preset, not " +
                       o.fidelity);
    if (stored_calibrations.count(material))
      throw InputError(which + " calibrates " + material + ", as --calibration " +
                       std::to_string(stored_calibrations.at(material).id) +
                       " does: one per material");
    stored_calibrations.emplace(
        material, Stored{id, rec->campaign,
                         ft4->parameters_for(rec->optimum.get<calibration::Parameters>())});
  }
  std::map<std::string, Calibrated> cal;
  for (const std::string& name : materials) {
    Calibrated c;
    if (auto it = o.parameter_files.find(name); it != o.parameter_files.end()) {
      c.parameters = experiments::load_parameters(it->second);
      c.source = "parameter file " + it->second;
    } else if (auto st = stored_calibrations.find(name); st != stored_calibrations.end()) {
      c.parameters = st->second.parameters;
      c.source = "stored calibration " + std::to_string(st->second.id);
      c.campaign = st->second.campaign;
    } else {
      say("calibrating " + name + " at the " + o.fidelity + " preset");
      const experiments::MaterialFile mf = experiments::load_material(name);
      const experiments::Ft4Measurements meas = experiments::calibration_targets(mf, o.data);
      experiments::CalibrateSettings s;
      s.fidelity = o.fidelity;
      s.design = o.design;
      s.refine = o.refine;
      s.tolerance_percent = o.tolerance_percent;
      s.stroke_mm = o.stroke_mm; // the data's stroke: E_T of a shorter stroke is another target
      const nlohmann::json doc = experiments::ft4_campaign_document(mf, meas, s);
      calibration::CampaignFile file =
          calibration::parse_campaign(doc, "diagnose: calibrate " + name, registry);
      const calibration::SimulatorSource source{file.simulator.get(),
                                                file.options.simulator_source};
      std::unique_ptr<calibration::Executor> executor;
      if (o.executors) executor = o.executors(&source);
      file.options.executor = executor.get();
      const calibration::Campaign campaign = calibration::make_campaign(file, o.jobs);
      const calibration::Summary sum = campaign.run(store);
      const calibration::Round* best = sum.best_round();
      if (!best)
        throw std::runtime_error("diagnose: the calibration of " + name +
                                 " failed: " + sum.message);
      const auto& sim = dynamic_cast<const experiments::Ft4Simulator&>(*file.simulator);
      c.parameters = sim.parameters_for(best->optimum);
      c.source = "calibration campaign " + std::to_string(sum.campaign.value) +
                 " (verified error " +
                 fmt_g(100.0 * sum.verified_error().value_or(std::nan("")), 3) + " %)";
      c.campaign = sum.campaign;
    }
    c.parameters.material = name;
    if (const std::vector<std::string> known = experiments::material_names();
        std::find(known.begin(), known.end(), name) != known.end())
      c.ranges = experiments::load_material(name).ranges;
    cal[name] = c;
  }

  // 2. Predictions: every condition with the calibrated sets, `replicas` seeds each.
  db::CampaignSpec cs;
  cs.name = "diagnose " + o.data + " " + o.fidelity;
  cs.design = "diagnosis";
  cs.fidelity = o.fidelity;
  cs.config = {{"diagnose", o.data}, {"fidelity", o.fidelity}};
  const db::CampaignId diag = store.open_campaign(cs);
  std::map<std::string, std::vector<double>> predicted; // observation id -> replica values
  using Sink = std::map<std::string, std::vector<double>>;
  // A simulator built from its "simulator" object (the description an MPI worker rank builds the
  // same simulator from); `described` points into it, so it lives behind a unique_ptr.
  struct Built {
    std::unique_ptr<calibration::Simulator> sim;
    nlohmann::json source;
    calibration::SimulatorSource described;
  };
  auto built = [](std::unique_ptr<calibration::Simulator> sim, nlohmann::json source) {
    auto b = std::make_unique<Built>();
    b->sim = std::move(sim);
    b->source = std::move(source);
    b->described = {b->sim.get(), b->source};
    return b;
  };
  // One FT4 condition with a parameter set; `effects` switched on ({name: {param: value}}, part
  // 2's candidates), empty for none. The parameter set travels inline.
  auto ft4_simulator = [&](const Ft4Condition& c, const Ft4Parameters& set,
                           const nlohmann::json& effects) {
    nlohmann::json source = {{"kind", "ft4"},
                             {"material", c.material},
                             {"params", experiments::to_json(set)},
                             {"fidelity", o.fidelity},
                             {"tip_speed_mm_s", c.tip_speed},
                             {"stroke_mm", o.stroke_mm},
                             {"threads", 1}};
    if (!effects.empty()) source["effects"] = effects;
    auto sim = registry.make(JsonNode(source, "diagnose: FT4 " + c.material));
    return built(std::move(sim), std::move(source));
  };
  // A done FT4 run's E_T, bulk density (at 100 mm/s) and E_f segments, by observation id.
  auto take_ft4 = [&](const Ft4Condition& c, const calibration::BatchOutcome& b, Sink& sink) {
    sink[ft4_energy_id(c.material, c.tip_speed)].push_back(b.scalars.at("E_T"));
    if (c.tip_speed == 100.0)
      sink[bulk_density_id(c.material)].push_back(b.scalars.at("bulk_density"));
    if (auto it = b.curves.find("E_c"); it != b.curves.end())
      for (const Observation& ob : m.obs) {
        const ObservationId id = parse_id(ob.id);
        if (id.kind != Observable::ft4_segment || id.subject != c.material ||
            id.tip_speed != c.tip_speed)
          continue;
        sink[ob.id].push_back(
            interpolate(it->second, id.depth_to_mm) -
            (id.depth_from_mm > 0.0 ? interpolate(it->second, id.depth_from_mm) : 0.0));
      }
  };
  // One mixing experiment with a parameter set per powder (inline: an MPI worker rank builds the
  // simulator from this object alone).
  auto mixer_simulator = [&](const calibration::SimulatorKind& kind,
                             const experiments::MixingExperiment& x, const std::string& described,
                             const std::map<std::string, Ft4Parameters>& sets,
                             const nlohmann::json& effects) {
    nlohmann::json j = {{"kind", "mixer"}, {"experiment", described}, {"fidelity", o.fidelity}};
    if (!effects.empty()) j["effects"] = effects;
    std::vector<double> stops;
    for (const experiments::MixingStop& st : x.stops)
      stops.push_back(st.time_s);
    j["stops_s"] = stops;
    for (const auto& [material, set] : sets)
      j["materials"][material] = {{"params", experiments::to_json(set)}};
    auto sim = kind.make(JsonNode(j, "diagnose mixer"));
    return built(std::move(sim), std::move(j));
  };
  // A done mixer run's chroma per point, chroma RSD per stop and fill level, by observation id.
  auto take_mixing = [&](const experiments::MixingExperiment& x, const calibration::BatchOutcome& b,
                         Sink& sink) {
    for (const Observation& ob : m.obs) {
      const ObservationId id = parse_id(ob.id);
      if (id.subject != x.name) continue;
      std::string key;
      if (id.kind == Observable::chroma)
        key = "chroma@" + fmt_g(id.time_s, 6) + "s/p" + std::to_string(id.point);
      else if (id.kind == Observable::rsd)
        key = "rsd_chroma@" + fmt_g(id.time_s, 6) + "s";
      else if (id.kind == Observable::fill_level)
        key = "fill_level";
      if (auto it = b.scalars.find(key); it != b.scalars.end()) sink[ob.id].push_back(it->second);
    }
  };
  // Runs of the predictions and input samples that did not finish (stored as failed with their
  // reason): the report lists them, and the observations they leave with fewer replicas or
  // parameter sets say so.
  struct FailedRun {
    db::RunId id;
    std::string role, what;
    std::int64_t seed = 0;
    std::string reason;
  };
  std::vector<FailedRun> failed;
  // The runs of one simulator (`what`, for the report) at the given seeds, on o.executors'
  // executor when there is one, else o.jobs threads here.
  auto evaluate = [&](const Built& sim, const std::vector<std::int64_t>& seeds,
                      const std::string& role, const std::string& what) {
    std::vector<calibration::BatchRun> batch;
    for (std::int64_t seed : seeds)
      batch.push_back({{}, seed, role});
    std::unique_ptr<calibration::Executor> executor;
    if (o.executors) executor = o.executors(&sim.described);
    const auto outcomes =
        calibration::evaluate_batch(*sim.sim, store, diag, batch, o.jobs, {}, executor.get());
    for (std::size_t k = 0; k < outcomes.size(); ++k) {
      runs.push_back(outcomes[k].id);
      if (outcomes[k].status != db::RunStatus::done)
        failed.push_back({outcomes[k].id, role, what, seeds[k], outcomes[k].reason});
    }
    return outcomes;
  };
  // The predictions by seed (role "prediction"): part 2's baseline at its seeds.
  std::map<std::int64_t, Sink> predicted_at_seed;
  auto predict_ft4 = [&](const Ft4Condition& c, const Ft4Parameters& set,
                         const std::vector<std::int64_t>& seeds, const std::string& role,
                         Sink& sink) {
    const auto sim = ft4_simulator(c, set, model_ft4);
    const auto outcomes = evaluate(
        *sim, seeds, role, "FT4 " + c.material + " at " + speed_text(c.tip_speed) + " mm/s");
    for (std::size_t k = 0; k < outcomes.size(); ++k)
      if (outcomes[k].status == db::RunStatus::done) {
        take_ft4(c, outcomes[k], sink);
        if (role == "prediction") take_ft4(c, outcomes[k], predicted_at_seed[seeds[k]]);
      }
  };
  // Each mixing experiment's predictions by seed (part 2's seeds), as stored: part 2 re-measures
  // them for measurement-only effects instead of simulating the same motion again.
  std::map<std::string, std::map<std::int64_t, calibration::BatchOutcome>> mixing_at_seed;
  auto predict_mixing =
      [&](const calibration::SimulatorKind& kind, const experiments::MixingExperiment& x,
          const std::string& described, const std::map<std::string, Ft4Parameters>& sets,
          const std::vector<std::int64_t>& run_seeds, const std::string& role, Sink& sink) {
        const auto sim = mixer_simulator(kind, x, described, sets, model_mixer);
        const auto outcomes = evaluate(*sim, run_seeds, role, "mixing " + x.name);
        for (std::size_t k = 0; k < outcomes.size(); ++k) {
          const calibration::BatchOutcome& b = outcomes[k];
          if (b.status != db::RunStatus::done) continue;
          take_mixing(x, b, sink);
          if (role == "prediction") {
            take_mixing(x, b, predicted_at_seed[run_seeds[k]]);
            mixing_at_seed[x.name][run_seeds[k]] = b;
          }
        }
      };
  std::vector<std::int64_t> seeds;
  for (int k = 0; k < o.replicas; ++k)
    seeds.push_back(k + 1);
  for (const Ft4Condition& c : m.ft4) {
    say("predicting FT4 " + c.material + " at " + speed_text(c.tip_speed) + " mm/s (" +
        std::to_string(o.replicas) + " seeds)");
    predict_ft4(c, cal[c.material].parameters, seeds, "prediction", predicted);
  }
  // u_input: parameter sets of the calibration's in-tolerance set (its surrogates within its
  // tolerance of the targets), each simulated at seed 1 for every FT4 condition of its material.
  std::map<std::string, std::vector<double>> spread;
  // The same predictions keyed by the set's index k in its material's sample (for a mixing
  // experiment, the k-th set of each powder), so a failed run cannot misalign the sets of a
  // block's members (Eq. 1's sample covariance).
  std::map<std::string, std::map<std::size_t, double>> by_set;
  auto take_set = [&](std::size_t k, const Sink& one) {
    for (const auto& [id, values] : one)
      for (double v : values) {
        spread[id].push_back(v);
        by_set[id][k] = v;
      }
  };
  std::vector<std::string> notes;
  std::set<std::string> input_done;
  std::map<std::string, std::vector<Ft4Parameters>> input_sets; // the in-tolerance sets sampled
  for (const auto& [name, c] : cal) {
    if (!c.campaign || o.input_samples < 2) continue;
    const calibration::CampaignComparison cmp = calibration::compare_campaign(store, *c.campaign);
    const auto camp = store.campaign(*c.campaign);
    const auto rebuilt = calibration::rebuild_simulator(*camp, registry);
    const auto* ft4 = dynamic_cast<const experiments::Ft4Simulator*>(rebuilt.get());
    if (!ft4) continue;
    const auto k = static_cast<Eigen::Index>(cmp.space.names().size());
    const Eigen::VectorXd lo = cmp.space.decode(Eigen::VectorXd::Constant(k, -1.0));
    const Eigen::VectorXd hi = cmp.space.decode(Eigen::VectorXd::Constant(k, 1.0));
    // The RMS of the targets' relative errors predicted by the surrogates.
    auto misfit = [&](const Eigen::VectorXd& v) {
      double sum = 0.0;
      for (const calibration::ResponseComparison& rc : cmp.responses) {
        const auto t = std::find_if(cmp.targets.begin(), cmp.targets.end(),
                                    [&](const auto& x) { return x.response == rc.response; });
        if (t == cmp.targets.end() || !rc.surface) continue;
        const double rel = (rc.surface->predict_natural(v) - t->measured) / t->measured;
        sum += rel * rel;
      }
      return std::sqrt(sum / static_cast<double>(cmp.responses.size()));
    };
    const InToleranceSample sample = in_tolerance_sample(
        misfit, lo, hi, cmp.tolerance, static_cast<std::size_t>(o.input_samples), 1, 200000);
    if (sample.points.size() < 2) {
      notes.push_back("u_input of " + name + ": only " + std::to_string(sample.points.size()) +
                      " in-tolerance parameter sets in " + std::to_string(sample.tries) +
                      " draws; not estimated");
      continue;
    }
    say("u_input of " + name + ": " + std::to_string(sample.points.size()) +
        " in-tolerance parameter sets (acceptance " + fmt_g(100.0 * sample.acceptance_rate, 3) +
        " %)");
    for (std::size_t set_k = 0; set_k < sample.points.size(); ++set_k) {
      const Eigen::VectorXd& v = sample.points[set_k];
      calibration::Parameters p;
      const std::vector<std::string> names = cmp.space.physical_names();
      const std::vector<double> values = cmp.space.physical(v);
      for (std::size_t i = 0; i < names.size(); ++i)
        p[names[i]] = values[i];
      Ft4Parameters set = ft4->parameters_for(p);
      set.material = name;
      Sink one;
      for (const Ft4Condition& cond : m.ft4)
        if (cond.material == name) predict_ft4(cond, set, {1}, "input_sample", one);
      take_set(set_k, one);
      input_sets[name].push_back(std::move(set));
    }
    input_done.insert(name);
  }
  // Mixing: the "mixer" simulator kind with both calibrated sets, when the registry has it.
  std::map<std::string, std::string> described_files; // experiment -> its description's file
  if (!m.mixing.empty()) {
    const calibration::SimulatorKind* kind = registry.find("mixer");
    if (!kind) {
      notes.push_back("mixing data not diagnosed: this build has no mixer simulator");
    } else {
      fs::create_directories(fs::path(o.out) / "parameters");
      for (const experiments::MixingExperiment* x : m.mixing) {
        // The experiment as the dataset describes it (a bundle's document has no file of its
        // own), written beside the outputs for the simulator to read.
        fs::create_directories(fs::path(o.out) / "experiments");
        const std::string described =
            (fs::path(o.out) / "experiments" / (x->name + ".json")).string();
        experiments::write_file_atomically(described, x->json.dump(2) + "\n");
        described_files[x->name] = described;
        std::map<std::string, Ft4Parameters> sets;
        for (const experiments::MixingPowder& p : x->powders) {
          // Written beside the outputs, for the report's reader.
          const std::string file =
              (fs::path(o.out) / "parameters" / (p.material + ".json")).string();
          experiments::save_parameters(cal[p.material].parameters, file);
          sets[p.material] = cal[p.material].parameters;
        }
        std::vector<std::int64_t> replica_seeds;
        for (int k = 0; k < o.replicas; ++k)
          replica_seeds.push_back(k + 1);
        say("predicting mixing " + x->name);
        predict_mixing(*kind, *x, described, sets, replica_seeds, "prediction", predicted);
        // u_input: the mixer with the k-th in-tolerance set of each powder, at seed 1, when every
        // powder of the experiment has at least two.
        std::size_t samples = std::numeric_limits<std::size_t>::max();
        for (const experiments::MixingPowder& p : x->powders) {
          const auto it = input_sets.find(p.material);
          samples = std::min(samples, it == input_sets.end() ? 0 : it->second.size());
        }
        if (samples < 2) {
          notes.push_back("u_input of the mixing experiment " + x->name +
                          " not estimated (fewer than 2 in-tolerance parameter sets of each of "
                          "its powders)");
          continue;
        }
        say("u_input of mixing " + x->name + ": " + std::to_string(samples) +
            " pairs of in-tolerance parameter sets");
        for (std::size_t k = 0; k < samples; ++k) {
          std::map<std::string, Ft4Parameters> drawn;
          for (const experiments::MixingPowder& p : x->powders)
            drawn[p.material] = input_sets.at(p.material)[k];
          Sink one;
          predict_mixing(*kind, *x, described, drawn, {1}, "input_sample", one);
          take_set(k, one);
        }
      }
    }
  }

  // 3. Observations with S and u_val.
  // u_num relative to |S|: --u-num for every observable, else the preset's per kind.
  auto u_num_of = [&](Observable kind) {
    return o.u_num >= 0.0 ? o.u_num : preset_u_num(o.fidelity, kind);
  };
  const double u_num = u_num_of(Observable::ft4_energy);
  std::vector<Observation> all;
  std::vector<std::size_t> missing;
  for (const Observation& ob : m.obs) {
    const auto it = predicted.find(ob.id);
    if (it == predicted.end() || it->second.empty()) {
      notes.push_back("no prediction for " + ob.id + " (its runs failed or it is not simulated)");
      continue;
    }
    Observation x = ob;
    x.predicted = mean(it->second);
    // D is one realisation of the process (one bed, one fill): its own seed-to-seed scatter adds
    // to that of the mean of R replicas, u_seed = s sqrt(1 + 1 / R).
    const auto reps = static_cast<double>(it->second.size());
    x.u_seed = it->second.size() >= 2 ? replica_sd(it->second) * std::sqrt(1.0 + 1.0 / reps) : 0.0;
    if (it->second.size() >= 2) x.dof_seed = reps - 1.0; // a sample sd of R replicas (Eq. 3c)
    x.u_num = u_num_of(parse_id(ob.id).kind) * std::abs(x.predicted);
    all.push_back(x);
  }
  // u_input with the sets' predictions (Eq. 1): inside a block, the sets every member with
  // predictions has (they come from one run per set, so only a failed run leaves one out).
  {
    std::map<std::string, std::set<std::size_t>> block_sets;
    for (const Observation& x : all) {
      const auto it = by_set.find(x.id);
      if (it == by_set.end() || x.block.empty()) continue;
      std::set<std::size_t> ks;
      for (const auto& [k, v] : it->second)
        ks.insert(k);
      auto [entry, first] = block_sets.try_emplace(x.block);
      std::set<std::size_t>& common = entry->second;
      if (first) {
        common = std::move(ks);
      } else {
        std::set<std::size_t> both;
        std::set_intersection(common.begin(), common.end(), ks.begin(), ks.end(),
                              std::inserter(both, both.begin()));
        common = std::move(both);
      }
    }
    for (Observation& x : all) {
      const auto it = by_set.find(x.id);
      if (it == by_set.end()) continue;
      std::vector<double> own, values;
      for (const auto& [k, v] : it->second)
        own.push_back(v);
      if (x.block.empty()) {
        values = own;
      } else {
        for (std::size_t k : block_sets.at(x.block))
          values.push_back(it->second.at(k));
      }
      if (values.size() >= 2)
        set_input_predictions(x, std::move(values));
      else if (own.size() >= 2) {
        x.u_input = replica_sd(own); // the block's failed runs share fewer than 2 sets: Eq. 1's
                                     // full correlation for every member of the block
        x.dof_input = static_cast<double>(own.size() - 1);
      }
    }
  }
  for (const auto& [name, c] : cal)
    if (!input_done.count(name))
      notes.push_back("u_input of " + name +
                      " not estimated (no calibration campaign to sample the in-tolerance set "
                      "from, fewer than 2 --input-samples, or too few sets found): u_val may be "
                      "too small");
  // What the failed runs leave: per experiment (block), the fewest replicas of an observation,
  // and whether its in-tolerance sets still give a u_input.
  for (const FailedRun& f : failed)
    notes.push_back("run " + std::to_string(f.id.value) + " (" + f.role + ", " + f.what +
                    ", seed " + std::to_string(f.seed) + ") failed: " + f.reason);
  {
    struct BlockState {
      std::size_t fewest = std::numeric_limits<std::size_t>::max();
      bool sampled = true, has_input = false;
    };
    std::map<std::string, BlockState> blocks;
    for (const Observation& x : all) {
      BlockState& b = blocks[x.block.empty() ? x.id : x.block];
      b.fewest = std::min(b.fewest, predicted.at(x.id).size());
      b.has_input = b.has_input || x.u_input > 0.0;
      // Its materials' sets were sampled: those of the FT4 material, or of every powder.
      const ObservationId id = parse_id(x.id);
      if (id.kind == Observable::ft4_energy || id.kind == Observable::ft4_segment ||
          id.kind == Observable::bulk_density) {
        b.sampled = b.sampled && input_done.count(id.subject) > 0;
      } else {
        for (const experiments::MixingExperiment* mx : m.mixing)
          if (mx->name == id.subject)
            for (const experiments::MixingPowder& pw : mx->powders)
              b.sampled = b.sampled && input_done.count(pw.material) > 0;
      }
    }
    for (const auto& [name, b] : blocks) {
      if (b.fewest < static_cast<std::size_t>(o.replicas))
        notes.push_back(name + ": its observations rest on as few as " + std::to_string(b.fewest) +
                        " of " + std::to_string(o.replicas) + " replicas (the others failed)" +
                        (b.fewest < 2
                             ? "; u_seed is not estimated (0) there, so its u_val may be too small"
                             : ""));
      if (b.sampled && !b.has_input)
        notes.push_back(name +
                        ": u_input not estimated (fewer than 2 of its input-sample runs done); "
                        "its u_val may be too small");
    }
  }
  const HoldoutSplit final_split = split_observations(all, spec);
  std::vector<Observation> held, fitted;
  for (std::size_t i : final_split.holdout)
    held.push_back(all[i]);
  for (std::size_t i : final_split.calibrate)
    fitted.push_back(all[i]);
  if (held.empty()) throw std::runtime_error("diagnose: no held-out observation has a prediction");
  const GapSummary gap = compute_gap(held, standard_groups(held));
  // Eq. 3c: a u_seed from few replicas is itself uncertain, and the tests account for it, so
  // they lose power (docs/diagnosis.md, "Estimated uncertainties").
  if (o.replicas < 4)
    notes.push_back("u_seed from " + std::to_string(o.replicas) + " replica" +
                    (o.replicas == 1
                         ? " is not estimated (0)"
                         : "s has " + std::to_string(o.replicas - 1) + " degree(s) of freedom") +
                    ": the tests take that into account (Eq. 3c) and need a larger gap to flag; "
                    "--replicas 4 to 8 make them sharper");
  // Identifiability (identifiability.hpp, Eq. 10): how differently the in-tolerance sets of
  // u_input predict each measurement, and which held-out one would separate them best.
  const std::optional<Identifiability> ident =
      spread.empty() ? std::nullopt
                     : std::optional<Identifiability>(
                           identifiability(all, spread, final_split.calibrate, gap.alpha));
  if (!ident)
    notes.push_back("identifiability not assessed: no in-tolerance parameter sets were simulated "
                    "(u_input not estimated)");
  const GapSummary on_calibration =
      fitted.empty() ? GapSummary{} : compute_gap(fitted, standard_groups(fitted));

  // 3b. Part 2 (effect_search.hpp): which candidate effect explains a significant gap.
  std::optional<EffectSearch> search;
  const std::vector<std::string> candidate_names =
      candidate_effects(o, model, !m.ft4.empty(), !m.mixing.empty());
  if (gap.significant_global && !candidate_names.empty()) {
    std::vector<SearchCandidate> candidates;
    for (const std::string& name : candidate_names) {
      const experiments::EffectDefinition& def = experiments::find_effect(name);
      SearchCandidate c{name, {}};
      for (const experiments::EffectParameter& p : def.params)
        if (p.name.rfind("reference_", 0) != 0) c.parameters.push_back({p.name, p.lo, p.hi});
      // Its points re-measure the stored mixing runs at seed 1 (the simulator below).
      c.remeasured = def.measurement_only;
      if (o.refit_base)
        for (const std::string& factor : def.interacts_with)
          c.parameters.push_back({factor, -1.0, 1.0, true});
      candidates.push_back(std::move(c));
    }
    std::vector<Group> held_groups;
    for (const Group& g : standard_groups(held)) {
      Group in_all{g.name, {}};
      for (std::size_t k : g.members)
        in_all.members.push_back(final_split.holdout[k]);
      held_groups.push_back(std::move(in_all));
    }
    const std::vector<Fold> folds = split_for_part2(
        all, final_split,
        parse_part2_split(o.test_split.empty() ? "leave-one-group-out" : o.test_split));
    // The baseline of the search: each observation's mean prediction over seeds 1..N, the seeds
    // of every search point (common random numbers); a failed run is left out of its mean.
    std::vector<std::int64_t> search_seeds;
    for (int k = 0; k < o.search_replicas; ++k)
      search_seeds.push_back(k + 1);
    auto mean_of = [](const std::vector<double>& v) { return v.empty() ? std::nan("") : mean(v); };
    std::vector<double> baseline;
    for (const Observation& x : all) {
      std::vector<double> at_seeds;
      for (std::int64_t seed : search_seeds)
        if (const auto it = predicted_at_seed[seed].find(x.id);
            it != predicted_at_seed[seed].end() && !it->second.empty())
          at_seeds.push_back(it->second.front());
      baseline.push_back(mean_of(at_seeds));
    }
    // Every point's runs go into one batch of several simulators, so that `--jobs` runs (or the
    // worker ranks of an MPI job) compute the points of a design together.
    // Each point is simulated at the search seeds, and its prediction is the mean over them.
    // A point of measurement-only effects alone changes no particle's motion: its mixing runs
    // are the predictions at those seeds re-measured (MixerSimulator::remeasure, the same result
    // as a simulation), listed under those runs' ids; simulated only where a stored run cannot be.
    const PointSimulator simulate = [&](const std::vector<EffectPoint>& points) {
      std::vector<std::unique_ptr<Built>> sims;
      std::vector<calibration::BatchRun> batch;
      std::vector<std::size_t> point_of;                                              // per run
      std::vector<std::function<void(const calibration::BatchOutcome&, Sink&)>> take; // per run
      std::vector<Sink> sinks(points.size());
      std::vector<PointPrediction> out(points.size());
      auto add = [&](std::size_t point, std::unique_ptr<Built> sim, const auto& taker,
                     const std::vector<std::int64_t>& at_seeds) {
        for (std::int64_t seed : at_seeds) {
          batch.push_back({{}, seed, "effect_search", &sim->described});
          point_of.push_back(point);
          take.emplace_back(taker);
        }
        sims.push_back(std::move(sim));
      };
      for (std::size_t q = 0; q < points.size(); ++q) {
        // The point's effects on top of the model's own.
        nlohmann::json ft4_effects = model_ft4, mixer_effects = model_mixer;
        bool on_ft4 = false, on_mixer = false;
        // Base-parameter shifts of several effects add, as their Delta_i do (Eq. 7).
        std::map<std::string, double> shifts;
        for (const auto& [name, all_params] : points[q]) {
          const std::map<std::string, double> params = split_base_shifts(all_params, shifts);
          if (experiments::effect_acts_on(name, experiments::EffectTarget::ft4)) {
            ft4_effects[name] = params;
            on_ft4 = true;
          }
          if (experiments::effect_acts_on(name, experiments::EffectTarget::mixer)) {
            mixer_effects[name] = params;
            on_mixer = true;
          }
        }
        // A shifted base set changes every experiment, whichever the effect acts on.
        const bool base_moves = std::any_of(shifts.begin(), shifts.end(),
                                            [](const auto& sh) { return sh.second != 0.0; });
        if (on_ft4 || base_moves)
          for (const Ft4Condition& c : m.ft4)
            add(
                q, ft4_simulator(c, shifted(cal[c.material], shifts), ft4_effects),
                [&take_ft4, &c](const calibration::BatchOutcome& b, Sink& sink) {
                  take_ft4(c, b, sink);
                },
                search_seeds);
        const bool measurement_only =
            !base_moves && std::all_of(points[q].begin(), points[q].end(), [](const auto& e) {
              return experiments::find_effect(e.first).measurement_only;
            });
        if (on_mixer || base_moves)
          if (const calibration::SimulatorKind* kind = registry.find("mixer"))
            for (const experiments::MixingExperiment* x : m.mixing) {
              std::map<std::string, Ft4Parameters> sets;
              for (const experiments::MixingPowder& p : x->powders)
                sets[p.material] = shifted(cal[p.material], shifts);
              auto sim =
                  mixer_simulator(*kind, *x, described_files.at(x->name), sets, mixer_effects);
              std::vector<std::int64_t> to_simulate;
              for (std::int64_t seed : search_seeds) {
                if (measurement_only)
                  if (const auto stored = mixing_at_seed.find(x->name);
                      stored != mixing_at_seed.end())
                    if (const auto run = stored->second.find(seed); run != stored->second.end())
                      if (const auto r =
                              sim->sim->remeasure({}, run->second.scalars, run->second.curves)) {
                        out[q].runs.push_back(run->second.id.value);
                        if (r->status == calibration::SimulationResult::Status::done) {
                          calibration::BatchOutcome b = run->second;
                          b.scalars = r->scalars;
                          b.curves = r->curves;
                          take_mixing(*x, b, sinks[q]);
                        }
                        continue;
                      }
                to_simulate.push_back(seed);
              }
              if (!to_simulate.empty())
                add(
                    q, std::move(sim),
                    [&take_mixing, x](const calibration::BatchOutcome& b, Sink& sink) {
                      take_mixing(*x, b, sink);
                    },
                    to_simulate);
            }
      }
      std::unique_ptr<calibration::Executor> executor;
      if (o.executors) executor = o.executors(nullptr);
      const std::vector<calibration::BatchOutcome> outcomes =
          batch.empty()
              ? std::vector<calibration::BatchOutcome>()
              : calibration::evaluate_batch(store, diag, batch, o.jobs, {}, executor.get());
      for (std::size_t k = 0; k < outcomes.size(); ++k) {
        runs.push_back(outcomes[k].id);
        out[point_of[k]].runs.push_back(outcomes[k].id.value);
        if (outcomes[k].status == db::RunStatus::done) take[k](outcomes[k], sinks[point_of[k]]);
      }
      for (std::size_t q = 0; q < points.size(); ++q)
        for (const Observation& x : all) {
          const auto it = sinks[q].find(x.id);
          out[q].predicted.push_back(it == sinks[q].end() ? std::nan("") : mean_of(it->second));
        }
      return out;
    };
    say("part 2: searching " + std::to_string(candidates.size()) + " candidate effects over " +
        std::to_string(folds.size()) + " folds");
    EffectSearchOptions search_options;
    search_options.screen = static_cast<std::size_t>(o.screen);
    search = search_effects(all, final_split.calibrate, final_split.holdout, folds, held_groups,
                            gap, candidates, baseline, simulate, search_options);
    say("part 2: " + search->verdict.verdict +
        (search->selection.selected.empty() ? std::string()
                                            : " by " + join(search->selection.selected)) +
        " (" + std::to_string(search->simulations) + " simulated points)");
  }

  // 4. Outputs.
  DiagnoseResult r;
  r.gap = gap;
  r.observations = all;
  nlohmann::json groups = nlohmann::json::array();
  for (const GroupGap& g : gap.groups)
    groups.push_back(to_json(g));
  nlohmann::json obs = nlohmann::json::array();
  for (const Observation& x : all)
    obs.push_back({{"id", x.id},
                   {"measured", x.measured},
                   {"predicted", x.predicted},
                   {"u_meas", x.u_meas},
                   {"u_seed", x.u_seed},
                   {"u_input", x.u_input},
                   {"u_num", x.u_num},
                   {"dof_meas",
                    std::isinf(x.dof_meas) ? nlohmann::json(nullptr) : nlohmann::json(x.dof_meas)},
                   {"dof_seed",
                    std::isinf(x.dof_seed) ? nlohmann::json(nullptr) : nlohmann::json(x.dof_seed)},
                   {"dof_input", std::isinf(x.dof_input) ? nlohmann::json(nullptr)
                                                         : nlohmann::json(x.dof_input)},
                   {"input_predictions", x.input_predictions},
                   {"role", role_of(spec, x.id) == Role::calibrate ? "calibration" : "held_out"}});
  nlohmann::json run_ids = nlohmann::json::array();
  for (const db::RunId& id : runs)
    run_ids.push_back(id.value);
  nlohmann::json calibrations = nlohmann::json::object();
  for (const auto& [name, c] : cal)
    calibrations[name] = {{"source", c.source}, {"parameters", experiments::to_json(c.parameters)}};
  r.wall_time = std::chrono::duration<double>(Clock::now() - start).count();
  // A ranked effect's refitted base factors as values of each material's set ({material:
  // {factor: value}}; empty when it refits none).
  auto base_params = [&](const std::map<std::string, double>& params) {
    std::map<std::string, double> shifts;
    split_base_shifts(params, shifts);
    std::map<std::string, std::map<std::string, double>> out;
    if (shifts.empty()) return out;
    for (const auto& [material, c] : cal) {
      const Ft4Parameters p = shifted(c, shifts);
      for (const auto& [factor, t] : shifts)
        out[material][factor] = experiments::get_parameter(p, factor);
    }
    return out;
  };
  nlohmann::json ranking = nlohmann::json::array(), named = nlohmann::json::array();
  nlohmann::json part2 = nlohmann::json(nullptr);
  std::string verdict = gap.verdict;
  if (search) {
    verdict = search->verdict.verdict;
    for (const RankedEffect& e : search->ranking) {
      nlohmann::json j = to_json(e);
      const auto refitted = base_params(e.params);
      j["base_params"] = refitted.empty() ? nlohmann::json::object() : nlohmann::json(refitted);
      ranking.push_back(std::move(j));
    }
    named = search->selection.selected;
    nlohmann::json before = nlohmann::json::array(), after = nlohmann::json::array();
    for (const GroupGap& g : search->held_out_before)
      before.push_back(to_json(g));
    for (const GroupGap& g : search->held_out_after)
      after.push_back(to_json(g));
    nlohmann::json cal_before = nlohmann::json::array(), cal_after = nlohmann::json::array();
    for (const GroupGap& g : search->calibration_before)
      cal_before.push_back(to_json(g));
    for (const GroupGap& g : search->calibration_after)
      cal_after.push_back(to_json(g));
    nlohmann::json screening = nlohmann::json::array();
    for (const ScreenedEffect& e : search->screening)
      screening.push_back(to_json(e));
    part2 = {{"selection", to_json(search->selection)},
             {"screening", screening},
             {"remaining", search->verdict.remaining},
             {"groups_before", before},
             {"groups_after", after},
             {"calibration_before", cal_before},
             {"calibration_after", cal_after},
             {"simulated_points", search->simulations},
             {"search_replicas", o.search_replicas},
             {"test_split", o.test_split.empty() ? "leave-one-group-out" : o.test_split}};
  } else if (gap.significant_global) {
    notes.push_back("part 2 not run: no candidate effect (--candidates none)");
  }
  // The diagnosed model in DIR/model/: the calibrated sets with the named effects' base factors
  // refitted, and the model's effects with the named ones at their parameters fitted on all the
  // data; `diagnose --parameters M=DIR/model/M.json --effects DIR/model/effects.json` scores it
  // on new data (bench/diagnosis/run.sh, the realised shrink).
  experiments::EffectSet diagnosed = model;
  std::map<std::string, double> model_shifts;
  if (search)
    for (const auto& [name, params] : search->model)
      diagnosed.push_back({name, split_base_shifts(params, model_shifts)});
  diagnosed = experiments::canonical(diagnosed);
  fs::create_directories(fs::path(o.out) / "model");
  const std::string effects_out = (fs::path(o.out) / "model" / "effects.json").string();
  experiments::write_file_atomically(effects_out, experiments::to_json(diagnosed).dump(2) + "\n");
  nlohmann::json model_files = nlohmann::json::object();
  for (const auto& [name, c] : cal) {
    const std::string file = (fs::path(o.out) / "model" / (name + ".json")).string();
    experiments::save_parameters(shifted(c, model_shifts), file);
    model_files[name] = file;
  }
  const std::pair<const char*, Observable> kinds[] = {{"ft4_energy", Observable::ft4_energy},
                                                      {"ft4_segment", Observable::ft4_segment},
                                                      {"bulk_density", Observable::bulk_density},
                                                      {"chroma", Observable::chroma},
                                                      {"rsd", Observable::rsd},
                                                      {"fill_level", Observable::fill_level}};
  nlohmann::json u_num_by_kind = nlohmann::json::object();
  std::string u_num_text;
  for (const auto& [name, kind] : kinds) {
    u_num_by_kind[name] = u_num_of(kind);
    u_num_text += std::string(u_num_text.empty() ? "" : ", ") + name + " " +
                  fmt_g(100.0 * u_num_of(kind), 3) + " %";
  }
  nlohmann::json failed_json = nlohmann::json::array();
  for (const FailedRun& f : failed)
    failed_json.push_back({{"id", f.id.value},
                           {"role", f.role},
                           {"what", f.what},
                           {"seed", f.seed},
                           {"reason", f.reason}});
  nlohmann::json blocks_json = nlohmann::json::array();
  for (const BlockTest& b : gap.blocks)
    blocks_json.push_back(to_json(b));
  r.diagnosis = {{"model",
                  {{"effects", experiments::to_json(diagnosed)},
                   {"effects_file", effects_out},
                   {"parameters", model_files}}},
                 {"verdict", verdict},
                 {"effects_named", named},
                 {"ranking", ranking},
                 {"part2", part2},
                 {"identifiability", ident ? to_json(*ident) : nlohmann::json(nullptr)},
                 {"groups", groups},
                 {"runs", run_ids},
                 {"global",
                  {{"chi2", gap.chi2},
                   {"dof", gap.dof},
                   {"reference", gap.reference},
                   {"p", gap.p_global},
                   {"alpha", gap.alpha},
                   {"blocks", blocks_json}}},
                 {"calibration_data", to_json(on_calibration)},
                 {"calibrations", calibrations},
                 {"observations", obs},
                 {"holdout", o.holdout.empty() ? "default" : o.holdout},
                 {"fidelity", o.fidelity},
                 {"replicas", o.replicas},
                 {"u_num_relative", u_num},
                 {"u_num_relative_by_observable", u_num_by_kind},
                 {"notes", notes},
                 {"failed_runs", failed_json},
                 {"provenance", provenance},
                 {"wall_time_s", r.wall_time}};

  std::ostringstream md;
  md << "# Diagnosis of " << o.data << "\n\n"
     << "Verdict of part 1: **" << gap.verdict << "** (global chi-square " << fmt_g(gap.chi2, 4)
     << " on " << gap.dof << " held-out observations, p = " << fmt_g(gap.p_global, 3)
     << " from the " << gap.reference << ", alpha " << fmt_g(gap.alpha, 2) << "). Fidelity "
     << o.fidelity << ", " << o.replicas << " seeds per prediction, u_num of the prediction "
     << (o.u_num >= 0.0 ? fmt_g(100.0 * u_num, 3) + " %" : "by observable (" + u_num_text + ")")
     << ", "
     << "wall time " << fmt_g(r.wall_time, 4) << " s.\n\n## Data\n\n";
  for (const std::string& line : provenance)
    md << "- " << line << "\n";
  md << "\n## Calibrations\n\n";
  for (const auto& [name, c] : cal)
    md << "- " << name << ": " << c.source << "\n";
  md << "\n## Held-out groups\n\np from the " << gap.reference
     << " (docs/diagnosis.md, \"Estimated uncertainties\").\n\n"
     << "| group | n | gap | u_val | z | p | p (Holm) | significant |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (const GroupGap& g : gap.groups)
    md << "| " << g.group << " | " << g.n << " | " << fmt_g(100.0 * g.gap, 3) << " % | "
       << fmt_g(100.0 * g.u_val, 3) << " % | " << fmt_g(g.z, 3) << " | " << fmt_g(g.p, 3) << " | "
       << fmt_g(g.p_holm, 3) << " | " << (g.significant ? "yes" : "no") << " |\n";
  md << "\n## The global test by experiment\n\n"
     << "chi2 is the sum of each experiment's own (Eq. 3b: the blocks are independent), so a "
        "significant global test without a significant group has its gap where a block's is "
        "large: a pattern inside one experiment that the group means average out.\n\n"
     << "| block | observations | chi2 | p | p (Holm) | significant |\n|---|---|---|---|---|---|\n";
  for (const BlockTest& b : gap.blocks)
    md << "| " << b.block << " | " << b.dof << " | " << fmt_g(b.chi2, 4) << " | " << fmt_g(b.p, 3)
       << " | " << fmt_g(b.p_holm, 3) << " | " << (b.significant ? "yes" : "no") << " |\n";
  if (search) {
    md << "\n## Part 2: candidate effects\n\n";
    if (!search->screening.empty()) {
      md << "Screening (Eq. 9: each candidate's sensitivity signature, scored on the same test "
            "groups); kept candidates get the full star design.\n\n"
         << "| effect | screening score | score sd | signature scale | kept | runs |\n"
         << "|---|---|---|---|---|---|\n";
      for (const ScreenedEffect& e : search->screening)
        md << "| " << e.effect << " | " << fmt_g(e.score.score, 3) << " | "
           << fmt_g(e.score.score_sd, 3) << " | " << fmt_g(e.alpha, 3) << " | "
           << (e.kept ? "yes" : "no") << " | " << e.runs.size() << " |\n";
      md << "\n";
    }
    md << "Verdict after part 2: **" << verdict << "**";
    if (!search->selection.selected.empty()) md << " (" << join(search->selection.selected) << ")";
    md << ". Scores on the test groups of " << search->ranking.front().gap_before.size()
       << " folds (Eq. 5: chi-square removed minus 2 per parameter).\n\n"
       << "| effect | score | score sd | fitted parameters | confirmed by simulation |\n"
       << "|---|---|---|---|---|\n";
    for (const RankedEffect& e : search->ranking) {
      std::string params;
      for (const auto& [name, v] : e.params) {
        if (!params.empty()) params += ", ";
        params += name;
        params += " = ";
        params += fmt_g(v, 3);
        params += " +- ";
        params += fmt_g(e.params_sd.at(name), 2);
      }
      for (const auto& [material, factors] : base_params(e.params))
        for (const auto& [factor, v] : factors) {
          params += "; ";
          params += material;
          params += " ";
          params += factor;
          params += " refitted to ";
          params += fmt_g(v, 3);
          params += " (calibrated ";
          params += fmt_g(experiments::get_parameter(cal.at(material).parameters, factor), 3);
          params += ")";
        }
      md << "| " << e.effect << " | " << fmt_g(e.score.score, 3) << " | "
         << fmt_g(e.score.score_sd, 3) << " | " << params << " | " << (e.confirmed ? "yes" : "no")
         << " |\n";
    }
    md << "\n| held-out group | gap before | gap after |\n|---|---|---|\n";
    for (std::size_t g = 0; g < search->held_out_before.size(); ++g)
      md << "| " << search->held_out_before[g].group << " | "
         << fmt_g(100.0 * search->held_out_before[g].gap, 3) << " % | "
         << fmt_g(100.0 * search->held_out_after[g].gap, 3) << " % |\n";
    md << "\n| calibration datum | gap before | gap after | significant after |\n"
       << "|---|---|---|---|\n";
    for (std::size_t g = 0; g < search->calibration_before.size(); ++g)
      md << "| " << search->calibration_before[g].group << " | "
         << fmt_g(100.0 * search->calibration_before[g].gap, 3) << " % | "
         << fmt_g(100.0 * search->calibration_after[g].gap, 3) << " % | "
         << (search->calibration_after[g].significant ? "yes" : "no") << " |\n";
  }
  if (ident) {
    md << "\n## Identifiability\n\n"
       << ident->sets << " parameter sets that fit the calibration data equally well (the "
       << "in-tolerance sample of u_input), each simulated at seed 1. Separation (Eq. 10): "
       << "sum over a measurement's observations of (sd over the sets / u)^2, u without "
       << "u_input; a measurement separates the sets above the chi-square "
       << fmt_g(100.0 * (1.0 - gap.alpha), 3) << " % quantile. The calibration is "
       << (ident->unique ? "**unique** for the held-out data (no held-out measurement separates "
                           "the sets)"
                         : "**not unique**: held-out measurements tell the sets apart")
       << (ident->best.empty()
               ? std::string(".")
               : "; the additional measurement that separates them best: **" + ident->best + "**.")
       << "\n\n| measurement | kind | n | separation | threshold | separates | calibration data "
          "| largest sd / u (where) |\n|---|---|---|---|---|---|---|---|\n";
    for (const MeasurementSeparation& x : ident->measurements)
      md << "| " << x.measurement << " | " << x.kind << " | " << x.observations << " | "
         << fmt_g(x.separation, 3) << " | " << fmt_g(x.threshold, 3) << " | "
         << (x.separates ? "yes" : "no") << " | " << (x.in_calibration ? "yes" : "no") << " | "
         << fmt_g(x.max_ratio, 3) << " (" << x.max_observation << ") |\n";
  }
  md << "\n## Observations\n\n| id | role | measured | predicted | u_meas | u_seed | u_num |\n"
     << "|---|---|---|---|---|---|---|\n";
  for (const Observation& x : all)
    md << "| " << x.id << " | "
       << (role_of(spec, x.id) == Role::calibrate ? "calibration" : "held out") << " | "
       << fmt_g(x.measured, 5) << " | " << fmt_g(x.predicted, 5) << " | " << fmt_g(x.u_meas, 3)
       << " | " << fmt_g(x.u_seed, 3) << " | " << fmt_g(x.u_num, 3) << " |\n";
  if (!notes.empty()) {
    md << "\n## Notes\n\n";
    for (const std::string& n : notes)
      md << "- " << n << "\n";
  }

  // Plots: E_f per depth segment at each tip speed (measured, predicted, the u_val band).
  fs::create_directories(o.out);
  md << "\n## Plots\n\n";
  for (const Ft4Condition& c : m.ft4) {
    LinePlot p;
    p.title = c.material + " at " + speed_text(c.tip_speed) + " mm/s: flow energy per segment";
    p.x_label = "depth below the surface [mm]";
    p.y_label = "E_f [mJ]";
    LineSeries meas{"measured", {}, true, false}, pred{"predicted", {}, true, false},
        lo{"predicted - u_val", {}, false, true}, hi{"predicted + u_val", {}, false, true};
    for (const Observation& x : all) {
      const ObservationId id = parse_id(x.id);
      if (id.kind != Observable::ft4_segment || id.subject != c.material ||
          id.tip_speed != c.tip_speed)
        continue;
      const double z = 0.5 * (id.depth_from_mm + id.depth_to_mm);
      const double u = std::sqrt(x.u_meas * x.u_meas + x.u_seed * x.u_seed + x.u_input * x.u_input +
                                 x.u_num * x.u_num);
      meas.points.emplace_back(z, x.measured);
      pred.points.emplace_back(z, x.predicted);
      lo.points.emplace_back(z, x.predicted - u);
      hi.points.emplace_back(z, x.predicted + u);
    }
    if (meas.points.empty()) continue;
    p.series = {meas, pred, lo, hi};
    const std::string file = "ef_" + c.material + "_" + speed_text(c.tip_speed) + ".svg";
    experiments::write_file_atomically((fs::path(o.out) / file).string(), svg_lines(p));
    md << "![" << p.title << "](" << file << ")\n\n";
  }
  for (const experiments::MixingExperiment* x : m.mixing) {
    LinePlot p;
    p.title = x->name + ": chroma RSD over time";
    p.x_label = "mixing time [s]";
    p.y_label = "RSD of chroma";
    LineSeries meas{"measured", {}, true, false}, pred{"predicted", {}, true, false};
    for (const Observation& ob : all) {
      const ObservationId id = parse_id(ob.id);
      if (id.kind != Observable::rsd || id.subject != x->name) continue;
      meas.points.emplace_back(id.time_s, ob.measured);
      pred.points.emplace_back(id.time_s, ob.predicted);
    }
    if (meas.points.empty()) continue;
    p.series = {meas, pred};
    const std::string file = "rsd_" + x->name + ".svg";
    experiments::write_file_atomically((fs::path(o.out) / file).string(), svg_lines(p));
    md << "![" << p.title << "](" << file << ")\n\n";
  }
  r.report = md.str();
  experiments::write_file_atomically((fs::path(o.out) / "diagnosis.json").string(),
                                     r.diagnosis.dump(2) + "\n");
  experiments::write_file_atomically((fs::path(o.out) / "report.md").string(), r.report);

  r.summary.push_back("data (" + o.data + "):");
  for (const std::string& line : provenance)
    r.summary.push_back("  " + line);
  for (const auto& [name, c] : cal)
    r.summary.push_back("calibration of " + name + ": " + c.source);
  // Part 1's answer, then the diagnosis's (diagnosis.json "verdict"), which part 2 may change.
  r.summary.push_back("part 1: " + gap.verdict + " (chi2 " + fmt_g(gap.chi2, 4) + " on " +
                      std::to_string(gap.dof) +
                      " held-out observations, p = " + fmt_g(gap.p_global, 3) + ")");
  r.summary.push_back("verdict: " + verdict +
                      (search && !search->selection.selected.empty()
                           ? " by " + join(search->selection.selected)
                           : std::string()) +
                      (search && !search->verdict.remaining.empty()
                           ? "; remaining: " + join(search->verdict.remaining)
                           : std::string()));
  {
    std::vector<std::string> loud;
    for (const BlockTest& b : gap.blocks)
      if (b.significant)
        loud.push_back(b.block + " (chi2 " + fmt_g(b.chi2, 4) + " on " + std::to_string(b.dof) +
                       ", p = " + fmt_g(b.p, 3) + ")");
    if (!loud.empty()) r.summary.push_back("significant by experiment (Eq. 3b): " + join(loud));
  }
  for (const GroupGap& g : gap.groups)
    r.summary.push_back(g.group + ": gap " + fmt_g(100.0 * g.gap, 3) + " %, u_val " +
                        fmt_g(100.0 * g.u_val, 3) + " %, z " + fmt_g(g.z, 3) +
                        (g.significant ? " (significant)" : ""));
  if (ident)
    r.summary.push_back(
        std::string("identifiability: ") +
        (ident->unique ? "the in-tolerance sets predict the held-out data alike"
                       : "the in-tolerance sets predict the held-out data differently") +
        (ident->best.empty() ? std::string() : "; best separated by " + ident->best));
  for (const std::string& n : notes)
    r.summary.push_back("note: " + n);
  return r;
}

} // namespace demcal::diagnosis
