#pragma once
// The FT4 Basic Flow Energy test behind the calibration loop's Simulator interface
// (calibration/simulator.hpp): campaign parameters (the seven factors of the seed's Table 4a, by
// name) override a base parameter set (a material's defaults or a parameter file), and each run
// returns E_T [mJ] and the split bed's bulk density [kg/m^3], with E_c(z) as the curve "E_c".
// Effects of the library (effects.hpp) can be switched on in every run ("effects") or by a
// campaign parameter effect.<effect>.<param>, which varies that effect parameter as a factor.
#include <memory>
#include <span>
#include <string>

#include "demcal/calibration/simulator.hpp"
#include "demcal/experiments/effect_set.hpp"
#include "demcal/experiments/ft4.hpp"

namespace demcal::experiments {

class Ft4Simulator final : public calibration::Simulator {
public:
  /// options.effects: switched on in every run.
  Ft4Simulator(Ft4Options options, Ft4Parameters base);
  /// {"kind": "ft4", "material": NAME, "params": FILE (optional base set), "fidelity": "quick",
  ///  "tip_speed_mm_s": 100, "stroke_mm": 70, "conditioning": false, "split": "delete"|"sweep",
  ///  "fill": N, "effects": {...}, "threads": N}
  static std::unique_ptr<calibration::Simulator> from_json(const JsonNode& node);

  std::string kind() const override { return "ft4"; }
  std::string fidelity() const override { return options_.preset; }
  std::string material() const override { return base_.material; }
  nlohmann::json configuration() const override;
  std::vector<std::string> responses() const override { return {"E_T", "bulk_density"}; }
  void validate(const calibration::Parameters& parameters) const override;
  calibration::SimulationResult run(const calibration::Parameters& parameters,
                                    std::int64_t seed) const override;

  const Ft4Options& options() const { return options_; }
  const Ft4Parameters& base() const { return base_; }
  /// The parameter set a run uses: the base (rescaled to the preset) with the campaign values.
  Ft4Parameters parameters_for(const calibration::Parameters& parameters) const;
  /// The effects a run switches on: the fixed ones with the campaign's effect parameters.
  EffectSet effects_for(const calibration::Parameters& parameters) const;

private:
  Ft4Options options_;
  Ft4Parameters base_; // at options_.preset
};

/// The experiments an effect of the library can act on (its FT4 and mixer edits).
enum class EffectTarget { ft4, mixer };
const char* to_string(EffectTarget t);
/// Whether the effect (a library name) edits runs of that experiment.
bool effect_acts_on(const std::string& effect, EffectTarget target);

/// A campaign parameter named effect.<effect>.<param> (docs/calibration.md).
bool is_effect_parameter(const std::string& name);
/// The fixed set with the campaign's effect.<effect>.<param> values switched on: a value replaces
/// the fixed one of the same parameter, the effect's other parameters keep the fixed values or
/// the defaults. InputError naming the campaign parameter for a malformed name, an unknown effect
/// or parameter, a value outside the parameter's range, or an effect that does not act on
/// `target`.
EffectSet effects_with_parameters(const EffectSet& fixed, const calibration::Parameters& parameters,
                                  EffectTarget target);

/// The simulator kinds experiments/ adds to the registry: "ft4" and "mixer".
std::span<const calibration::SimulatorKind> simulator_kinds();

} // namespace demcal::experiments
