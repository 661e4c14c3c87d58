// demcal import ft4 --csv FILE --material NAME [--columns MAP] [--source TEXT] [--out FILE]
// demcal import mixing --csv FILE --experiment FILE|NAME [--columns MAP] [--source TEXT]
//   [--out FILE]
// demcal export ft4 --material NAME [--data FILE|DIR] [--out FILE.csv]
// demcal export mixing --experiment FILE|NAME [--data FILE|DIR] [--out FILE.csv]
// Measured data between the CSV a lab's instrument writes and demcal's dataset files
// (experiments/import.hpp, docs/datasets.md); both directions live here because each is the
// other's round trip. Parsing, wiring and printing only.
#ifdef DEMCAL_HAVE_EXPERIMENTS
#include <cstdio>
#include <string>

#include "commands.hpp"
#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/import.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/util/error.hpp"

namespace demcal::cli {

namespace {

// The command table's usage (commands.cpp), the one `demcal import --help` prints.
const std::string kImportUsage = usage_line("import");
// The command table's usage (commands.cpp), the one `demcal export --help` prints.
const std::string kExportUsage = usage_line("export");

/// The document to --out (a summary on stdout) or, without --out, to stdout (the summary on
/// stderr, so that stdout stays the document alone).
void emit(const std::optional<std::string>& out, const std::string& text,
          const std::string& summary, const std::vector<std::string>& details) {
  std::FILE* info = out ? stdout : stderr;
  if (out) experiments::write_file_atomically(*out, text);
  std::fprintf(info, "%s%s\n", summary.c_str(), out ? (" -> " + *out).c_str() : "");
  for (const std::string& line : details)
    std::fprintf(info, "  %s\n", line.c_str());
  if (!out) std::fputs(text.c_str(), stdout);
}

std::vector<std::string> ignored_note(const std::vector<std::string>& ignored) {
  if (ignored.empty()) return {};
  std::string list;
  for (const std::string& c : ignored)
    list += (list.empty() ? "\"" : ", \"") + c + "\"";
  return {"ignored columns (no field maps to them): " + list};
}

int import_ft4(Args& args) {
  const auto csv = args.value("--csv");
  const auto material = args.value("--material");
  const auto columns = args.value("--columns");
  const auto source = args.value("--source");
  const auto out = args.value("--out");
  args.finish();
  if (!csv || !material)
    throw InputError(std::string("import ft4 needs --csv FILE and --material NAME; usage: ") +
                     kImportUsage);
  const experiments::MaterialFile m = experiments::load_material(*material);
  experiments::CsvImportOptions opt;
  if (columns) opt.columns = experiments::parse_column_map(*columns, experiments::ft4_csv_fields());
  opt.source = source.value_or("");
  const experiments::Ft4CsvImport imp =
      experiments::import_ft4_csv(experiments::read_csv(*csv), opt);
  const std::string text = experiments::ft4_material_document(m, imp.measurements);
  experiments::MaterialData data = m.data;
  data.measurements = imp.measurements;
  std::vector<std::string> details = ignored_note(imp.ignored_columns);
  for (const std::string& line : experiments::provenance_lines(data))
    if (line.rfind("FT4 BFE", 0) == 0 || line.rfind("split-bed", 0) == 0) details.push_back(line);
  emit(out, text,
       "imported " + std::to_string(imp.measurements.ft4_bfe.size()) + " FT4 test(s) of " + m.name +
           " from " + std::to_string(imp.rows) + " row(s) of " + *csv + " (" +
           (imp.curves ? "depth-resolved" : "one row per test") + ")",
       details);
  return 0;
}

int import_mixing(Args& args) {
  const auto csv = args.value("--csv");
  const auto experiment = args.value("--experiment");
  const auto columns = args.value("--columns");
  const auto source = args.value("--source");
  const auto out = args.value("--out");
  args.finish();
  if (!csv || !experiment)
    throw InputError(
        std::string("import mixing needs --csv FILE and --experiment FILE|NAME; usage: ") +
        kImportUsage);
  const experiments::MixingExperiment x =
      experiments::find_mixing_experiment(*experiment, /*require_stops=*/false);
  experiments::CsvImportOptions opt;
  if (columns)
    opt.columns = experiments::parse_column_map(*columns, experiments::mixing_csv_fields());
  opt.source = source.value_or("");
  const experiments::MixingCsvImport imp =
      experiments::import_mixing_csv(experiments::read_csv(*csv), x, opt);
  const std::string text = experiments::mixing_document(x, imp.stops);
  experiments::MixingExperiment result = x;
  result.stops = imp.stops;
  std::vector<std::string> details = ignored_note(imp.ignored_columns);
  for (const std::string& line : experiments::provenance_lines(result))
    if (line.rfind("L*a*b*", 0) == 0) details.push_back(line);
  emit(out, text,
       "imported " + std::to_string(imp.stops.size()) + " stop(s) of " + x.name + " from " +
           std::to_string(imp.rows) + " row(s) of " + *csv,
       details);
  return 0;
}

void write_csv(const std::optional<std::string>& out, const std::string& text) {
  if (out)
    experiments::write_file_atomically(*out, text);
  else
    std::fputs(text.c_str(), stdout);
}

} // namespace

int cmd_import(Args& args) {
  if (args.subcommand("ft4")) return import_ft4(args);
  if (args.subcommand("mixing")) return import_mixing(args);
  throw InputError(std::string("import needs ft4 or mixing; usage: ") + kImportUsage);
}

int cmd_export(Args& args) {
  if (args.subcommand("ft4")) {
    const auto material = args.value("--material");
    const auto data = args.value("--data");
    const auto out = args.value("--out");
    args.finish();
    if (!material)
      throw InputError(std::string("export ft4 needs --material NAME; usage: ") + kExportUsage);
    if (data) {
      const experiments::Dataset d = experiments::load_dataset(*data);
      const experiments::MaterialData& m = d.material(*material);
      write_csv(out, experiments::export_ft4_csv(m.measurements, m.file));
    } else {
      const experiments::MaterialFile m = experiments::load_material(*material);
      write_csv(out, experiments::export_ft4_csv(m.data.measurements, m.file));
    }
    return 0;
  }
  if (args.subcommand("mixing")) {
    const auto experiment = args.value("--experiment");
    const auto data = args.value("--data");
    const auto out = args.value("--out");
    args.finish();
    if (!experiment)
      throw InputError(std::string("export mixing needs --experiment FILE|NAME; usage: ") +
                       kExportUsage);
    if (data) {
      const experiments::Dataset d = experiments::load_dataset(*data);
      write_csv(out, experiments::export_mixing_csv(d.mixing_experiment(*experiment)));
    } else {
      write_csv(out,
                experiments::export_mixing_csv(experiments::find_mixing_experiment(*experiment)));
    }
    return 0;
  }
  throw InputError(std::string("export needs ft4 or mixing; usage: ") + kExportUsage);
}

} // namespace demcal::cli
#endif
