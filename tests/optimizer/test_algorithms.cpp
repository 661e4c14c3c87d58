// Every algorithm on problems with analytic minimisers; bounds; NLopt against Ipopt; seeded
// multistart.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "optimizer/models.hpp"

using namespace demcal::optimizer;
using namespace demcal::optimizer::test;

namespace {

/// Three targets, two factors, separable and conflicting in x1 (docs/optimizer.md, example):
///   m1 = m2 = 2 + x1 with E1 = 2.5, E2 = 1.5;  m3 = 4 + x2 with E3 = 4.4.
/// Squared: x1* solves (x1 - 0.5)/2.5^2 + (x1 + 0.5)/1.5^2 = 0, x2* = 0.4.
/// Absolute: (|0.5 - x1|/2.5 + |0.5 + x1|/1.5)/3 decreases up to x1 = -0.5 and increases after,
/// so x1* = -0.5 with value (1/2.5)/3; again x2* = 0.4.
struct Conflict {
  QuadraticResponse m12 = linear(2.0, {1.0, 0.0});
  QuadraticResponse m3 = linear(4.0, {0.0, 1.0});
  Problem problem() const {
    return Problem({{"E1", 2.5, 1.0, &m12}, {"E2", 1.5, 1.0, &m12}, {"E3", 4.4, 1.0, &m3}});
  }
  static double x1_squared() {
    const double a = 1.0 / (2.5 * 2.5), b = 1.0 / (1.5 * 1.5);
    return 0.5 * (a - b) / (a + b);
  }
  static double f_squared() {
    const double x1 = x1_squared();
    const double r1 = (0.5 - x1) / 2.5, r2 = (-0.5 - x1) / 1.5;
    return (r1 * r1 + r2 * r2) / 3.0;
  }
};

const std::vector<std::string> kAll{"cobyla", "bobyqa", "slsqp", "direct", "crs2", "ipopt"};

} // namespace

TEST_CASE("Every algorithm finds the squared-error minimum of a conflicting linear problem",
          "[optimizer][algorithms]") {
  const Conflict c;
  const Problem p = c.problem();
  for (const std::string& alg : kAll) {
    INFO(alg);
    const Summary s = solve(p, options_for(alg));
    CHECK(s.status == Status::tolerance_not_reached);
    CHECK(s.min_objective == Approx(Conflict::f_squared()).epsilon(1e-8));
    CHECK(s.x_min[0] == Approx(Conflict::x1_squared()).margin(1e-6));
    CHECK(s.x_min[1] == Approx(0.4).margin(1e-6));
    // Not in tolerance: the reported optimum is the minimiser itself.
    CHECK(s.x == s.x_min);
    CHECK(s.intervals.empty());
    CHECK(s.evaluations > 0);
  }
}

TEST_CASE("Every algorithm finds the absolute-error (Eq. 18) minimum", "[optimizer][algorithms]") {
  const Conflict c;
  const Problem p = c.problem();
  for (const std::string& alg : kAll) {
    INFO(alg);
    Options o = options_for(alg);
    o.objective = ObjectiveKind::absolute_relative;
    const Summary s = solve(p, o);
    CHECK(s.status == Status::tolerance_not_reached);
    CHECK(s.objective_kind == ObjectiveKind::absolute_relative);
    CHECK(s.min_objective == Approx(0.4 / 3.0).epsilon(1e-6));
    CHECK(s.x_min[0] == Approx(-0.5).margin(1e-5));
    CHECK(s.x_min[1] == Approx(0.4).margin(1e-5));
    REQUIRE(s.targets.size() == 3);
    // At x1 = -0.5 target E2 is matched exactly and E1 is off by 1/2.5 = 40 %.
    CHECK(s.targets[0].error_percent == Approx(40.0).epsilon(1e-4));
    CHECK(s.targets[1].error_percent == Approx(0.0).margin(1e-3));
  }
}

