// libFuzzer target: the CSV importers (experiments::read_csv, then import_ft4_csv, and
// import_mixing_csv against a bundled mixing experiment's sampling points), as `demcal import ft4`
// and `demcal import mixing` run them. What an import accepts is also written back as the
// document the command writes, which validates it again.
#include <cstddef>
#include <cstdint>

#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/import.hpp"
#include "demcal/experiments/materials.hpp"
#include "fuzz_support.hpp"

namespace ex = demcal::experiments;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static demcal::fuzz::InputFile file("readings.csv");
  static const ex::MixingExperiment experiment = ex::find_mixing_experiment("dry_P_5_W_6", false);
  static const ex::MaterialFile material = ex::load_material("P_32");
  const std::string& path = file.write(data, size);
  demcal::fuzz::accepting_input_errors([&] {
    const ex::CsvTable csv = ex::read_csv(path);
    demcal::fuzz::accepting_input_errors([&] {
      const ex::Ft4CsvImport ft4 = ex::import_ft4_csv(csv, {});
      (void)ex::ft4_material_document(material, ft4.measurements);
    });
    demcal::fuzz::accepting_input_errors([&] {
      const ex::MixingCsvImport mixing = ex::import_mixing_csv(csv, experiment, {});
      (void)ex::mixing_document(experiment, mixing.stops);
    });
  });
  return 0;
}
