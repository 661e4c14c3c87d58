#pragma once
// Material files: experiments/data/materials/<NAME>.json (docs/ft4.md, "Materials"). Each holds
// the powder's identity and what the seed paper states about it, with a "source" for every number,
// a default DEM parameter set (a plausible starting point, not a calibration) and the calibration
// ranges of the seven factors, and the measurements (docs/datasets.md: the versioned schema; the
// identity, facts and measurements are validated by dataset.hpp).
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/ft4_parameters.hpp"

namespace demcal::experiments {

struct MaterialFile {
  std::string name;
  std::string file; // where it was read from
  nlohmann::json json;
  Ft4Parameters defaults;
  std::string ranges_preset;                               // preset the ranges belong to
  std::map<std::string, std::pair<double, double>> ranges; // factor -> [lo, hi]
  std::string ranges_source;
  MaterialData data; // identity, facts and measurements
};

/// Directory of the bundled data: $DEMCAL_DATA_DIR if set, else the source tree's
/// experiments/data when it exists, else the installed share/demcal.
std::string data_directory();
/// Names of the bundled materials (file stems), sorted.
std::vector<std::string> material_names();
/// Reads a bundled material by name; InputError listing the known names when unknown.
MaterialFile load_material(const std::string& name);
/// Reads a material file from a path (validated; errors name the file and the JSON path).
MaterialFile read_material_file(const std::string& path);
/// The same from a parsed document; `file` names it in messages.
MaterialFile material_from_json(const nlohmann::json& doc, const std::string& file);

} // namespace demcal::experiments
