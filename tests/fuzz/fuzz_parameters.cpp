// libFuzzer target: the DEM parameter file reader (experiments::load_parameters: a parameter file
// or a material file's "dem_parameters", through experiments::parameters_from_json).
#include <cstddef>
#include <cstdint>

#include "demcal/experiments/ft4_parameters.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static demcal::fuzz::InputFile file("parameters.json");
  const std::string& path = file.write(data, size);
  demcal::fuzz::accepting_input_errors([&] { (void)demcal::experiments::load_parameters(path); });
  return 0;
}
