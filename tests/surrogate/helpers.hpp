#pragma once
#include <string>
#include <vector>

#include "demcal/doe/factor.hpp"

namespace demcal::surrogate::test {

/// k linear factors x1..xk on [-1, 1] (coded = natural), or on the given bounds.
inline doe::FactorSpace unit_space(std::size_t k) {
  std::vector<doe::Factor> f;
  for (std::size_t i = 0; i < k; ++i)
    f.push_back({std::string("x").append(std::to_string(i + 1)), -1.0, 1.0, doe::Scale::linear});
  return doe::FactorSpace(f);
}

} // namespace demcal::surrogate::test
