#pragma once
// Portable random numbers for designs. std::mt19937_64's output sequence is fixed by the C++
// standard ([rand.predef]: the 10000th output of a default-constructed engine is
// 9981545732273789042), but the distributions and std::shuffle are implementation-defined. These
// mappings are demcal's own, so a seed reproduces a design bit for bit with any standard library.
#include <cstddef>
#include <cstdint>
#include <random>
#include <utility>
#include <vector>

#include "demcal/util/error.hpp"

namespace demcal::doe {

/// Uniform on [0, 1) from the top 53 bits of one engine output (every double k 2^-53).
inline double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

/// Uniform integer on [0, n), n >= 1, without modulo bias: outputs below 2^64 mod n are rejected,
/// leaving a multiple of n equally likely values (Lemire 2019, "Fast random integer generation in
/// an interval", threshold form).
inline std::uint64_t uniform_below(std::mt19937_64& rng, std::uint64_t n) {
  DEMCAL_ASSERT(n > 0, "empty range");
  const std::uint64_t threshold = (0 - n) % n; // 2^64 mod n in unsigned arithmetic
  for (;;) {
    const std::uint64_t r = rng();
    if (r >= threshold) return r % n;
  }
}

/// Fisher-Yates (Durstenfeld) shuffle driven by uniform_below.
template <class T> void portable_shuffle(std::vector<T>& v, std::mt19937_64& rng) {
  for (std::size_t i = v.size(); i > 1; --i) {
    const auto j = static_cast<std::size_t>(uniform_below(rng, i));
    std::swap(v[i - 1], v[j]);
  }
}

} // namespace demcal::doe
