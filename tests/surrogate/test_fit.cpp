// Fitting: exact recovery, refusals, derivatives, natural units, canonical analysis.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "demcal/doe/design.hpp"
#include "demcal/surrogate/response_surface.hpp"
#include "demcal/util/error.hpp"
#include "helpers.hpp"

using namespace demcal::surrogate;
using demcal::InputError;
namespace doe = demcal::doe;

namespace {

// Responses of the polynomial with coefficients b (in the basis's term order) at coded points.
Eigen::VectorXd polynomial(const Basis& basis, const Eigen::VectorXd& b, const Eigen::MatrixXd& x) {
  return basis.matrix(x) * b;
}

Eigen::VectorXd known_coefficients(std::size_t p) {
  Eigen::VectorXd b(static_cast<Eigen::Index>(p));
  for (Eigen::Index i = 0; i < b.size(); ++i)
    b(i) = 0.5 + 1.25 * static_cast<double>(i) * (i % 2 == 0 ? 1.0 : -1.0);
  return b;
}

void check_recovery(ModelKind kind, const doe::Design& d) {
  const doe::FactorSpace space = test::unit_space(d.factors());
  const Basis basis(kind, space.names());
  const Eigen::VectorXd b = known_coefficients(basis.size());
  const Eigen::VectorXd y = polynomial(basis, b, d.coded);
  const ResponseSurface s = ResponseSurface::fit(kind, space, d.coded, y, "E_t");
  REQUIRE(s.coefficients().size() == b.size());
  CHECK((s.coefficients() - b).cwiseAbs().maxCoeff() < 1e-11);
  CHECK(s.diagnostics().sse < 1e-20);
  CHECK(s.diagnostics().r2 == Approx(1.0).epsilon(1e-12));
  CHECK(s.response() == "E_t");
}

} // namespace

TEST_CASE("exact recovery of known polynomial coefficients", "[fit]") {
  SECTION("linear (seed Eq. 17) on PB-12 with 7 factors") {
    check_recovery(ModelKind::linear, doe::plackett_burman(7));
  }
  SECTION("linear on a Latin hypercube") {
    check_recovery(ModelKind::linear, doe::latin_hypercube(10, 3));
  }
  SECTION("interaction on a 2^4 full factorial") {
    check_recovery(ModelKind::interaction, doe::full_factorial(4));
  }
  SECTION("quadratic on Box-Behnken k = 3..7") {
    for (std::size_t k = 3; k <= 7; ++k)
      check_recovery(ModelKind::quadratic, doe::box_behnken(k));
  }
  SECTION("quadratic on every central composite type") {
    for (doe::CcdType t : {doe::CcdType::rotatable, doe::CcdType::face, doe::CcdType::inscribed})
      check_recovery(ModelKind::quadratic, doe::central_composite(3, t, 2));
  }
}

TEST_CASE("models the design cannot support are refused with a supporting design named",
          "[fit][refusal]") {
  const doe::Design pb = doe::plackett_burman(7);
  const doe::FactorSpace space = test::unit_space(7);
  const Eigen::VectorXd y = Eigen::VectorXd::LinSpaced(12, 1.0, 12.0);
  CHECK_THROWS_WITH(ResponseSurface::fit(ModelKind::quadratic, space, pb.coded, y),
                    Catch::Contains("quadratic needs a design with 3 levels such as bbd or ccd"));
  CHECK_THROWS_WITH(ResponseSurface::fit(ModelKind::interaction, space, pb.coded, y),
                    Catch::Contains("29 runs") && Catch::Contains("ff"));
  // Quadratic on a two-level design with enough runs is still refused (squares = intercept).
  const doe::Design ff = doe::full_factorial(4); // 16 runs >= 15 terms
  CHECK_THROWS_WITH(ResponseSurface::fit(ModelKind::quadratic, test::unit_space(4), ff.coded,
                                         Eigen::VectorXd::LinSpaced(16, 0.0, 1.0)),
                    Catch::Contains("2 levels") && Catch::Contains("bbd or ccd"));
  // A three-level design that is still rank deficient: Box-Behnken without centre points.
  const doe::Design bbd = doe::box_behnken(3, 0);
  CHECK_THROWS_WITH(ResponseSurface::fit(ModelKind::quadratic, test::unit_space(3), bbd.coded,
                                         Eigen::VectorXd::LinSpaced(12, 0.0, 1.0)),
                    Catch::Contains("rank 9 < 10") && Catch::Contains("centre point"));
  // Too few runs for a linear model.
  CHECK_THROWS_WITH(ResponseSurface::fit(ModelKind::linear, test::unit_space(3),
                                         pb.coded.topLeftCorner(3, 3), Eigen::Vector3d(1, 2, 3)),
                    Catch::Contains("at least 4 runs"));
  const Estimability e = check_estimable(ModelKind::quadratic, bbd.coded, {"a", "b", "c"});
  CHECK_FALSE(e.estimable);
  CHECK(e.rank == 9);
  CHECK(
      check_estimable(ModelKind::quadratic, doe::box_behnken(3).coded, {"a", "b", "c"}).estimable);
}

