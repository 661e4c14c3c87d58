#pragma once
// Measured datasets (docs/datasets.md): material files (identity, provenance, FT4 Basic Flow
// Energy results, split-bed bulk density) and mixing experiment files (powder pair, fill, shaft
// speed, colorimeter readings at the sampling points per stop). Both are versioned ("format",
// "schema_version") and validated with JSON-path errors, and every number carries the "source" it
// came from, because the seed's own numbers are lost (NOTES.md section 1) and a dataset that does
// not say where a number comes from cannot be told apart from an example.
#include <array>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "demcal/util/json_input.hpp"

namespace demcal::experiments {

/// The newest schema this build reads and the one it writes.
inline constexpr int kDatasetSchemaVersion = 1;
inline constexpr const char* kMaterialFormat = "demcal-material";
inline constexpr const char* kMixingFormat = "demcal-mixing";
/// Several documents of either kind in one file (what `demcal synth --out FILE.json` writes):
/// {"format": "demcal-dataset", "schema_version": 1, "documents": [...]}.
inline constexpr const char* kDatasetBundleFormat = "demcal-dataset";

struct SourcedNumber {
  double value = 0.0;
  std::string source;
  bool operator==(const SourcedNumber&) const = default;
};

/// CIELAB colour of a pure powder (`facts.colour_cielab`), what the mixer's measurement model
/// mixes channel by channel.
struct CielabColour {
  double L = 0.0, a = 0.0, b = 0.0;
  std::string source;
  bool operator==(const CielabColour&) const = default;
};

/// One FT4 Basic Flow Energy test.
struct Ft4BfeResult {
  std::optional<long long> test; // position in the instrument's test sequence (1-based)
  double tip_speed_mm_s = 0.0;
  long long repeat = 0; // 1-based repeat index among the tests at this tip speed
  double E_T_mJ = 0.0;
  std::optional<double> cv_percent;                // the repeats' CV as the instrument reported it
  std::vector<std::pair<double, double>> Ec_curve; // (depth below the surface mm, E_c mJ)
  std::string source;
  bool operator==(const Ft4BfeResult&) const = default;
};

/// The "measurements" object of a material file.
struct MaterialMeasurements {
  std::vector<Ft4BfeResult> ft4_bfe;
  std::optional<SourcedNumber> bulk_density_kg_m3; // split bed
  bool operator==(const MaterialMeasurements&) const = default;
};

/// A material file as data: identity, provenance and measurements. The DEM parameter set and the
/// calibration ranges are the material loader's (materials.hpp); a data file may omit them.
struct MaterialData {
  std::string file;
  int schema_version = kDatasetSchemaVersion;
  bool versioned = false; // carries "format" and "schema_version"
  std::string name;
  std::string description;
  std::string source;
  std::optional<CielabColour> colour;
  bool has_measurements = false;
  MaterialMeasurements measurements;
  nlohmann::json json;
};

struct MixingPowder {
  std::string material; // a material name such as P_32
  double mass_g = 0.0;
  std::string side; // "low_x" or "high_x": where the lateral fill puts it; empty when unstated
  std::string source;
  bool operator==(const MixingPowder&) const = default;
};

struct SamplingPoint {
  int point = 0;                       // 1-based
  std::array<double, 3> position_mm{}; // in the frame of the file's "sampling_points.frame"
  bool operator==(const SamplingPoint&) const = default;
};

struct LabReading {
  int point = 0;
  double L = 0.0, a = 0.0, b = 0.0;
  bool operator==(const LabReading&) const = default;
};

/// The colorimeter readings of one stop of the mixer, one per sampling point in point order.
struct MixingStop {
  double time_s = 0.0; // mixing time at the stop
  std::vector<LabReading> readings;
  std::string source;
  bool operator==(const MixingStop&) const = default;
};

struct MixingExperiment {
  std::string file;
  int schema_version = kDatasetSchemaVersion;
  std::string name;
  std::string description;
  std::string source;
  std::string mixer;
  std::vector<MixingPowder> powders; // exactly two
  SourcedNumber fill_level_percent;
  SourcedNumber shaft_speed_rpm;
  std::optional<SourcedNumber> sampling_depth_mm;
  std::string sampling_frame;
  std::string sampling_source;
  std::vector<SamplingPoint> sampling_points; // points 1..N in order
  std::vector<MixingStop> stops;              // strictly increasing time
  nlohmann::json json;
};

enum class DatasetKind { material, mixing };

/// The kind of a parsed file from its "format" (a file without one is a material file of the
/// format that predates the version field). InputError naming /format when it is neither.
DatasetKind dataset_kind(const nlohmann::json& doc, const std::string& file);

/// Validates a material file's identity, facts and measurements (not its DEM parameters).
MaterialData parse_material_data(const nlohmann::json& doc, const std::string& file);
/// Validates the "measurements" object.
MaterialMeasurements parse_measurements(const JsonNode& node);
/// Validates a mixing experiment file; `require_stops` false accepts a file without readings (the
/// description of an experiment that `demcal import mixing` fills in).
MixingExperiment parse_mixing_experiment(const nlohmann::json& doc, const std::string& file,
                                         bool require_stops = true);

/// Canonical JSON of the parts a CSV import replaces (the key order of docs/datasets.md; integral
/// numbers as integers), so that an import of an export is identical to the file it came from.
nlohmann::ordered_json measurements_to_json(const MaterialMeasurements& m);
nlohmann::ordered_json stops_to_json(const std::vector<MixingStop>& stops);
/// A number as JSON: integral values as integers.
nlohmann::ordered_json json_number(double v);

/// Every file of a dataset: one file of either kind, a bundle of documents, or a directory of
/// them (searched recursively for *.json, in path order). Every file is validated before any is
/// used.
struct Dataset {
  std::string path;
  std::vector<MaterialData> materials;
  std::vector<MixingExperiment> mixing;
  /// The material file named `name`; InputError when the dataset has none or several.
  const MaterialData& material(const std::string& name) const;
  /// The mixing experiment named `name`; InputError when the dataset has none or several.
  const MixingExperiment& mixing_experiment(const std::string& name) const;
};
Dataset load_dataset(const std::string& path);

/// Names of the bundled mixing experiments (data_directory()/mixing), sorted.
std::vector<std::string> mixing_names();
/// A mixing experiment from a file path, or else the bundled one of that name; InputError listing
/// the bundled names when it is neither.
MixingExperiment find_mixing_experiment(const std::string& file_or_name, bool require_stops = true);

/// One line per number of the file with where it comes from.
std::vector<std::string> provenance_lines(const MaterialData& material);
std::vector<std::string> provenance_lines(const MixingExperiment& experiment);

/// Writes text to `path` through a temporary file in the same directory and a rename, so that a
/// reader never sees a half-written file; InputError naming the path when it cannot be written.
void write_file_atomically(const std::string& path, const std::string& text);

} // namespace demcal::experiments
