// The in-tolerance set (O4): nearest-centre optimum, per-factor intervals and unconstrained
// directions against analytic answers.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "optimizer/models.hpp"

using namespace demcal::optimizer;
using namespace demcal::optimizer::test;

namespace {

const std::vector<std::string> kAll{"cobyla", "bobyqa", "slsqp", "direct", "crs2", "ipopt"};

} // namespace

TEST_CASE("Linear slab: nearest-centre optimum, intervals and the unconstrained factor",
          "[optimizer][tolerance]") {
  // y = 10 + 2 x1 + 0 x2 against E = 10: |r| = 0.2 |x1| <= 0.03 <=> |x1| <= 0.15; x2 is free.
  const QuadraticResponse m = linear(10.0, {2.0, 0.0});
  const Problem p({{"flow energy", 10.0, 1.0, &m}});
  for (const std::string& alg : kAll) {
    INFO(alg);
    const Summary s = solve(p, options_for(alg));
    REQUIRE(s.status == Status::in_tolerance);
    CHECK(s.x.norm() < 1e-9); // the centre itself is an exact fit
    REQUIRE(s.intervals.size() == 2);
    CHECK(s.intervals[0].lower == Approx(-0.15).margin(1e-7));
    CHECK(s.intervals[0].upper == Approx(0.15).margin(1e-7));
    CHECK(s.intervals[1].lower == Approx(-1.0).margin(1e-9));
    CHECK(s.intervals[1].upper == Approx(1.0).margin(1e-9));
    CHECK(s.intervals[0].converged);
    CHECK(s.intervals[1].converged);
    REQUIRE(s.directions.size() == 2);
    // J = [-0.2, 0]: e1 with sigma 0.2 (crossing the box changes the error by 0.4 > 0.03), and
    // e2 with sigma 0.
    CHECK(s.directions[0].singular_value == Approx(0.2));
    CHECK(s.directions[0].vector[0] == Approx(1.0));
    CHECK_FALSE(s.directions[0].unconstrained);
    CHECK(s.directions[1].singular_value == Approx(0.0).margin(1e-15));
    CHECK(s.directions[1].vector[1] == Approx(1.0));
    CHECK(s.directions[1].unconstrained);
    REQUIRE(s.targets.size() == 1);
    CHECK(s.targets[0].error_percent == Approx(0.0).margin(1e-7));
  }
}

TEST_CASE("Shifted slab: the optimum is the slab face nearest the centre",
          "[optimizer][tolerance]") {
  // E = 10.5: |0.5 - 2 x1| <= 0.315 <=> x1 in [0.0925, 0.4075]; nearest the centre: (0.0925, 0).
  const QuadraticResponse m = linear(10.0, {2.0, 0.0});
  const Problem p({{"E", 10.5, 1.0, &m}});
  for (const std::string& alg : kAll) {
    INFO(alg);
    Options o = options_for(alg);
    o.multistart = 3;
    const Summary s = solve(p, o);
    REQUIRE(s.status == Status::in_tolerance);
    CHECK(s.x[0] == Approx(0.0925).margin(1e-7));
    CHECK(s.x[1] == Approx(0.0).margin(1e-7));
    CHECK(s.error == Approx(0.03).epsilon(1e-6));
    CHECK(s.targets[0].error_percent == Approx(3.0).epsilon(1e-6));
    CHECK(s.intervals[0].lower == Approx(0.0925).margin(1e-7));
    CHECK(s.intervals[0].upper == Approx(0.4075).margin(1e-7));
    CHECK(s.min_objective < s.objective); // the minimiser fits better than the reported point
  }
}

TEST_CASE("A custom centre and a custom tolerance move the reported optimum",
          "[optimizer][tolerance]") {
  const QuadraticResponse m = linear(10.0, {2.0, 0.0});
  const Problem p({{"E", 10.5, 1.0, &m}});
  Options o;
  o.centre = vec({0.3, 0.5}); // inside the slab: it is its own nearest in-tolerance point
  Summary s = solve(p, o);
  CHECK(s.x[0] == Approx(0.3).margin(1e-8));
  CHECK(s.x[1] == Approx(0.5).margin(1e-8));
  o.centre = vec({0.9, -2.0}); // beyond the slab and the box: nearest is (0.4075, -1)
  s = solve(p, o);
  CHECK(s.x[0] == Approx(0.4075).margin(1e-7));
  CHECK(s.x[1] == Approx(-1.0).margin(1e-9));
  o = Options{};
  o.tolerance = 0.01; // |0.5 - 2 x1| <= 0.105 <=> x1 in [0.1975, 0.3025]
  s = solve(p, o);
  CHECK(s.x[0] == Approx(0.1975).margin(1e-7));
  CHECK(s.intervals[0].upper == Approx(0.3025).margin(1e-7));
}

