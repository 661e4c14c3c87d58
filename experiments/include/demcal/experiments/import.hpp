#pragma once
// CSV import and export of measured datasets (docs/datasets.md, "CSV import and export"): the
// plain CSV an FT4 exports (one row per test, or depth-resolved curves of E_c or of force and
// torque) and colorimeter readings of mixing stops, with column mapping and unit checks. Every
// row is checked before anything is returned, so a bad row (reported with its line number) leaves
// nothing written. The exports write the same layout back, so that an import of an export
// reproduces the dataset exactly.
#include <map>
#include <string>
#include <vector>

#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/materials.hpp"

namespace demcal::experiments {

/// A parsed CSV file (RFC 4180: quoted fields may hold commas, doubled quotes and line breaks).
struct CsvTable {
  std::string file;
  std::vector<std::string> header;
  long header_line = 1;
  std::vector<std::vector<std::string>> rows; // blank rows dropped
  std::vector<long> lines;                    // the line each row starts on
};
CsvTable parse_csv(const std::string& text, const std::string& file);
/// InputError naming the file when it cannot be read or has no header.
CsvTable read_csv(const std::string& file);
/// A cell as CSV: quoted when it holds a comma, a quote, a line break or edge blanks.
std::string csv_field(const std::string& cell);

/// `--columns MAP`: "field=Header,field=Header" (a field's header text, unit suffix optional).
using ColumnMap = std::map<std::string, std::string>;
/// InputError naming an unknown field (listing `fields`) or a malformed pair.
ColumnMap parse_column_map(const std::string& text, const std::vector<std::string>& fields);
/// The fields a column of an FT4 or mixing CSV can be mapped to.
const std::vector<std::string>& ft4_csv_fields();
const std::vector<std::string>& mixing_csv_fields();

struct CsvImportOptions {
  ColumnMap columns;  // field -> header, overriding the default names
  std::string source; // for rows without a source cell; empty: the file and its line numbers
};

struct Ft4CsvImport {
  MaterialMeasurements measurements;
  bool curves = false;                      // depth-resolved layout
  std::size_t rows = 0;                     // data rows read
  std::vector<std::string> ignored_columns; // header cells no field maps to
};
/// InputError "FILE: line N: ..." on the first bad row or header cell.
Ft4CsvImport import_ft4_csv(const CsvTable& csv, const CsvImportOptions& options);
/// The material file of `material` with its measurements replaced by `m`, at the current schema
/// (its other keys and their order kept), validated, as the text `demcal import ft4` writes.
std::string ft4_material_document(const MaterialFile& material, const MaterialMeasurements& m);
/// The measurements as an FT4 CSV of the layout import_ft4_csv reads (depth-resolved when a test
/// has an E_c(z) curve); InputError naming `file` when there is no FT4 result to export.
std::string export_ft4_csv(const MaterialMeasurements& m, const std::string& file);

struct MixingCsvImport {
  std::vector<MixingStop> stops;
  std::size_t rows = 0;
  std::vector<std::string> ignored_columns;
};
/// Readings of `experiment`'s sampling points, one row per point and stop.
MixingCsvImport import_mixing_csv(const CsvTable& csv, const MixingExperiment& experiment,
                                  const CsvImportOptions& options);
/// The experiment's file with its stops replaced, validated, as `demcal import mixing` writes it.
std::string mixing_document(const MixingExperiment& experiment,
                            const std::vector<MixingStop>& stops);
/// The experiment's stops as the CSV import_mixing_csv reads.
std::string export_mixing_csv(const MixingExperiment& experiment);

} // namespace demcal::experiments
