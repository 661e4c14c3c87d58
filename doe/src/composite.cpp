// Two-level full factorials and central composite designs.
//
// Central composite design (Box and Wilson 1951): the 2^k factorial (the "cube"), 2k axial ("star")
// points at distance alpha on each axis, and centre points. Box and Hunter (1957) showed that the
// design is rotatable -- the variance of the fitted second-order response depends only on the
// distance from the centre -- when alpha = F^(1/4), F = 2^k the number of factorial points
// (alpha = 1.682 for k = 3). Variants:
//   rotatable (circumscribed, CCC): cube at +-1, star at +-alpha, so the star points leave the box
//   face-centred (CCF): alpha = 1, three levels, stays in the box, not rotatable
//   inscribed (CCI): the CCC scaled by 1/alpha so the star points sit at +-1 and the cube at
//                    +-1/alpha; rotatable, inside the box, five levels.
#include <cmath>

#include "demcal/doe/design.hpp"
#include "demcal/util/error.hpp"

namespace demcal::doe {

namespace {

Eigen::MatrixXd two_level_factorial(std::size_t k) {
  const std::size_t n = std::size_t{1} << k;
  Eigen::MatrixXd m(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(k));
  // Standard (Yates) order: factor j changes sign every 2^j runs, starting at -1.
  for (std::size_t r = 0; r < n; ++r)
    for (std::size_t j = 0; j < k; ++j)
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(j)) = ((r >> j) & 1U) ? 1.0 : -1.0;
  return m;
}

Design finish(Design d, std::size_t center_points) {
  d.run_order.resize(d.runs());
  for (std::size_t i = 0; i < d.runs(); ++i)
    d.run_order[i] = i;
  d.dummy.resize(static_cast<Eigen::Index>(d.runs()), 0);
  return add_center_points(std::move(d), center_points);
}

} // namespace

const char* to_string(CcdType t) {
  switch (t) {
  case CcdType::rotatable:
    return "rotatable";
  case CcdType::face:
    return "face";
  case CcdType::inscribed:
    return "inscribed";
  }
  DEMCAL_ASSERT(false, "unhandled CcdType");
}

double rotatable_alpha(std::size_t k) {
  return std::pow(static_cast<double>(std::size_t{1} << k), 0.25);
}

Design full_factorial(std::size_t k, std::size_t center_points) {
  if (k < 1 || k > 16)
    throw InputError("a two-level full factorial takes 1 to 16 factors (got " + std::to_string(k) +
                     "); for more use a Plackett-Burman or Latin hypercube design");
  Design d;
  d.kind = "ff";
  d.coded = two_level_factorial(k);
  return finish(std::move(d), center_points);
}

Design central_composite(std::size_t k, CcdType type, std::size_t center_points) {
  if (k < 2 || k > 12)
    throw InputError("a central composite design takes 2 to 12 factors (got " + std::to_string(k) +
                     ")");
  const double a_rot = rotatable_alpha(k);
  const double alpha = type == CcdType::face ? 1.0 : a_rot;
  // Cube and star half-widths in coded units.
  const double cube = type == CcdType::inscribed ? 1.0 / a_rot : 1.0;
  const double star = type == CcdType::rotatable ? a_rot : 1.0;
  const Eigen::MatrixXd f = two_level_factorial(k);
  const auto nf = f.rows();
  const auto nk = static_cast<Eigen::Index>(k);
  Design d;
  d.kind = std::string("ccd-") + to_string(type);
  d.alpha = alpha;
  d.coded = Eigen::MatrixXd::Zero(nf + 2 * nk, nk);
  d.coded.topRows(nf) = cube * f;
  for (Eigen::Index j = 0; j < nk; ++j) {
    d.coded(nf + 2 * j, j) = -star;
    d.coded(nf + 2 * j + 1, j) = star;
  }
  return finish(std::move(d), center_points);
}

} // namespace demcal::doe
