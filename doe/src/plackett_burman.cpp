// Plackett-Burman designs by Paley's construction.
//
// Plackett and Burman (1946, Biometrika 33:305) give two-level orthogonal designs for N a multiple
// of 4. For N = p + 1 with p a prime, p = 3 (mod 4), Paley's construction (1933) yields one: the
// generator row has + at position 0 and at the quadratic residues mod p, - elsewhere; rows 2..p are
// its cyclic shifts and row N is all minus. With p = 11 the generator is + + - + + + - - - + -, the
// row printed by Plackett and Burman. The N - 1 columns plus a column of ones form a Hadamard
// matrix, so every column is balanced (N/2 of each sign) and any two columns are orthogonal.
// These designs are not regular fractions: each main effect is partially aliased with every
// two-factor interaction not involving it, with correlation +-1/3 for N = 12.
#include <array>

#include "demcal/doe/design.hpp"
#include "demcal/util/error.hpp"

namespace demcal::doe {

namespace {

constexpr int kMaxPrime = 23;

// Generator row for prime p = 3 (mod 4), p <= 23: +1 at 0 and at the non-zero squares mod p.
std::array<int, kMaxPrime> paley_generator(int p) {
  std::array<int, kMaxPrime> g{};
  for (int i = 0; i < p; ++i)
    g[static_cast<std::size_t>(i)] = -1;
  g[0] = 1;
  for (int i = 1; i < p; ++i)
    g[static_cast<std::size_t>((i * i) % p)] = 1;
  return g;
}

} // namespace

Design plackett_burman(std::size_t runs, std::size_t k) {
  if (runs != 12 && runs != 20 && runs != 24)
    throw InputError("Plackett-Burman designs are available for 12, 20 or 24 runs (got " +
                     std::to_string(runs) + ")");
  if (k < 1 || k > runs - 1)
    throw InputError("pb" + std::to_string(runs) + " takes 1 to " + std::to_string(runs - 1) +
                     " factors (got " + std::to_string(k) + ")" +
                     (k > 23   ? ""
                      : k > 19 ? "; use pb24"
                      : k > 11 ? "; use pb20 or pb24"
                               : ""));
  const int p = static_cast<int>(runs) - 1;
  const std::array<int, kMaxPrime> g = paley_generator(p);
  // Full N x (N - 1) matrix: row r < p is the generator shifted right by r positions, so that
  // column j of row r is g[(j - r) mod p]; the last row is all minus.
  Eigen::MatrixXd full(static_cast<Eigen::Index>(runs), p);
  for (int r = 0; r < p; ++r)
    for (int j = 0; j < p; ++j)
      full(r, j) = g[static_cast<std::size_t>(((j - r) % p + p) % p)];
  full.row(p).setConstant(-1.0);

  Design d;
  d.kind = "pb" + std::to_string(runs);
  const auto nk = static_cast<Eigen::Index>(k);
  d.coded = full.leftCols(nk);
  d.dummy = full.rightCols(p - nk);
  for (std::size_t i = 1; i <= runs - 1 - k; ++i)
    d.dummy_names.push_back("dummy" + std::to_string(i));
  d.run_order.resize(runs);
  for (std::size_t i = 0; i < runs; ++i)
    d.run_order[i] = i;
  return d;
}

Design plackett_burman(std::size_t k) {
  if (k < 1 || k > 23)
    throw InputError("Plackett-Burman designs take 1 to 23 factors (got " + std::to_string(k) +
                     ")");
  return plackett_burman(k <= 11 ? 12 : k <= 19 ? 20 : 24, k);
}

} // namespace demcal::doe