TEST_CASE("Bounds are respected when the unconstrained optimum lies outside the box",
          "[optimizer][algorithms][bounds]") {
  // m = 10 + x1 + x2/2 reaches E = 12 only at x1 + x2/2 = 2, outside [-1,1]^2 and outside the
  // custom box; the error decreases monotonically towards the upper corner of either box.
  const QuadraticResponse m = linear(10.0, {1.0, 0.5});
  const Problem coded({{"E", 12.0, 1.0, &m}});
  const Problem boxed({{"E", 12.0, 1.0, &m}}, vec({-0.5, -1.0}), vec({0.25, 0.5}));
  for (const std::string& alg : kAll) {
    for (const Problem* p : {&coded, &boxed}) {
      INFO(alg << " box upper " << p->upper().transpose());
      Options o = options_for(alg);
      o.multistart = 4;
      const Summary s = solve(*p, o);
      CHECK(s.status == Status::tolerance_not_reached);
      CHECK(s.x[0] == Approx(p->upper()[0]).margin(1e-7));
      CHECK(s.x[1] == Approx(p->upper()[1]).margin(1e-7));
      for (const StartResult& r : s.starts) {
        CHECK(p->contains(r.start));
        CHECK(p->contains(r.x));
      }
      CHECK(p->contains(s.x));
    }
  }
}

TEST_CASE("NLopt and Ipopt agree on the nearest-centre optimum of a curved problem",
          "[optimizer][algorithms][ipopt]") {
  // Two curved targets, three factors: the in-tolerance set is a curved tube that misses the
  // centre (errors at x = 0 are 13 % and 11 %), so the reported point sits on its boundary.
  const QuadraticResponse a{
      10.0, vec({2.0, 1.0, -0.5}),
      (Eigen::MatrixXd(3, 3) << 0.8, 0.3, 0.0, 0.3, -0.4, 0.2, 0.0, 0.2, 0.6).finished()};
  const QuadraticResponse b{
      5.0, vec({0.5, 0.0, -1.0}),
      (Eigen::MatrixXd(3, 3) << -0.2, 0.0, 0.1, 0.0, 0.5, 0.0, 0.1, 0.0, 0.3).finished()};
  const Problem p({{"a", 11.5, 1.0, &a}, {"b", 5.6, 1.0, &b}});
  Options base;
  base.compute_intervals = false;
  base.algorithm = "ipopt";
  const Summary ref = solve(p, base);
  REQUIRE(ref.status == Status::in_tolerance);
  // Independent check of the reference: the RMS constraint is active and x is a KKT point of
  // min |x|^2 s.t. c(x) <= 0, i.e. x = -mu grad c with mu > 0, so x and grad c are anti-parallel
  // (grad c is proportional to the squared-objective gradient).
  CHECK(ref.error == Approx(base.tolerance).epsilon(1e-7));
  const Eigen::VectorXd gc = p.squared_gradient(ref.x);
  CHECK(ref.x.dot(gc) / (ref.x.norm() * gc.norm()) == Approx(-1.0).epsilon(1e-7));

  for (const std::string alg : {"slsqp", "cobyla", "bobyqa", "direct", "crs2"}) {
    INFO(alg);
    Options o = base;
    o.algorithm = alg;
    const Summary s = solve(p, o);
    REQUIRE(s.status == Status::in_tolerance);
    CHECK(std::abs(s.objective - ref.objective) < 1e-6);
    CHECK((s.x - ref.x).lpNorm<Eigen::Infinity>() < 1e-5);
  }
}

