// Problem and ResponseModel: validation, the objectives of docs/optimizer.md (O1-O3) and their
// derivatives against hand values and finite differences.
#include <catch2/catch.hpp>
#include <cmath>

#include "demcal/util/error.hpp"
#include "optimizer/models.hpp"

using namespace demcal::optimizer;
using namespace demcal::optimizer::test;
using Catch::Matchers::Contains;

namespace {

/// Two non-linear responses of three factors, with every kind of second-order term.
struct Curved {
  QuadraticResponse a{
      10.0, vec({2.0, 1.0, -0.5}),
      (Eigen::MatrixXd(3, 3) << 0.8, 0.3, 0.0, 0.3, -0.4, 0.2, 0.0, 0.2, 0.6).finished()};
  QuadraticResponse b{
      5.0, vec({0.5, 0.0, -1.0}),
      (Eigen::MatrixXd(3, 3) << -0.2, 0.0, 0.1, 0.0, 0.5, 0.0, 0.1, 0.0, 0.3).finished()};
  Problem problem() const { return Problem({{"a", 11.5, 2.0, &a}, {"b", 5.6, 1.0, &b}}); }
};

} // namespace

TEST_CASE("QuadraticResponse evaluates c + b.x + x^T A x / 2", "[optimizer][model]") {
  const Curved c;
  const Eigen::VectorXd x = vec({0.3, -0.2, 0.5});
  // 10 + (0.6 - 0.2 - 0.25) + 0.5 * (0.8*0.09 - 0.4*0.04 + 0.6*0.25 + 2*0.3*0.3*-0.2 +
  // 2*0.2*-0.2*0.5)
  const double quad = 0.8 * 0.09 - 0.4 * 0.04 + 0.6 * 0.25 + 2 * 0.3 * 0.3 * -0.2 + 2 * 0.2 * -0.1;
  CHECK(c.a.value(x) == Approx(10.15 + 0.5 * quad).epsilon(1e-14));
  const Eigen::VectorXd g = c.a.gradient(x);
  CHECK(g[0] == Approx(2.0 + 0.8 * 0.3 + 0.3 * -0.2));
  CHECK(g[1] == Approx(1.0 + 0.3 * 0.3 - 0.4 * -0.2 + 0.2 * 0.5));
  CHECK(g[2] == Approx(-0.5 + 0.2 * -0.2 + 0.6 * 0.5));
  CHECK(c.a.hessian(x)(0, 1) == 0.3);
  CHECK(c.a.has_hessian());
  CHECK(c.a.dim() == 3);
}

TEST_CASE("QuadraticResponse rejects malformed coefficients", "[optimizer][model]") {
  CHECK_THROWS_AS(QuadraticResponse(1.0, Eigen::VectorXd()), demcal::InputError);
  CHECK_THROWS_AS(QuadraticResponse(1.0, vec({1.0, 2.0}), Eigen::MatrixXd::Zero(3, 3)),
                  demcal::InputError);
  Eigen::MatrixXd asym = Eigen::MatrixXd::Zero(2, 2);
  asym(0, 1) = 1.0;
  CHECK_THROWS_WITH(QuadraticResponse(1.0, vec({1.0, 2.0}), asym), Contains("symmetric"));
  CHECK_THROWS_AS(QuadraticResponse(std::nan(""), vec({1.0})), demcal::InputError);
}

TEST_CASE("A model without a Hessian refuses hessian() as a caller bug", "[optimizer][model]") {
  const QuadraticResponse q = linear(1.0, {1.0});
  const NoHessian m(q);
  CHECK_FALSE(m.has_hessian());
  CHECK_THROWS_AS(m.hessian(vec({0.0})), demcal::InvariantError);
  const Problem p({{"t", 2.0, 1.0, &m}});
  CHECK_FALSE(p.has_hessian());
  CHECK_THROWS_AS(p.squared_hessian(vec({0.0})), demcal::InvariantError);
}

TEST_CASE("Problem rejects invalid targets and bounds", "[optimizer][problem]") {
  const QuadraticResponse m2 = linear(1.0, {1.0, 1.0});
  const QuadraticResponse m3 = linear(1.0, {1.0, 1.0, 1.0});
  using demcal::InputError;
  CHECK_THROWS_WITH(Problem({}), Contains("at least one target"));
  CHECK_THROWS_WITH(Problem({{"t", 1.0, 1.0, nullptr}}), Contains("no model"));
  CHECK_THROWS_WITH(Problem({{"t", 0.0, 1.0, &m2}}), Contains("non-zero"));
  CHECK_THROWS_AS(Problem({{"t", std::nan(""), 1.0, &m2}}), InputError);
  CHECK_THROWS_WITH(Problem({{"t", 1.0, 0.0, &m2}}), Contains("weight"));
  CHECK_THROWS_WITH(Problem({{"t", 1.0, -1.0, &m2}}), Contains("weight"));
  CHECK_THROWS_WITH(Problem({{"", 1.0, 1.0, &m2}}), Contains("no name"));
  CHECK_THROWS_WITH(Problem({{"t", 1.0, 1.0, &m2}, {"t", 2.0, 1.0, &m2}}), Contains("twice"));
  CHECK_THROWS_WITH(Problem({{"a", 1.0, 1.0, &m2}, {"b", 2.0, 1.0, &m3}}), Contains("3 factors"));
  CHECK_THROWS_WITH(Problem({{"t", 1.0, 1.0, &m2}}, vec({0.0}), vec({1.0})),
                    Contains("2 components"));
  CHECK_THROWS_WITH(Problem({{"t", 1.0, 1.0, &m2}}, vec({0.0, 1.0}), vec({1.0, 1.0})),
                    Contains("factor 1"));
  CHECK_THROWS_AS(Problem({{"t", 1.0, 1.0, &m2}}, vec({0.0, -INFINITY}), vec({1.0, 1.0})),
                  InputError);
  const Problem ok({{"t", 1.0, 1.0, &m2}});
  CHECK(ok.lower() == vec({-1.0, -1.0}));
  CHECK(ok.upper() == vec({1.0, 1.0}));
}