TEST_CASE("A box that excludes the in-tolerance set is reported as not reached",
          "[optimizer][tolerance][bounds]") {
  // Slab |x1| <= 0.15 against the box x1 >= 0.2: the best point is x1 = 0.2 with 4 % error.
  const QuadraticResponse m = linear(10.0, {2.0, 0.0});
  const Problem p({{"E", 10.0, 1.0, &m}}, vec({0.2, -1.0}), vec({1.0, 1.0}));
  for (const std::string& alg : kAll) {
    INFO(alg);
    const Summary s = solve(p, options_for(alg));
    CHECK(s.status == Status::tolerance_not_reached);
    CHECK(s.x[0] == Approx(0.2).margin(1e-7));
    CHECK(s.targets[0].error_percent == Approx(4.0).epsilon(1e-5));
    CHECK(s.message.find("tolerance not reached") != std::string::npos);
  }
}

TEST_CASE("Two targets, absolute objective: mean Eq. 18 error within tolerance",
          "[optimizer][tolerance]") {
  // r1 = (1 - 2 x1)/11, r2 = -0.2 x2, w = 1/2 each. In-tolerance set:
  // |1 - 2 x1|/22 + 0.1 |x2| <= 0.03. Nearest the centre: x2 = 0, x1 = (1 - 0.66)/2 = 0.17.
  // Extents: x1 in [0.17, 0.83] (at x2 = 0); x2 in [-0.3, 0.3] (at x1 = 0.5, r1 = 0).
  const QuadraticResponse m1 = linear(10.0, {2.0, 0.0});
  const QuadraticResponse m2 = linear(10.0, {0.0, 2.0});
  const Problem p({{"a", 11.0, 1.0, &m1}, {"b", 10.0, 1.0, &m2}});
  for (const std::string& alg : kAll) {
    INFO(alg);
    Options o = options_for(alg);
    o.objective = ObjectiveKind::absolute_relative;
    const Summary s = solve(p, o);
    REQUIRE(s.status == Status::in_tolerance);
    CHECK(s.x[0] == Approx(0.17).margin(1e-6));
    CHECK(s.x[1] == Approx(0.0).margin(1e-6));
    CHECK(s.intervals[0].lower == Approx(0.17).margin(1e-6));
    CHECK(s.intervals[0].upper == Approx(0.83).margin(1e-6));
    CHECK(s.intervals[1].lower == Approx(-0.3).margin(1e-6));
    CHECK(s.intervals[1].upper == Approx(0.3).margin(1e-6));
  }
}

TEST_CASE("Two targets, squared objective: weighted RMS error within tolerance",
          "[optimizer][tolerance]") {
  // Same responses; in-tolerance set (r1^2 + r2^2)/2 <= 0.03^2. With d = 11 sqrt(2) 0.03:
  // x1 in [(1 - d)/2, (1 + d)/2] at x2 = 0, x2 in +-5 sqrt(2) 0.03 at x1 = 0.5.
  const QuadraticResponse m1 = linear(10.0, {2.0, 0.0});
  const QuadraticResponse m2 = linear(10.0, {0.0, 2.0});
  const Problem p({{"a", 11.0, 1.0, &m1}, {"b", 10.0, 1.0, &m2}});
  const double d = 11.0 * std::sqrt(2.0) * 0.03;
  const double x2max = 5.0 * std::sqrt(2.0) * 0.03;
  for (const std::string& alg : kAll) {
    INFO(alg);
    const Summary s = solve(p, options_for(alg));
    REQUIRE(s.status == Status::in_tolerance);
    CHECK(s.x[0] == Approx((1 - d) / 2).margin(1e-6));
    CHECK(s.x[1] == Approx(0.0).margin(1e-6));
    CHECK(s.error == Approx(0.03).epsilon(1e-6));
    CHECK(s.intervals[0].lower == Approx((1 - d) / 2).margin(1e-6));
    CHECK(s.intervals[0].upper == Approx((1 + d) / 2).margin(1e-6));
    CHECK(s.intervals[1].lower == Approx(-x2max).margin(1e-6));
    CHECK(s.intervals[1].upper == Approx(x2max).margin(1e-6));
  }
}

