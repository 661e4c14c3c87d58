#pragma once
// `demcal calibrate` on the FT4 (docs/calibrate.md): the measured targets of a material and the
// campaign over the seven factors of the seed's Table 4a that matches them. The campaign itself
// is the calibration loop's (calibration/campaign.hpp), driven through the "ft4" simulator.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "demcal/calibration/simulator.hpp"
#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/materials.hpp"

namespace demcal::experiments {

/// What calibrate matches, with where each number comes from.
struct Ft4Measurements {
  std::string file;       // the file the numbers were read from
  std::string name;       // the material the data is for
  int schema_version = 1; // of that file
  bool versioned = false; // the file carries "format" and "schema_version"
  double tip_speed = 0.1; // [m/s]
  double E_T_mJ = 0.0;    // mean over the repeats at tip_speed
  std::size_t repeats = 0;
  std::vector<Ft4BfeResult> tests; // the repeats at tip_speed, each with its source
  double E_T_cv = 0.0; // coefficient of variation of the repeats (0 with one and none stated)
  bool E_T_cv_stated = false; // the file states the CV (else computed from the repeats)
  std::string E_T_cv_source;
  std::string E_T_source; // the first repeat's
  bool has_bulk_density = false;
  double bulk_density = 0.0; // [kg/m^3], split bed
  std::string bulk_density_source;
  calibration::Curve Ec; // (depth_mm, E_c mJ) when the data has it
  std::string Ec_source;
};

/// The targets in a validated material file at a tip speed [mm/s]: the mean E_T of the repeats,
/// their CV (as stated, else computed), the first E_c(z) curve, the bulk density. InputError
/// naming the file and the JSON path when there is no E_T at that tip speed.
Ft4Measurements ft4_targets(const MaterialData& data, double tip_speed_mm_s = 100.0);

/// Reads the "measurements" object of a material file (docs/datasets.md):
///   {"ft4_bfe": [{"test": 1, "tip_speed_mm_s": 100, "repeat": 1, "E_T_mJ": X, "cv_percent": C,
///    "Ec_curve": [[z_mm, Ec_mJ], ...], "source": "..."}, ...],
///    "bulk_density_kg_m3": {"value": X, "source": "..."}}
/// validated like any material file, then ft4_targets.
Ft4Measurements read_ft4_measurements(const nlohmann::json& doc, const std::string& file,
                                      double tip_speed_mm_s = 100.0);

/// The targets of `demcal calibrate --material NAME [--data FILE|DIR]`: the material's own file,
/// or the material file named NAME in the dataset at `data_path` (a material file, or a directory
/// of material and mixing files, all validated).
Ft4Measurements calibration_targets(const MaterialFile& material,
                                    const std::optional<std::string>& data_path,
                                    double tip_speed_mm_s = 100.0);

struct CalibrateSettings {
  std::string fidelity = "quick";
  std::string design = "pb12";
  std::string surrogate = "linear";
  std::string optimizer = "cobyla";
  int refine = 3;
  double tolerance_percent = 3.0;
  std::int64_t seed = 1;
  bool bulk_density_target = true; // match the split bed's bulk density as well as E_T
  /// The test's stroke [mm]: the data's (70 for the instrument; shorter only for data
  /// synthesised with the same stroke, as diagnose --stroke).
  double stroke_mm = 70.0;
  /// FT4 tests per point, at seeds seed .. seed + replicates - 1: the surrogates are fitted to
  /// every one and the verification uses the mean of the optimum's, which is what a preset whose
  /// seed-to-seed scatter exceeds the tolerance needs (micro: CV 5 %, docs/calibrate.md).
  int replicates = 1;
  /// FT4 tests per verification point (0: `replicates`): the verified E_T is their mean, so a
  /// preset whose seed scatter is comparable to the tolerance can verify without replicating the
  /// whole design (the campaign's `verify_replicates`).
  int verify_replicates = 0;
};

/// The campaign document (the format of `demcal campaigns run --config`, docs/calibration.md):
/// simulator "ft4" at the fidelity, the material's calibration ranges (f0 and surface_energy
/// rescaled to the fidelity's particle size), E_T and bulk density as targets.
nlohmann::json ft4_campaign_document(const MaterialFile& material, const Ft4Measurements& data,
                                     const CalibrateSettings& settings);

/// The "data" object of a calibration campaign document (calibration/config.cpp): the targets
/// as the campaign uses them and the provenance lines, named "<material> FT4 targets <hash>".
nlohmann::json ft4_targets_dataset(const MaterialFile& material, const Ft4Measurements& data,
                                   const nlohmann::json& targets);

/// Provenance lines for the report and the terminal: where every number used comes from.
std::vector<std::string> provenance(const MaterialFile& material, const Ft4Measurements& data);

} // namespace demcal::experiments
