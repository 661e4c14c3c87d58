#pragma once
// Helpers shared by the diagnosis suites.
#include <catch2/catch.hpp>
#include <string>

#include "demcal/diagnosis/observations.hpp"
#include "demcal/util/error.hpp"

namespace demcal::diagnosis::testing {

inline Observation observation(std::string id, double measured, double predicted, double u_meas,
                               double u_seed = 0.0, double u_input = 0.0, double u_num = 0.0,
                               std::string block = "") {
  return {std::move(id), measured, predicted, u_meas, u_seed, u_input, u_num, std::move(block), {}};
}

// Runs `f` and returns the InputError message; fails the test when nothing is thrown.
template <class F> std::string input_error(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  FAIL("expected an InputError");
  return {};
}

} // namespace demcal::diagnosis::testing