TEST_CASE("Objectives are weighted means of the Eq. 18 relative errors", "[optimizer][problem]") {
  // r_a = (12 - 10 - 2*0.5)/12 = 1/12, r_b = (4 - 5 + 0.5)/4 = -1/8; weights 3:1 -> 0.75, 0.25.
  const QuadraticResponse ma = linear(10.0, {2.0});
  const QuadraticResponse mb = linear(5.0, {-1.0});
  const Problem p({{"a", 12.0, 3.0, &ma}, {"b", 4.0, 1.0, &mb}});
  const Eigen::VectorXd x = vec({0.5});
  CHECK(p.weights()[0] == Approx(0.75));
  CHECK(p.residuals(x)[0] == Approx(1.0 / 12.0));
  CHECK(p.residuals(x)[1] == Approx(-1.0 / 8.0));
  const double abs = 0.75 / 12.0 + 0.25 / 8.0;
  const double sq = 0.75 / 144.0 + 0.25 / 64.0;
  CHECK(p.objective(x, ObjectiveKind::absolute_relative) == Approx(abs));
  CHECK(p.objective(x, ObjectiveKind::squared_relative) == Approx(sq));
  CHECK(p.error_measure(x, ObjectiveKind::absolute_relative) == Approx(abs));
  CHECK(p.error_measure(x, ObjectiveKind::squared_relative) == Approx(std::sqrt(sq)));
  const auto errors = p.target_errors(x);
  REQUIRE(errors.size() == 2);
  CHECK(errors[0].name == "a");
  CHECK(errors[0].predicted == Approx(11.0));
  CHECK(errors[0].error_percent == Approx(100.0 / 12.0));
  CHECK(errors[1].error_percent == Approx(12.5));
}

TEST_CASE("One target: both objectives reduce to Eq. 18", "[optimizer][problem]") {
  const QuadraticResponse m = linear(10.0, {2.0, 0.0});
  const Problem p({{"E", 10.5, 7.0, &m}});
  const Eigen::VectorXd x = vec({-0.25, 0.9});
  const double eq18 = std::abs((10.5 - 9.5) / 10.5);
  CHECK(p.objective(x, ObjectiveKind::absolute_relative) == Approx(eq18));
  CHECK(p.error_measure(x, ObjectiveKind::squared_relative) == Approx(eq18));
}

TEST_CASE("Squared objective: gradient and Hessian match finite differences",
          "[optimizer][problem]") {
  const Curved c;
  const Problem p = c.problem();
  const Eigen::VectorXd x = vec({0.3, -0.7, 0.45});
  const Eigen::VectorXd g = p.squared_gradient(x);
  const Eigen::MatrixXd h = p.squared_hessian(x);
  const double step = 1e-5;
  for (Eigen::Index j = 0; j < 3; ++j) {
    Eigen::VectorXd xp = x, xm = x;
    xp[j] += step;
    xm[j] -= step;
    const double fd = (p.objective(xp, ObjectiveKind::squared_relative) -
                       p.objective(xm, ObjectiveKind::squared_relative)) /
                      (2 * step);
    CHECK(g[j] == Approx(fd).epsilon(1e-7));
    const Eigen::VectorXd hd = (p.squared_gradient(xp) - p.squared_gradient(xm)) / (2 * step);
    for (Eigen::Index i = 0; i < 3; ++i)
      CHECK(h(i, j) == Approx(hd[i]).epsilon(1e-6).margin(1e-12));
  }
  CHECK((h - h.transpose()).norm() < 1e-15);
}

TEST_CASE("Weighted Jacobian rows are sqrt(w_i) dr_i/dx", "[optimizer][problem]") {
  const QuadraticResponse ma = linear(10.0, {2.0, 0.0});
  const QuadraticResponse mb = linear(4.0, {0.0, -1.0});
  const Problem p({{"a", 10.0, 1.0, &ma}, {"b", 8.0, 3.0, &mb}});
  const Eigen::MatrixXd j = p.weighted_jacobian(vec({0.1, 0.2}));
  CHECK(j(0, 0) == Approx(-std::sqrt(0.25) * 0.2));
  CHECK(j(0, 1) == 0.0);
  CHECK(j(1, 1) == Approx(std::sqrt(0.75) / 8.0));
  // J^T J is half the Gauss-Newton part of the squared Hessian (O3) at an exact fit.
  const QuadraticResponse mc = linear(10.0, {1.0, 3.0});
  const Problem q({{"c", 10.0, 1.0, &mc}});
  const Eigen::MatrixXd jq = q.weighted_jacobian(vec({0.0, 0.0}));
  CHECK((2.0 * jq.transpose() * jq - q.squared_hessian(vec({0.0, 0.0}))).norm() < 1e-15);
}

TEST_CASE("Objective kinds parse by name", "[optimizer][problem]") {
  CHECK(objective_kind_from_string("absolute") == ObjectiveKind::absolute_relative);
  CHECK(objective_kind_from_string("squared") == ObjectiveKind::squared_relative);
  CHECK(std::string(to_string(ObjectiveKind::squared_relative)) == "squared");
  CHECK_THROWS_WITH(objective_kind_from_string("l1"), Contains("absolute, squared"));
}
