// Polynomial bases: term names, order, evaluation.
#include <catch2/catch.hpp>

#include "demcal/surrogate/basis.hpp"
#include "demcal/util/error.hpp"

using namespace demcal::surrogate;

TEST_CASE("term names and order", "[basis]") {
  const std::vector<std::string> f = {"e", "mu_pp", "f0"};
  CHECK(Basis(ModelKind::linear, f).term_names() ==
        std::vector<std::string>{"1", "e", "mu_pp", "f0"});
  CHECK(Basis(ModelKind::interaction, f).term_names() ==
        std::vector<std::string>{"1", "e", "mu_pp", "f0", "e*mu_pp", "e*f0", "mu_pp*f0"});
  CHECK(Basis(ModelKind::quadratic, f).term_names() ==
        std::vector<std::string>{"1", "e", "mu_pp", "f0", "e*mu_pp", "e*f0", "mu_pp*f0", "e^2",
                                 "mu_pp^2", "f0^2"});
  for (std::size_t k = 1; k <= 8; ++k) {
    std::vector<std::string> names;
    for (std::size_t i = 0; i < k; ++i)
      names.push_back(std::string("x").append(std::to_string(i + 1)));
    CHECK(Basis(ModelKind::linear, names).size() == k + 1);
    CHECK(Basis(ModelKind::interaction, names).size() == 1 + k + k * (k - 1) / 2);
    CHECK(Basis(ModelKind::quadratic, names).size() == (k + 1) * (k + 2) / 2);
    CHECK(term_count(ModelKind::quadratic, k) == (k + 1) * (k + 2) / 2);
  }
}

TEST_CASE("basis rows evaluate the terms", "[basis]") {
  const Basis b(ModelKind::quadratic, {"a", "b"});
  const Eigen::VectorXd f = b.row(Eigen::Vector2d(2.0, -3.0));
  // 1, a, b, a*b, a^2, b^2
  CHECK(f == (Eigen::VectorXd(6) << 1.0, 2.0, -3.0, -6.0, 4.0, 9.0).finished());
  Eigen::MatrixXd x(2, 2);
  x << 2.0, -3.0, 0.5, 1.0;
  const Eigen::MatrixXd m = b.matrix(x);
  CHECK(m.row(0) == f.transpose());
  CHECK(m.row(1) == (Eigen::RowVectorXd(6) << 1.0, 0.5, 1.0, 0.5, 0.25, 1.0).finished());
}

TEST_CASE("model kind names", "[basis]") {
  for (ModelKind k : {ModelKind::linear, ModelKind::interaction, ModelKind::quadratic})
    CHECK(parse_model_kind(to_string(k)) == k);
  CHECK_THROWS_WITH(parse_model_kind("cubic"), Catch::Contains("linear, interaction, quadratic"));
}
