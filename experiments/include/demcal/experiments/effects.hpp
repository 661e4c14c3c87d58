#pragma once
// The effect library (docs/effects.md): named, parameterised modifications of the physics or of
// the measurement that the calibrated model leaves out, switchable in any FT4 or mixer
// simulation. The diagnosis (issue 11) adds candidates to a calibrated model to find which one
// closes a sim-to-real gap; `demcal synth` switches them on in a truth model whose data the
// diagnosis must explain without being told.
//
// One registration table (LAMMPS style): effect_library() lists every effect, one file each in
// experiments/src/effects/. An effect edits the options and parameter sets of a run before it
// starts (the engine sees only ordinary setups), so the hot loops never test for an effect.
// Truth-only perturbations (instrument errors: a paddle-angle, a shaft-speed, a blade-twist
// error) live in the same table but are never diagnosis candidates: they test the "not
// explained" answer.
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "demcal/experiments/effect_set.hpp"
#include "demcal/experiments/ft4.hpp"
#include "demcal/experiments/mixer.hpp"

namespace demcal {
class JsonNode;
}

namespace demcal::experiments {

enum class EffectRole { candidate, truth_only };
const char* to_string(EffectRole r);

/// One parameter of an effect: its unit, default and plausible range (closed).
struct EffectParameter {
  std::string name;
  std::string unit; // "1" for dimensionless
  double default_value = 0.0;
  double lo = 0.0, hi = 0.0;
  std::string meaning;
};

using EffectValues = std::map<std::string, double>;
using Ft4EffectFn = std::function<void(const EffectValues&, Ft4Options&, Ft4Parameters&)>;
using MixerEffectFn =
    std::function<void(const EffectValues&, MixerOptions&, Ft4Parameters&, Ft4Parameters&)>;

struct EffectDefinition {
  std::string name;
  EffectRole role = EffectRole::candidate;
  std::string represents; // what it stands for in the real process
  /// Changes only the measurement model, not the particles' motion: a run's snapshots can be
  /// re-measured with it without new simulation.
  bool measurement_only = false;
  std::vector<EffectParameter> params;
  /// Factors of the base parameter set (ft4_factor_names()) whose effect on the observables
  /// overlaps with this effect's: a calibration without the effect has pushed them to
  /// compensate for it, so the diagnosis refits them together with the effect's parameters
  /// (docs/diagnosis.md, "Searching the effects"). Empty: the effect leaves what the calibration
  /// data constrain unchanged, or acts on the measurement only.
  std::vector<std::string> interacts_with;
  /// Edits of an FT4 run and of a mixer run (the parameter sets as given, before the rescaling to
  /// the preset); empty: the effect does not touch that experiment. InputError when the run
  /// cannot carry the effect.
  Ft4EffectFn ft4;
  MixerEffectFn mixer;
};

/// The registration table, in application order.
const std::vector<EffectDefinition>& effect_library();
/// InputError listing the known names when `name` is not one.
const EffectDefinition& find_effect(const std::string& name);
std::vector<std::string> effect_names(EffectRole role);

/// The effect's values with defaults filled in; InputError naming `where`, the parameter and its
/// range for an unknown parameter or a value outside the range.
EffectValues effect_values(const EffectSpec& spec, const std::string& where);
/// Unknown names, duplicates, unknown parameters and values out of range: InputError.
void validate(const EffectSet& set, const std::string& where);
/// Defaults filled in, in registration order (what a run's identity records).
EffectSet canonical(const EffectSet& set);

/// Reads {"name": {"param": value, ...}, ...} (an empty object per effect takes its defaults);
/// InputError naming the file, the JSON path and the allowed names or range.
EffectSet parse_effects(const JsonNode& node);
/// The canonical set as the object parse_effects reads.
nlohmann::json to_json(const EffectSet& set);

/// Applies the set (in registration order) to a run's options and parameter sets; the options'
/// own `effects` are not read. Validates first.
void apply_effects(const EffectSet& set, Ft4Options& options, Ft4Parameters& params);
void apply_effects(const EffectSet& set, MixerOptions& options, Ft4Parameters& a, Ft4Parameters& b);

/// A Markdown table of the library (name, role, experiments, parameters with units and ranges),
/// the reference of docs/effects.md.
std::string effect_table_markdown();

} // namespace demcal::experiments