TEST_CASE("Directions: weakly and non-identified combinations are flagged",
          "[optimizer][tolerance][directions]") {
  SECTION("a factor with a small effect is unconstrained, a strong one is not") {
    // J = sqrt(1/2) diag(-0.2, -0.001, 0): crossing the box along e2 changes the error by
    // 2 * 0.000707 < 0.03, along e1 by 0.283.
    const QuadraticResponse m1 = linear(10.0, {2.0, 0.0, 0.0});
    const QuadraticResponse m2 = linear(10.0, {0.0, 0.01, 0.0});
    const Problem p({{"a", 10.0, 1.0, &m1}, {"b", 10.0, 1.0, &m2}});
    const Summary s = solve(p, Options{});
    REQUIRE(s.directions.size() == 3);
    CHECK(s.directions[0].singular_value == Approx(0.2 / std::sqrt(2.0)));
    CHECK(s.directions[0].vector[0] == Approx(1.0));
    CHECK_FALSE(s.directions[0].unconstrained);
    CHECK(s.directions[1].singular_value == Approx(0.001 / std::sqrt(2.0)));
    CHECK(s.directions[1].vector[1] == Approx(1.0));
    CHECK(s.directions[1].unconstrained);
    CHECK(s.directions[2].singular_value == 0.0);
    CHECK(s.directions[2].vector[2] == Approx(1.0));
    CHECK(s.directions[2].unconstrained);
  }
  SECTION("one target constrains only the sum of two factors") {
    // y = 10 + x1 + x2: only x1 + x2 is identified; x1 - x2 is the null direction.
    const QuadraticResponse m = linear(10.0, {1.0, 1.0});
    const Problem p({{"E", 10.0, 1.0, &m}});
    const Summary s = solve(p, Options{});
    REQUIRE(s.directions.size() == 2);
    const double h = 1.0 / std::sqrt(2.0);
    CHECK(s.directions[0].singular_value == Approx(std::sqrt(2.0) / 10.0));
    CHECK(s.directions[0].vector[0] == Approx(h));
    CHECK(s.directions[0].vector[1] == Approx(h));
    CHECK_FALSE(s.directions[0].unconstrained);
    // Sign convention: the largest-magnitude (here the first) component is positive.
    CHECK(s.directions[1].vector[0] == Approx(h));
    CHECK(s.directions[1].vector[1] == Approx(-h));
    CHECK(s.directions[1].unconstrained);
    // |x1 + x2| <= 0.3 lets each factor alone cover the whole box, the other compensating.
    CHECK(s.intervals[0].lower == Approx(-1.0).margin(1e-7));
    CHECK(s.intervals[1].upper == Approx(1.0).margin(1e-7));
  }
}

TEST_CASE("Seven factors, one target: the optimum is unique, the minimiser is not",
          "[optimizer][tolerance]") {
  // The calibration the seed paper runs: 7 parameters against one flow energy. The minimisers
  // form a 6-dimensional manifold; the nearest-centre point along the gradient is unique:
  // x = (E(1 - tol) - c) b / |b|^2 for a linear response below the measurement.
  Eigen::VectorXd b(7);
  b << 1.5, -0.8, 0.3, 0.0, 2.0, -0.1, 0.6;
  const QuadraticResponse m(100.0, b);
  const Problem p({{"BFE", 104.0, 1.0, &m}});
  Options o = options_for("slsqp");
  o.multistart = 8;
  o.seed = 7;
  const Summary s = solve(p, o);
  REQUIRE(s.status == Status::in_tolerance);
  const Eigen::VectorXd expected = (104.0 * 0.97 - 100.0) * b / b.squaredNorm();
  CHECK((s.x - expected).lpNorm<Eigen::Infinity>() < 1e-7);
  // The multistart ends differ (manifold of minimisers) while the report does not.
  double spread = 0.0;
  for (const StartResult& r : s.starts)
    spread = std::max(spread, (r.x - s.x_min).norm());
  CHECK(spread > 1e-3);
  int unconstrained = 0;
  for (const Direction& d : s.directions)
    unconstrained += d.unconstrained ? 1 : 0;
  CHECK(unconstrained == 6);
  // The factor with no effect spans the whole box.
  CHECK(s.intervals[3].lower == Approx(-1.0).margin(1e-7));
  CHECK(s.intervals[3].upper == Approx(1.0).margin(1e-7));
}
