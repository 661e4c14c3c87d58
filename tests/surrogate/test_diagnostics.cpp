// Diagnostics against values worked out by hand.
#include <catch2/catch.hpp>
#include <cmath>

#include "demcal/doe/design.hpp"
#include "demcal/surrogate/response_surface.hpp"
#include "helpers.hpp"

using namespace demcal::surrogate;
namespace doe = demcal::doe;

TEST_CASE("straight-line fit: every diagnostic by hand", "[diagnostics]") {
  // x = -1, -0.5, 0, 0.5, 1; y = 0, 1, 3, 2, 5.
  //   ybar = 2.2, Sxx = 2.5, Sxy = 5.5 -> b0 = 2.2, b1 = 2.2; fitted 0, 1.1, 2.2, 3.3, 4.4;
  //   residuals 0, -0.1, 0.8, -1.3, 0.6; SSE = 2.7; SST = 14.8; s^2 = 2.7 / 3 = 0.9.
  //   R^2 = 1 - 2.7/14.8; adj R^2 = 1 - 0.9 / 3.7; RMSE = sqrt(2.7 / 5).
  //   h_ii = 1/n + x_i^2 / Sxx = 0.6, 0.3, 0.2, 0.3, 0.6;
  //   PRESS = (0/0.4)^2 + (0.1/0.7)^2 + (0.8/0.8)^2 + (1.3/0.7)^2 + (0.6/0.4)^2 = 1.7/0.49 + 3.25.
  //   se(b0) = sqrt(0.9 / 5), se(b1) = sqrt(0.9 / 2.5) = 0.6; t1 = 2.2 / 0.6.
  //   se(y0) at x0 = 0.3: sqrt(0.9 (1/5 + 0.09/2.5)).
  Eigen::MatrixXd x(5, 1);
  x << -1.0, -0.5, 0.0, 0.5, 1.0;
  Eigen::VectorXd y(5);
  y << 0.0, 1.0, 3.0, 2.0, 5.0;
  const ResponseSurface s = ResponseSurface::fit(ModelKind::linear, test::unit_space(1), x, y);
  const Diagnostics& d = s.diagnostics();
  CHECK(s.coefficients()(0) == Approx(2.2).epsilon(1e-14));
  CHECK(s.coefficients()(1) == Approx(2.2).epsilon(1e-14));
  CHECK(d.runs == 5);
  CHECK(d.terms == 2);
  CHECK(d.df_residual == 3);
  CHECK(d.sse == Approx(2.7).epsilon(1e-13));
  CHECK(d.sst == Approx(14.8).epsilon(1e-14));
  CHECK(d.r2 == Approx(1.0 - 2.7 / 14.8).epsilon(1e-13));
  CHECK(d.r2_adj == Approx(1.0 - 0.9 / 3.7).epsilon(1e-13));
  CHECK(d.rmse == Approx(std::sqrt(2.7 / 5.0)).epsilon(1e-13));
  CHECK(d.residual_std_error == Approx(std::sqrt(0.9)).epsilon(1e-13));
  const double press = 1.7 / 0.49 + 3.25;
  CHECK(d.press == Approx(press).epsilon(1e-13));
  CHECK(d.q2 == Approx(1.0 - press / 14.8).epsilon(1e-13));
  const double h[] = {0.6, 0.3, 0.2, 0.3, 0.6};
  const double r[] = {0.0, -0.1, 0.8, -1.3, 0.6};
  for (Eigen::Index i = 0; i < 5; ++i) {
    CHECK(d.leverage(i) == Approx(h[i]).epsilon(1e-13));
    CHECK(d.residuals(i) == Approx(r[i]).margin(1e-14));
  }
  REQUIRE(d.coefficients.size() == 2);
  CHECK(d.coefficients[0].term == "1");
  CHECK(d.coefficients[1].term == "x1");
  CHECK(d.coefficients[0].std_error == Approx(std::sqrt(0.18)).epsilon(1e-13));
  CHECK(d.coefficients[1].std_error == Approx(0.6).epsilon(1e-13));
  CHECK(d.coefficients[1].t_value == Approx(2.2 / 0.6).epsilon(1e-13));
  // Two-sided p of t = 3.667 on 3 df (mpmath: 0.0350815147154819).
  CHECK(d.coefficients[1].p_value == Approx(0.0350815147154819354).epsilon(1e-11));
  CHECK(d.coefficients[0].p_value == Approx(0.0139258016251303447).epsilon(1e-11));
  CHECK_FALSE(d.lack_of_fit); // no repeated points
  const Prediction p = s.predict_with_error((Eigen::VectorXd(1) << 0.3).finished());
  CHECK(p.value == Approx(2.2 + 2.2 * 0.3).epsilon(1e-14));
  CHECK(p.std_error == Approx(std::sqrt(0.9 * (0.2 + 0.09 / 2.5))).epsilon(1e-13));
  CHECK(s.sigma2() == Approx(0.9).epsilon(1e-13));
}

