// libFuzzer target: the dataset readers (experiments::load_dataset on one file: a material file,
// with or without its DEM parameters, a mixing experiment or a bundle of documents, through
// parse_material_data and parse_mixing_experiment).
#include <cstddef>
#include <cstdint>

#include "demcal/experiments/dataset.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static demcal::fuzz::InputFile file("dataset.json");
  const std::string& path = file.write(data, size);
  demcal::fuzz::accepting_input_errors([&] { (void)demcal::experiments::load_dataset(path); });
  return 0;
}
