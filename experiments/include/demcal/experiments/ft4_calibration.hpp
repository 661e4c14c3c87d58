#pragma once
// `demcal calibrate` on the FT4 (docs/calibrate.md): the measured targets of a material and the
// campaign over the seven factors of the seed's Table 4a that matches them. The campaign itself
// is the calibration loop's (calibration/campaign.hpp), driven through the "ft4" simulator.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "demcal/calibration/simulator.hpp"
#include "demcal/experiments/materials.hpp"

namespace demcal::experiments {

/// What calibrate matches, with where each number comes from.
struct Ft4Measurements {
  std::string file;       // the file the numbers were read from
  double tip_speed = 0.1; // [m/s]
  double E_T_mJ = 0.0;    // mean over the repeats at tip_speed
  std::size_t repeats = 0;
  double E_T_cv = 0.0; // coefficient of variation of the repeats (0 with one)
  std::string E_T_source;
  bool has_bulk_density = false;
  double bulk_density = 0.0; // [kg/m^3], split bed
  std::string bulk_density_source;
  calibration::Curve Ec; // (depth_mm, E_c mJ) when the data has it
  std::string Ec_source;
};

/// Reads the "measurements" object of a material or dataset file:
///   {"ft4_bfe": [{"tip_speed_mm_s": 100, "repeat": 1, "E_T_mJ": X, "Ec_curve": [[z_mm, Ec_mJ],
///    ...], "source": "..."}, ...], "bulk_density_kg_m3": {"value": X, "source": "..."}}
/// InputError naming the file and the JSON path when the target at the tip speed is missing.
Ft4Measurements read_ft4_measurements(const nlohmann::json& doc, const std::string& file,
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
};

/// The campaign document (the format of `demcal campaigns run --config`, docs/calibration.md):
/// simulator "ft4" at the fidelity, the material's calibration ranges (f0 and surface_energy
/// rescaled to the fidelity's particle size), E_T and bulk density as targets.
nlohmann::json ft4_campaign_document(const MaterialFile& material, const Ft4Measurements& data,
                                     const CalibrateSettings& settings);

/// Provenance lines for the report and the terminal: where every number used comes from.
std::vector<std::string> provenance(const MaterialFile& material, const Ft4Measurements& data);

} // namespace demcal::experiments
