// Plackett-Burman designs: the printed generator, balance, orthogonality, aliasing with 2FIs.
#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "demcal/doe/design.hpp"
#include "demcal/util/error.hpp"

using namespace demcal::doe;

namespace {

// All N - 1 columns (factors then dummies).
Eigen::MatrixXd all_columns(const Design& d) {
  Eigen::MatrixXd m(d.coded.rows(), d.coded.cols() + d.dummy.cols());
  m << d.coded, d.dummy;
  return m;
}

std::string signs(const Eigen::RowVectorXd& row) {
  std::string s;
  for (Eigen::Index j = 0; j < row.size(); ++j)
    s += row(j) > 0 ? '+' : '-';
  return s;
}

void check_balance_and_orthogonality(std::size_t n) {
  const Design d = plackett_burman(n, n - 1);
  const Eigen::MatrixXd x = all_columns(d);
  REQUIRE(x.rows() == static_cast<Eigen::Index>(n));
  REQUIRE(x.cols() == static_cast<Eigen::Index>(n - 1));
  CHECK((x.array().abs() == 1.0).all());
  // Balance: each column sums to zero.
  CHECK(x.colwise().sum().cwiseAbs().maxCoeff() == 0.0);
  // Orthogonality: X^T X = N I, exactly (integers).
  const Eigen::MatrixXd xtx = x.transpose() * x;
  const Eigen::MatrixXd ni = static_cast<double>(n) * Eigen::MatrixXd::Identity(x.cols(), x.cols());
  CHECK((xtx - ni).cwiseAbs().maxCoeff() == 0.0);
  // With the intercept the design is a Hadamard matrix: H H^T = N I as well.
  Eigen::MatrixXd h(x.rows(), x.cols() + 1);
  h << Eigen::VectorXd::Ones(x.rows()), x;
  CHECK((h * h.transpose() - static_cast<double>(n) * Eigen::MatrixXd::Identity(h.rows(), h.rows()))
            .cwiseAbs()
            .maxCoeff() == 0.0);
}

} // namespace

TEST_CASE("PB-12 is Plackett and Burman's cyclic design", "[pb]") {
  const Design d = plackett_burman(12, 11);
  const Eigen::MatrixXd x = all_columns(d);
  CHECK(d.kind == "pb12");
  CHECK(signs(x.row(0)) == "++-+++---+-");
  // Rows 2..11 are successive cyclic shifts of the generator, row 12 is all minus.
  for (Eigen::Index r = 1; r < 11; ++r)
    for (Eigen::Index j = 0; j < 11; ++j)
      CHECK(x(r, j) == x(r - 1, (j + 10) % 11));
  CHECK(signs(x.row(1)) == "-++-+++---+");
  CHECK(signs(x.row(11)) == "-----------");
}

TEST_CASE("PB-20 and PB-24 generators are + at 0 and the quadratic residues", "[pb]") {
  // Quadratic residues mod 19: {1, 4, 5, 6, 7, 9, 11, 16, 17}; mod 23: {1, 2, 3, 4, 6, 8, 9, 12,
  // 13, 16, 18}. These are the rows printed by Plackett and Burman (1946).
  CHECK(signs(all_columns(plackett_burman(20, 19)).row(0)) == "++--++++-+-+----++-");
  CHECK(signs(all_columns(plackett_burman(24, 23)).row(0)) == "+++++-+-++--++--+-+----");
}

TEST_CASE("PB-12 columns are balanced and orthogonal", "[pb]") {
  check_balance_and_orthogonality(12);
}
TEST_CASE("PB-20 columns are balanced and orthogonal", "[pb]") {
  check_balance_and_orthogonality(20);
}
TEST_CASE("PB-24 columns are balanced and orthogonal", "[pb]") {
  check_balance_and_orthogonality(24);
}

TEST_CASE("PB-12 main effects correlate +-1/3 with every two-factor interaction not involving them",
          "[pb]") {
  const Eigen::MatrixXd x = all_columns(plackett_burman(12, 11));
  const Eigen::Index k = x.cols();
  auto corr = [](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const Eigen::VectorXd ac = a.array() - a.mean(), bc = b.array() - b.mean();
    return ac.dot(bc) / std::sqrt(ac.squaredNorm() * bc.squaredNorm());
  };
  int checked = 0;
  for (Eigen::Index i = 0; i < k; ++i)
    for (Eigen::Index j = 0; j < k; ++j)
      for (Eigen::Index l = j + 1; l < k; ++l) {
        if (j == i || l == i) continue;
        const Eigen::VectorXd inter = x.col(j).cwiseProduct(x.col(l));
        CHECK(std::abs(corr(x.col(i), inter)) == Approx(1.0 / 3.0).epsilon(1e-12));
        ++checked;
      }
  CHECK(checked == 11 * 45); // 11 main effects x C(10, 2) interactions each
}

TEST_CASE("PB factor and dummy columns", "[pb]") {
  SECTION("7 factors give 12 runs, never 8") {
    const Design d = plackett_burman(7);
    CHECK(d.runs() == 12);
    CHECK(d.factors() == 7);
    CHECK(d.kind == "pb12");
    CHECK(d.dummy_names == std::vector<std::string>{"dummy1", "dummy2", "dummy3", "dummy4"});
    REQUIRE(d.dummy.cols() == 4);
    // The dummies are columns 8..11 of the full design.
    const Eigen::MatrixXd full = all_columns(plackett_burman(12, 11));
    CHECK((d.coded - full.leftCols(7)).cwiseAbs().maxCoeff() == 0.0);
    CHECK((d.dummy - full.rightCols(4)).cwiseAbs().maxCoeff() == 0.0);
    CHECK(d.center_points == 0);
    CHECK(d.run_order.size() == 12);
  }
  SECTION("the smallest N with N - 1 >= k") {
    CHECK(plackett_burman(1).runs() == 12);
    CHECK(plackett_burman(11).runs() == 12);
    CHECK(plackett_burman(11).dummy_names.empty());
    CHECK(plackett_burman(12).runs() == 20);
    CHECK(plackett_burman(19).runs() == 20);
    CHECK(plackett_burman(20).runs() == 24);
    CHECK(plackett_burman(23).runs() == 24);
  }
  SECTION("refusals") {
    CHECK_THROWS_WITH(plackett_burman(12, 12), Catch::Contains("pb20"));
    CHECK_THROWS_AS(plackett_burman(16, 5), demcal::InputError);
    CHECK_THROWS_AS(plackett_burman(24), demcal::InputError);
    CHECK_THROWS_AS(plackett_burman(12, 0), demcal::InputError);
  }
  SECTION("centre points extend the dummy columns with zeros") {
    const Design d = add_center_points(plackett_burman(5), 2);
    CHECK(d.runs() == 14);
    CHECK(d.center_points == 2);
    CHECK(d.dummy.rows() == 14);
    CHECK(d.coded.bottomRows(2).cwiseAbs().maxCoeff() == 0.0);
    CHECK(d.dummy.bottomRows(2).cwiseAbs().maxCoeff() == 0.0);
  }
}
