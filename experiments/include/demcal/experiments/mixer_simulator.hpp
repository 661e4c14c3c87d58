#pragma once
// The paddle mixer (mixer.hpp, docs/mixer.md) behind the calibration loop's Simulator interface
// (calibration/simulator.hpp; docs/calibration.md, "The mixer simulator"): a described mixing
// experiment (dataset.hpp) run from its lateral fill with a parameter set per powder. Campaign
// parameters `<material>.<name>` override one powder's set, `effect.<effect>.<param>` switch an
// effect of the library on; each run returns the fill level and, per reported stop, the chroma
// RSD (seed Eq. 21), the lattice RSDs (Eq. 19) and every scoop's chroma (Eq. 20) and
// concentration, with the chroma RSD against mixing time as the curve "rsd_chroma".
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "demcal/calibration/simulator.hpp"
#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/effect_set.hpp"
#include "demcal/experiments/ft4_parameters.hpp"
#include "demcal/experiments/mixer.hpp"
#include "demcal/experiments/mixing_setup.hpp"

namespace demcal::experiments {

class MixerSimulator final : public calibration::Simulator {
public:
  /// `bases`: a parameter set per material of the experiment, rescaled here to the FT4 preset of
  /// the preset's name (the scale at which the ft4 simulator and a calibrated parameter file give
  /// f0 and the surface energy; run_mixer rescales it on to the mixer's particles). `stops`: the
  /// mixing times reported [s], strictly increasing in [0, 3600], at least one > 0 (0: the sample
  /// after the fill). `effects`: switched on in every run. InputError for unusable input.
  MixerSimulator(MixingExperiment experiment, std::map<std::string, Ft4Parameters> bases,
                 std::string preset, std::vector<double> stops, EffectSet effects = {},
                 CrossRule cross_rule = CrossRule::average, int threads = 1);
  /// {"kind": "mixer", "experiment": NAME|FILE, "fidelity": "quick", "stops_s": [..] (default:
  ///  the experiment's stop times), "materials": {"P_5": {"params": FILE}} (default: each
  ///  material's bundled defaults), "effects": {...}, "cross_rule": "average", "threads": N}
  static std::unique_ptr<calibration::Simulator> from_json(const JsonNode& node);

  std::string kind() const override { return "mixer"; }
  std::string fidelity() const override { return run_.options.preset; }
  /// "A+B": the powders' materials, A (the low-x side) first.
  std::string material() const override { return run_.a.name + "+" + run_.b.name; }
  nlohmann::json configuration() const override;
  /// fill_level, then per stop t (fmt_g(t, 6)): rsd_chroma@<t>s, rsd_whole@<t>s,
  /// rsd_central@<t>s, chroma@<t>s/p<k> and concentration@<t>s/p<k> for k = 1..points.
  std::vector<std::string> responses() const override;
  void validate(const calibration::Parameters& parameters) const override;
  /// Also the curves scoop_count@<t>s/p<k> and scoop_count_a@<t>s/p<k>: each scoop's depth
  /// profile (mixer_observables.hpp), points (depth [mm], cumulative particle count).
  calibration::SimulationResult run(const calibration::Parameters& parameters,
                                    std::int64_t seed) const override;
  /// From a stored run's scoop depth profiles: the scoops at this simulator's scoop depth and
  /// colour model (the sampling_depth and chroma_nonlinearity effects), every other response as
  /// stored. nullopt when a profile is missing (a run stored before profiles were) or the depth is
  /// not one of the profile's (kScoopProfileBinMm steps to 80 mm).
  std::optional<calibration::SimulationResult>
  remeasure(const calibration::Parameters& parameters, const std::map<std::string, double>& scalars,
            const std::map<std::string, calibration::Curve>& curves) const override;

  const MixingExperiment& experiment() const { return experiment_; }
  /// The base sets by material, at the FT4 preset of the preset's name.
  const std::map<std::string, Ft4Parameters>& bases() const { return bases_; }
  const std::vector<double>& stops() const { return stops_; }
  /// What a campaign point simulates: the base run with the fixed and the point's effects
  /// switched on, the point's values in the powders' sets, and the seed.
  MixingRun run_for(const calibration::Parameters& parameters, std::int64_t seed) const;

private:
  MixingExperiment experiment_;
  std::map<std::string, Ft4Parameters> bases_;
  std::vector<double> stops_;
  MixingRun run_; // the base run: fixed effects, cross rule and threads set
  std::size_t points_ = 0;
};

} // namespace demcal::experiments
