// libFuzzer target: the STL reader (engine::read_stl, ASCII and binary; the format follows from
// the size and the count field). The first byte also picks the reader's options, so that the
// inside/outside volume check, flipping and the refusal of degenerate facets are reached too.
#include <cstddef>
#include <cstdint>

#include "demcal/engine/mesh.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static demcal::fuzz::InputFile file("mesh.stl");
  const std::string& path = file.write(data, size);
  demcal::engine::StlOptions options;
  const std::uint8_t knobs = size > 0 ? data[0] : 0;
  options.side = (knobs & 1) ? demcal::engine::MeshSide::inside : demcal::engine::MeshSide::outside;
  options.flip = (knobs & 2) != 0;
  options.reject_degenerate = (knobs & 4) != 0;
  options.scale = (knobs & 8) ? 1e-3 : 1.0;
  demcal::fuzz::accepting_input_errors([&] {
    demcal::engine::StlReport report;
    (void)demcal::engine::read_stl(path, options, &report);
  });
  return 0;
}
