#pragma once
// The FT4 Basic Flow Energy test behind the calibration loop's Simulator interface
// (calibration/simulator.hpp): campaign parameters (the seven factors of the seed's Table 4a, by
// name) override a base parameter set (a material's defaults or a parameter file), and each run
// returns E_T [mJ] and the split bed's bulk density [kg/m^3], with E_c(z) as the curve "E_c".
#include <memory>
#include <span>

#include "demcal/calibration/simulator.hpp"
#include "demcal/experiments/ft4.hpp"

namespace demcal::experiments {

class Ft4Simulator final : public calibration::Simulator {
public:
  Ft4Simulator(Ft4Options options, Ft4Parameters base);
  /// {"kind": "ft4", "material": NAME, "params": FILE (optional base set), "fidelity": "quick",
  ///  "tip_speed_mm_s": 100, "conditioning": false, "split": "delete"|"sweep", "fill": N,
  ///  "threads": N}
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

private:
  Ft4Options options_;
  Ft4Parameters base_; // at options_.preset
};

/// The simulator kinds experiments/ adds to the registry: "ft4".
std::span<const calibration::SimulatorKind> simulator_kinds();

} // namespace demcal::experiments