TEST_CASE("fit input checks", "[fit][refusal]") {
  const doe::Design ff = doe::full_factorial(2);
  CHECK_THROWS_WITH(ResponseSurface::fit(ModelKind::linear, test::unit_space(2), ff.coded,
                                         Eigen::Vector3d(1, 2, 3)),
                    Catch::Contains("4 design runs but 3 responses"));
  CHECK_THROWS_WITH(ResponseSurface::fit(ModelKind::linear, test::unit_space(2), ff.coded,
                                         Eigen::Vector4d(1, NAN, 3, 4)),
                    Catch::Contains("run 2") && Catch::Contains("not a finite"));
}

TEST_CASE("analytic gradient and Hessian match finite differences", "[fit][derivatives]") {
  const doe::Design d = doe::box_behnken(4);
  const doe::FactorSpace space = test::unit_space(4);
  std::mt19937_64 rng(5);
  Eigen::VectorXd y(static_cast<Eigen::Index>(d.runs()));
  for (Eigen::Index i = 0; i < y.size(); ++i) {
    const auto x = [&](Eigen::Index j) { return d.coded(i, j); };
    y(i) = std::exp(0.3 * x(0)) + x(1) * x(2) - 0.7 * x(3) * x(3) +
           0.01 * static_cast<double>(rng() % 100);
  }
  for (ModelKind kind : {ModelKind::linear, ModelKind::interaction, ModelKind::quadratic}) {
    CAPTURE(to_string(kind));
    const ResponseSurface s = ResponseSurface::fit(kind, space, d.coded, y);
    for (const Eigen::Vector4d& x0 :
         {Eigen::Vector4d(0.1, -0.4, 0.7, 0.3), Eigen::Vector4d(-0.9, 0.2, 0.0, -0.6)}) {
      const double h = 1e-5;
      const Eigen::VectorXd g = s.gradient(x0);
      const Eigen::MatrixXd hess = s.hessian(x0);
      for (Eigen::Index i = 0; i < 4; ++i) {
        const Eigen::VectorXd e = h * Eigen::VectorXd::Unit(4, i);
        const double fd = (s.predict(x0 + e) - s.predict(x0 - e)) / (2 * h);
        CHECK(g(i) == Approx(fd).margin(1e-8));
        const Eigen::VectorXd dg = (s.gradient(x0 + e) - s.gradient(x0 - e)) / (2 * h);
        for (Eigen::Index j = 0; j < 4; ++j)
          CHECK(hess(j, i) == Approx(dg(j)).margin(1e-8));
      }
      CHECK((hess - hess.transpose()).cwiseAbs().maxCoeff() == 0.0);
      // The exact second-order form the optimiser takes: c + b^T x + x^T A x / 2.
      const QuadraticForm q = s.quadratic_form();
      CHECK(q.c + q.b.dot(x0) + 0.5 * x0.dot(q.a * x0) == Approx(s.predict(x0)).epsilon(1e-13));
      CHECK((q.a - hess).cwiseAbs().maxCoeff() == 0.0);
      if (kind == ModelKind::linear) CHECK(hess.cwiseAbs().maxCoeff() == 0.0);
      if (kind == ModelKind::interaction) CHECK(hess.diagonal().cwiseAbs().maxCoeff() == 0.0);
    }
  }
}