TEST_CASE("lack-of-fit F test from replicated points", "[diagnostics][lof]") {
  // x = -1, -1, 0, 0, 1, 1; y = 1, 3, 4, 6, 5, 7 (group means 2, 5, 6).
  //   SS_pe = 2 + 2 + 2 = 6 on 3 df. Linear fit: b0 = 13/3, b1 = 2, fitted 7/3, 13/3, 19/3;
  //   SS_lof = 2 ((1/3)^2 + (2/3)^2 + (1/3)^2) = 4/3 on 3 - 2 = 1 df; SSE = 6 + 4/3.
  //   F = (4/3) / (6/3) = 2/3; P(F(1, 3) > 2/3) = 0.474021388495064 (mpmath).
  Eigen::MatrixXd x(6, 1);
  x << -1, -1, 0, 0, 1, 1;
  Eigen::VectorXd y(6);
  y << 1, 3, 4, 6, 5, 7;
  const ResponseSurface s = ResponseSurface::fit(ModelKind::linear, test::unit_space(1), x, y);
  const Diagnostics& d = s.diagnostics();
  CHECK(d.sse == Approx(6.0 + 4.0 / 3.0).epsilon(1e-13));
  REQUIRE(d.lack_of_fit);
  const LackOfFit& l = *d.lack_of_fit;
  CHECK(l.distinct_points == 3);
  CHECK(l.df_pure == 3);
  CHECK(l.df_lack == 1);
  CHECK(l.ss_pure == Approx(6.0).epsilon(1e-13));
  CHECK(l.ss_lack == Approx(4.0 / 3.0).epsilon(1e-12));
  CHECK(l.f == Approx(2.0 / 3.0).epsilon(1e-12));
  CHECK(l.p_value == Approx(0.474021388495063953).epsilon(1e-10));
}

TEST_CASE("lack of fit detects curvature that a linear model misses", "[diagnostics][lof]") {
  // Replicated 3^1 design, y = x^2 plus small replicate noise: the linear model lacks fit badly,
  // the quadratic one does not (and then m = p, so no lack-of-fit degrees of freedom remain).
  Eigen::MatrixXd x(9, 1);
  x << -1, -1, -1, 0, 0, 0, 1, 1, 1;
  Eigen::VectorXd y(9);
  const double noise[] = {0.01, -0.02, 0.01, 0.015, -0.005, -0.01, 0.0, 0.02, -0.02};
  for (Eigen::Index i = 0; i < 9; ++i)
    y(i) = x(i, 0) * x(i, 0) + noise[i];
  const auto lin = ResponseSurface::fit(ModelKind::linear, test::unit_space(1), x, y);
  REQUIRE(lin.diagnostics().lack_of_fit);
  CHECK(lin.diagnostics().lack_of_fit->f > 1000.0);
  CHECK(lin.diagnostics().lack_of_fit->p_value < 1e-6);
  const auto quad = ResponseSurface::fit(ModelKind::quadratic, test::unit_space(1), x, y);
  CHECK_FALSE(quad.diagnostics().lack_of_fit);
  CHECK(quad.diagnostics().r2 > 0.999);

  // Centre-point replicates of a Box-Behnken design give pure error for the quadratic model.
  const doe::Design bbd = doe::box_behnken(3); // 12 edge points + 3 centre points
  Eigen::VectorXd yb(15);
  for (Eigen::Index i = 0; i < 15; ++i)
    yb(i) = bbd.coded(i, 0) + 0.1 * static_cast<double>(i % 4);
  const auto qb = ResponseSurface::fit(ModelKind::quadratic, test::unit_space(3), bbd.coded, yb);
  REQUIRE(qb.diagnostics().lack_of_fit);
  CHECK(qb.diagnostics().lack_of_fit->distinct_points == 13);
  CHECK(qb.diagnostics().lack_of_fit->df_pure == 2);
  CHECK(qb.diagnostics().lack_of_fit->df_lack == 3);
}

TEST_CASE("Plackett-Burman dummy columns carry the residual error of the linear model",
          "[diagnostics][pb]") {
  // The 11 PB-12 columns plus the intercept are orthogonal, so the residual space of the 7-factor
  // linear model is spanned by the 4 dummy columns: SSE = sum over dummies of (d^T y)^2 / N, the
  // classic dummy-effect estimate of error (4 residual degrees of freedom).
  const doe::Design pb = doe::plackett_burman(7);
  Eigen::VectorXd y(12);
  for (Eigen::Index i = 0; i < 12; ++i)
    y(i) = std::sin(1.0 + 0.7 * static_cast<double>(i * i));
  const auto s = ResponseSurface::fit(ModelKind::linear, test::unit_space(7), pb.coded, y);
  double ss_dummy = 0.0;
  for (Eigen::Index j = 0; j < pb.dummy.cols(); ++j)
    ss_dummy += std::pow(pb.dummy.col(j).dot(y), 2) / 12.0;
  CHECK(s.diagnostics().df_residual == 4);
  CHECK(s.diagnostics().sse == Approx(ss_dummy).epsilon(1e-12));
  // Orthogonal columns: every leverage is p / N and every coefficient has the same error.
  CHECK((s.diagnostics().leverage.array() - 8.0 / 12.0).abs().maxCoeff() < 1e-13);
  for (const Coefficient& c : s.diagnostics().coefficients)
    CHECK(c.std_error == Approx(std::sqrt(s.sigma2() / 12.0)).epsilon(1e-12));
}

TEST_CASE("a saturated fit leaves undefined statistics as NaN", "[diagnostics]") {
  const doe::Design pb = doe::plackett_burman(11); // 12 runs, 12 terms
  Eigen::VectorXd y = Eigen::VectorXd::LinSpaced(12, 0.0, 3.0);
  y(3) = 7.0;
  const auto s = ResponseSurface::fit(ModelKind::linear, test::unit_space(11), pb.coded, y);
  const Diagnostics& d = s.diagnostics();
  CHECK(d.df_residual == 0);
  CHECK(d.sse < 1e-20);
  CHECK(d.r2 == Approx(1.0));
  CHECK(std::isnan(d.r2_adj));
  CHECK(std::isnan(d.press)); // every leverage is 1
  CHECK(std::isnan(d.q2));
  CHECK(std::isnan(d.coefficients[1].std_error));
  CHECK(std::isnan(d.coefficients[1].t_value));
  CHECK(std::isnan(s.predict_with_error(Eigen::VectorXd::Zero(11)).std_error));
  CHECK(std::isnan(s.sigma2()));
}
