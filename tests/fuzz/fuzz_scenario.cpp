// libFuzzer target: the scenario reader (engine::load_scenario: JSON syntax, then
// engine::parse_scenario's validation, rainfall insertion and mesh walls included).
#include <cstddef>
#include <cstdint>

#include "demcal/engine/scenario.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static demcal::fuzz::InputFile file("scenario.json");
  const std::string& path = file.write(data, size);
  demcal::fuzz::accepting_input_errors([&] { (void)demcal::engine::load_scenario(path); });
  return 0;
}