TEST_CASE("prediction in natural units goes through the factor coding", "[fit][natural]") {
  const doe::FactorSpace space(
      {{"e", 0.2, 0.6, doe::Scale::linear}, {"dgamma", 1e-3, 1e-1, doe::Scale::log}});
  const doe::Design d = doe::central_composite(2, doe::CcdType::face, 3);
  const Basis basis(ModelKind::quadratic, space.names());
  const Eigen::VectorXd b = known_coefficients(basis.size());
  const Eigen::MatrixXd natural = space.decode_rows(d.coded);
  const ResponseSurface s = ResponseSurface::fit_natural(ModelKind::quadratic, space, natural,
                                                         polynomial(basis, b, d.coded));
  CHECK((s.coefficients() - b).cwiseAbs().maxCoeff() < 1e-11);
  // At e = 0.4 (coded 0) and dgamma = 0.01 (coded 0, the geometric mean) the model is b0.
  CHECK(s.predict_natural(Eigen::Vector2d(0.4, 0.01)) == Approx(b(0)).epsilon(1e-12));
  const Eigen::Vector2d x(0.3, -0.8);
  CHECK(s.predict_natural(space.decode(x)) == Approx(s.predict(x)).epsilon(1e-12));
  CHECK(s.predict_natural_with_error(space.decode(x)).value == Approx(s.predict(x)).epsilon(1e-12));
}

TEST_CASE("canonical analysis of a quadratic surface", "[fit][canonical]") {
  // y = 5 - (x1 - 0.2)^2 - 2 (x2 + 0.1)^2 + 0.5 (x1 - 0.2)(x2 + 0.1): a maximum at (0.2, -0.1).
  const doe::Design d = doe::central_composite(2, doe::CcdType::rotatable, 3);
  Eigen::VectorXd y(static_cast<Eigen::Index>(d.runs()));
  for (Eigen::Index i = 0; i < y.size(); ++i) {
    const double u = d.coded(i, 0) - 0.2, v = d.coded(i, 1) + 0.1;
    y(i) = 5.0 - u * u - 2.0 * v * v + 0.5 * u * v;
  }
  const ResponseSurface s =
      ResponseSurface::fit(ModelKind::quadratic, test::unit_space(2), d.coded, y);
  const auto c = s.canonical_analysis();
  REQUIRE(c);
  CHECK(c->nature == CanonicalAnalysis::Nature::maximum);
  REQUIRE(c->stationary_point);
  CHECK((*c->stationary_point)(0) == Approx(0.2).epsilon(1e-10));
  CHECK((*c->stationary_point)(1) == Approx(-0.1).epsilon(1e-10));
  CHECK(c->stationary_response == Approx(5.0).epsilon(1e-12));
  CHECK(s.gradient(*c->stationary_point).norm() < 1e-10);
  CHECK((c->eigenvalues.array() < 0.0).all());
  // A saddle and a ridge.
  for (Eigen::Index i = 0; i < y.size(); ++i)
    y(i) = d.coded(i, 0) * d.coded(i, 0) - d.coded(i, 1) * d.coded(i, 1);
  CHECK(ResponseSurface::fit(ModelKind::quadratic, test::unit_space(2), d.coded, y)
            .canonical_analysis()
            ->nature == CanonicalAnalysis::Nature::saddle);
  for (Eigen::Index i = 0; i < y.size(); ++i)
    y(i) = 1.0 + d.coded(i, 1) - d.coded(i, 0) * d.coded(i, 0);
  const auto ridge = ResponseSurface::fit(ModelKind::quadratic, test::unit_space(2), d.coded, y)
                         .canonical_analysis();
  CHECK(ridge->nature == CanonicalAnalysis::Nature::ridge);
  CHECK_FALSE(ridge->stationary_point);
  CHECK_FALSE(ResponseSurface::fit(ModelKind::linear, test::unit_space(2), d.coded, y)
                  .canonical_analysis());
}