TEST_CASE("NLopt and Ipopt agree on the minimum of a curved problem out of tolerance",
          "[optimizer][algorithms][ipopt]") {
  // Three curved targets on two factors cannot all be met: a unique interior least-squares point.
  const QuadraticResponse a{10.0, vec({1.0, 0.5}),
                            (Eigen::MatrixXd(2, 2) << 1.0, 0.2, 0.2, 0.5).finished()};
  const QuadraticResponse b{8.0, vec({-1.0, 0.8}),
                            (Eigen::MatrixXd(2, 2) << 0.4, 0.0, 0.0, -0.3).finished()};
  const QuadraticResponse c{6.0, vec({0.3, -1.2}),
                            (Eigen::MatrixXd(2, 2) << 0.0, 0.5, 0.5, 0.2).finished()};
  const Problem p({{"a", 11.0, 1.0, &a}, {"b", 7.0, 2.0, &b}, {"c", 7.5, 1.0, &c}});
  const Summary ref = solve(p, options_for("ipopt"));
  REQUIRE(ref.status == Status::tolerance_not_reached);
  REQUIRE(ref.min_objective > 1e-4);
  CHECK(p.squared_gradient(ref.x_min).norm() < 1e-8); // interior stationary point
  for (const std::string alg : {"slsqp", "cobyla", "bobyqa", "direct", "crs2"}) {
    INFO(alg);
    const Summary s = solve(p, options_for(alg));
    CHECK(std::abs(s.min_objective - ref.min_objective) < 1e-6);
    CHECK((s.x_min - ref.x_min).lpNorm<Eigen::Infinity>() < 1e-5);
  }
}

TEST_CASE("Multistart is deterministic for a seed and documented in its mapping",
          "[optimizer][algorithms][multistart]") {
  // A 1-target, 3-factor problem: the minimiser is a plane, so each start ends somewhere else on
  // it and the end points reveal any non-determinism.
  const QuadraticResponse m{
      10.0, vec({2.0, 1.0, 0.5}),
      (Eigen::MatrixXd(3, 3) << 0.5, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0).finished()};
  const Problem p({{"E", 11.0, 1.0, &m}}, vec({-1.0, -0.5, 0.0}), vec({1.0, 1.0, 2.0}));
  for (const std::string alg : {"slsqp", "crs2", "ipopt"}) {
    INFO(alg);
    Options o = options_for(alg);
    o.multistart = 6;
    o.seed = 42;
    const Summary s1 = solve(p, o);
    const Summary s2 = solve(p, o);
    REQUIRE(s1.starts.size() == 6);
    REQUIRE(s2.starts.size() == 6);
    for (std::size_t i = 0; i < 6; ++i) {
      CHECK(s1.starts[i].start == s2.starts[i].start);
      CHECK(s1.starts[i].x == s2.starts[i].x);
      CHECK(p.contains(s1.starts[i].start));
    }
    CHECK(s1.x == s2.x);
    CHECK(s1.evaluations == s2.evaluations);
    // The first start is the design centre clipped to the box: (0, 0, 0) here.
    CHECK(s1.starts[0].start == vec({0.0, 0.0, 0.0}));
    // Start i >= 1, factor j: lower_j + u (upper_j - lower_j), u = (draw >> 11) 2^-53 from one
    // std::mt19937_64(seed) stream, factor by factor.
    std::mt19937_64 gen(42);
    for (std::size_t i = 1; i < 6; ++i)
      for (Eigen::Index j = 0; j < 3; ++j) {
        const double u = static_cast<double>(gen() >> 11) * 0x1.0p-53;
        CHECK(s1.starts[i].start[j] == p.lower()[j] + u * (p.upper()[j] - p.lower()[j]));
      }
    o.seed = 43;
    const Summary s3 = solve(p, o);
    CHECK(s3.starts[1].start != s1.starts[1].start);
    // Different seeds, different starts, same nearest-centre optimum: it does not depend on
    // where the minimisations ended.
    CHECK((s3.x - s1.x).lpNorm<Eigen::Infinity>() < 1e-6);
  }
}

TEST_CASE("DIRECT runs once whatever the multistart count", "[optimizer][algorithms][multistart]") {
  const Conflict c;
  Options o = options_for("direct");
  o.multistart = 5;
  CHECK(solve(c.problem(), o).starts.size() == 1);
}
