// Central composite and full factorial designs.
#include <Eigen/LU>
#include <catch2/catch.hpp>
#include <cmath>
#include <set>

#include "demcal/doe/design.hpp"
#include "demcal/util/error.hpp"
#include "helpers.hpp"

using namespace demcal::doe;

namespace {

// Scaled prediction variance f(x)^T (X^T X)^{-1} f(x) of the full quadratic model at point x.
double prediction_variance(const Eigen::MatrixXd& xtx_inv, const Eigen::VectorXd& x) {
  const std::vector<double> t = test::quadratic_terms(x.transpose());
  const Eigen::Map<const Eigen::VectorXd> f(t.data(), static_cast<Eigen::Index>(t.size()));
  return f.dot(xtx_inv * f);
}

// Prediction variance at radius rho along several directions: axes, diagonals, fixed oblique ones.
std::vector<double> variances_on_sphere(const Design& d, double rho) {
  const Eigen::MatrixXd m = test::quadratic_model_matrix(d.coded);
  const Eigen::MatrixXd inv = (m.transpose() * m).inverse();
  const Eigen::Index k = d.coded.cols();
  std::vector<Eigen::VectorXd> dirs;
  for (Eigen::Index i = 0; i < k; ++i)
    dirs.push_back(Eigen::VectorXd::Unit(k, i));
  dirs.push_back(Eigen::VectorXd::Ones(k));
  Eigen::VectorXd v(k);
  for (Eigen::Index i = 0; i < k; ++i)
    v(i) = std::sin(1.0 + 2.3 * static_cast<double>(i));
  dirs.push_back(v);
  for (Eigen::Index i = 0; i < k; ++i)
    v(i) = (i % 2 == 0 ? 1.0 : -0.4) * static_cast<double>(i + 1);
  dirs.push_back(v);
  std::vector<double> out;
  for (const Eigen::VectorXd& dir : dirs)
    out.push_back(prediction_variance(inv, rho * dir.normalized()));
  return out;
}

} // namespace

TEST_CASE("rotatable CCD: alpha = F^(1/4) and run count 2^k + 2k + n0", "[ccd]") {
  CHECK(rotatable_alpha(3) == Approx(1.681792830507429));
  CHECK(rotatable_alpha(2) == Approx(std::sqrt(2.0)));
  CHECK(rotatable_alpha(4) == Approx(2.0));
  for (std::size_t k = 2; k <= 6; ++k) {
    CAPTURE(k);
    const Design d = central_composite(k, CcdType::rotatable, 4);
    const double a = std::pow(std::pow(2.0, static_cast<double>(k)), 0.25);
    CHECK(d.alpha == Approx(a));
    CHECK(d.kind == "ccd-rotatable");
    CHECK(d.runs() == (std::size_t{1} << k) + 2 * k + 4);
    CHECK(d.center_points == 4);
    CHECK(d.coded.cwiseAbs().maxCoeff() == Approx(a));
    // Star points: exactly one non-zero coordinate, at +-alpha.
    const Eigen::Index f = static_cast<Eigen::Index>(std::size_t{1} << k);
    for (Eigen::Index r = f; r < f + 2 * static_cast<Eigen::Index>(k); ++r) {
      CHECK((d.coded.row(r).array() != 0.0).count() == 1);
      CHECK(d.coded.row(r).cwiseAbs().maxCoeff() == Approx(a));
    }
    CHECK((d.coded.topRows(f).array().abs() == 1.0).all());
  }
}

TEST_CASE("rotatable CCD: prediction variance depends only on the radius", "[ccd]") {
  for (std::size_t k = 2; k <= 5; ++k) {
    CAPTURE(k);
    const Design d = central_composite(k, CcdType::rotatable, 5);
    for (double rho : {0.5, 1.0, 1.4}) {
      CAPTURE(rho);
      const std::vector<double> v = variances_on_sphere(d, rho);
      for (double x : v)
        CHECK(x == Approx(v.front()).epsilon(1e-9));
    }
  }
  // The inscribed design is the rotatable one scaled, so it is rotatable too.
  const std::vector<double> vi =
      variances_on_sphere(central_composite(3, CcdType::inscribed, 5), 0.6);
  for (double x : vi)
    CHECK(x == Approx(vi.front()).epsilon(1e-9));
}

TEST_CASE("face-centred CCD is not rotatable (the rotatability check can fail)", "[ccd]") {
  const Design d = central_composite(3, CcdType::face, 5);
  CHECK(d.alpha == 1.0);
  CHECK(d.coded.cwiseAbs().maxCoeff() == 1.0);
  const std::vector<double> v = variances_on_sphere(d, 1.0);
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  CHECK(*hi > *lo * 1.05);
  for (Eigen::Index j = 0; j < 3; ++j) {
    std::set<double> levels(d.coded.col(j).data(), d.coded.col(j).data() + d.coded.rows());
    CHECK(levels == std::set<double>{-1.0, 0.0, 1.0});
  }
}

TEST_CASE("inscribed CCD keeps every point inside the box", "[ccd]") {
  const Design d = central_composite(3, CcdType::inscribed);
  CHECK(d.kind == "ccd-inscribed");
  CHECK(d.coded.cwiseAbs().maxCoeff() == Approx(1.0));
  CHECK(d.coded.topRows(8).cwiseAbs().maxCoeff() == Approx(1.0 / rotatable_alpha(3)));
  CHECK(d.runs() == 14);
}

TEST_CASE("CCD supports the full quadratic model; refusals", "[ccd]") {
  for (CcdType t : {CcdType::rotatable, CcdType::face, CcdType::inscribed})
    for (std::size_t k = 2; k <= 6; ++k) {
      const Eigen::MatrixXd m = test::quadratic_model_matrix(central_composite(k, t, 1).coded);
      CHECK(test::rank(m) == m.cols());
    }
  CHECK_THROWS_AS(central_composite(1, CcdType::rotatable), demcal::InputError);
  CHECK_THROWS_AS(central_composite(13, CcdType::face), demcal::InputError);
}

TEST_CASE("two-level full factorial in standard order", "[ff]") {
  const Design d = full_factorial(3, 2);
  CHECK(d.kind == "ff");
  REQUIRE(d.runs() == 10);
  CHECK(d.center_points == 2);
  // Yates order: factor 1 alternates fastest.
  CHECK(d.coded.row(0) == Eigen::RowVector3d(-1, -1, -1));
  CHECK(d.coded.row(1) == Eigen::RowVector3d(1, -1, -1));
  CHECK(d.coded.row(2) == Eigen::RowVector3d(-1, 1, -1));
  CHECK(d.coded.row(7) == Eigen::RowVector3d(1, 1, 1));
  const Eigen::MatrixXd f = d.coded.topRows(8);
  CHECK((f.transpose() * f - 8.0 * Eigen::MatrixXd::Identity(3, 3)).cwiseAbs().maxCoeff() == 0.0);
  std::set<std::vector<double>> rows;
  for (Eigen::Index r = 0; r < 8; ++r)
    rows.insert({f(r, 0), f(r, 1), f(r, 2)});
  CHECK(rows.size() == 8);
  CHECK(full_factorial(7).runs() == 128);
  CHECK_THROWS_AS(full_factorial(0), demcal::InputError);
  CHECK_THROWS_AS(full_factorial(17), demcal::InputError);
}
