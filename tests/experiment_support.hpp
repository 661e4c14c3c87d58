#pragma once
// Helpers shared by the suites of the virtual experiments and the diagnosis: a powder of the
// mixer from a bundled material, the InputError message of a call, and whole-file text I/O.
#include <catch2/catch.hpp>
#include <fstream>
#include <sstream>
#include <string>

#include "demcal/experiments/materials.hpp"
#include "demcal/experiments/mixer.hpp"
#include "demcal/util/error.hpp"

namespace demcal::testing {

/// A bundled material as a mixer powder: its default parameter set and its colour.
inline experiments::MixerPowder mixer_powder(const std::string& name) {
  experiments::MixerPowder p;
  const experiments::MaterialFile m = experiments::load_material(name);
  p.name = name;
  p.parameters = m.defaults;
  const auto c = experiments::material_colour(m);
  REQUIRE(c.has_value());
  p.colour = c->first;
  p.colour_source = c->second;
  return p;
}

/// The message of the InputError that f() throws, or "" when it returns.
template <class F> std::string input_error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

inline std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

} // namespace demcal::testing
