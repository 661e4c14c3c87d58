// Box-Behnken designs (Box and Behnken 1960, Technometrics 2:455-475).
//
// A Box-Behnken design combines a two-level factorial in a few factors at a time with the other
// factors held at their centre, following an incomplete block design over the factors:
//   k = 3: the 3 pairs, 2^2 each                                   -> 12 runs
//   k = 4: the pairs in BB's three orthogonal blocks {12, 34}, {14, 23}, {13, 24}, 2^2 each -> 24
//   k = 5: the 10 pairs of the balanced incomplete block design,   -> 40
//   k = 6: the partially balanced triples (1,2,4) (2,3,5) (3,4,6) (1,4,5) (2,5,6) (1,3,6), 2^3 each
//          -> 48
//   k = 7: the balanced incomplete block design of triples (Fano plane) (4,5,6) (1,6,7) (2,5,7)
//          (1,2,4) (3,4,7) (1,3,5) (2,3,6), 2^3 each                -> 56
// and BB's centre points 3, 3, 6, 6, 6 (totals 15, 27, 46, 54, 62). Every factor takes three
// levels and the second-order model is estimable with at least one centre point. (Without one,
// every run has the same number of non-zero coordinates, so sum_i x_i^2 is constant over the design
// and the pure quadratic terms are aliased with the intercept.) The "every pair" variant some
// libraries build for k = 6, 7 (60 and 84 runs) is not the Box-Behnken design.
#include <array>

#include "demcal/doe/design.hpp"
#include "demcal/util/error.hpp"

namespace demcal::doe {

namespace {

// The blocks of factors (1-based, as printed by Box and Behnken) varied together in each part.
std::vector<std::vector<int>> bbd_blocks(std::size_t k) {
  switch (k) {
  case 3:
    return {{1, 2}, {1, 3}, {2, 3}};
  case 4:
    return {{1, 2}, {3, 4}, {1, 4}, {2, 3}, {1, 3}, {2, 4}};
  case 5:
    return {{1, 2}, {1, 3}, {1, 4}, {1, 5}, {2, 3}, {2, 4}, {2, 5}, {3, 4}, {3, 5}, {4, 5}};
  case 6:
    return {{1, 2, 4}, {2, 3, 5}, {3, 4, 6}, {1, 4, 5}, {2, 5, 6}, {1, 3, 6}};
  case 7:
    return {{4, 5, 6}, {1, 6, 7}, {2, 5, 7}, {1, 2, 4}, {3, 4, 7}, {1, 3, 5}, {2, 3, 6}};
  default:
    throw InputError("Box-Behnken designs are defined for 3 to 7 factors (Box and Behnken 1960), "
                     "got " +
                     std::to_string(k) + "; use ccd for 2 factors or more than 7");
  }
}

} // namespace

std::size_t box_behnken_center_points(std::size_t k) {
  (void)bbd_blocks(k); // validates k with the explanatory InputError
  return k <= 4 ? 3 : 6;
}

Design box_behnken(std::size_t k) {
  return box_behnken(k, box_behnken_center_points(k));
}

Design box_behnken(std::size_t k, std::size_t center_points) {
  const auto blocks = bbd_blocks(k);
  const std::size_t m = blocks.front().size();
  const std::size_t per_block = std::size_t{1} << m;
  Design d;
  d.kind = "bbd";
  d.coded = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(blocks.size() * per_block),
                                  static_cast<Eigen::Index>(k));
  Eigen::Index row = 0;
  for (const auto& b : blocks)
    for (std::size_t s = 0; s < per_block; ++s, ++row)
      for (std::size_t i = 0; i < m; ++i) // 2^m factorial in standard order
        d.coded(row, b[i] - 1) = ((s >> i) & 1U) ? 1.0 : -1.0;
  d.run_order.resize(d.runs());
  for (std::size_t i = 0; i < d.runs(); ++i)
    d.run_order[i] = i;
  d.dummy.resize(static_cast<Eigen::Index>(d.runs()), 0);
  return add_center_points(std::move(d), center_points);
}

} // namespace demcal::doe
