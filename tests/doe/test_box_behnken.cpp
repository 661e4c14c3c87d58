// Box-Behnken designs: Box and Behnken (1960) run counts, structure and estimability.
#include <catch2/catch.hpp>
#include <set>

#include "demcal/doe/design.hpp"
#include "demcal/util/error.hpp"
#include "helpers.hpp"

using namespace demcal::doe;

TEST_CASE("Box-Behnken run and centre-point counts for k = 3..7", "[bbd]") {
  struct Row {
    std::size_t k, edge, center, total;
  };
  // 12/24/40/48/56 non-centre runs; BB 1960 centre points 3/3/6/6/6. Not the every-pair variant
  // (60 and 84 runs at k = 6 and 7).
  for (const Row r : {Row{3, 12, 3, 15}, Row{4, 24, 3, 27}, Row{5, 40, 6, 46}, Row{6, 48, 6, 54},
                      Row{7, 56, 6, 62}}) {
    CAPTURE(r.k);
    const Design d = box_behnken(r.k);
    CHECK(d.kind == "bbd");
    CHECK(d.runs() == r.total);
    CHECK(d.factors() == r.k);
    CHECK(d.center_points == r.center);
    CHECK(box_behnken_center_points(r.k) == r.center);
    Eigen::Index zero_rows = 0;
    for (Eigen::Index i = 0; i < d.coded.rows(); ++i)
      zero_rows += d.coded.row(i).cwiseAbs().maxCoeff() == 0.0 ? 1 : 0;
    CHECK(zero_rows == static_cast<Eigen::Index>(r.center));
    CHECK(box_behnken(r.k, 0).runs() == r.edge);
  }
}

TEST_CASE("Box-Behnken designs are three-level and balanced", "[bbd]") {
  for (std::size_t k = 3; k <= 7; ++k) {
    CAPTURE(k);
    const Design d = box_behnken(k, 0);
    const std::size_t m = k <= 5 ? 2 : 3; // pairs or triples
    for (Eigen::Index r = 0; r < d.coded.rows(); ++r)
      CHECK(static_cast<std::size_t>((d.coded.row(r).array() != 0.0).count()) == m);
    for (Eigen::Index j = 0; j < d.coded.cols(); ++j) {
      std::set<double> levels(d.coded.col(j).data(), d.coded.col(j).data() + d.coded.rows());
      CHECK(levels == std::set<double>{-1.0, 0.0, 1.0});
      CHECK(d.coded.col(j).sum() == 0.0);
      // Every factor is varied in the same number of blocks (k = 6: 3 of the 6 triples; k = 7: 3 of
      // the 7 triples; pairs: k - 1 pairs).
      const auto nonzero = (d.coded.col(j).array() != 0.0).count();
      CHECK(nonzero == static_cast<Eigen::Index>(k <= 5 ? 4 * (k - 1) : 8 * 3));
    }
  }
}

TEST_CASE("Box-Behnken k = 7 uses the triples of Box and Behnken", "[bbd]") {
  const Design d = box_behnken(7, 0);
  const std::set<std::set<int>> expected = {{4, 5, 6}, {1, 6, 7}, {2, 5, 7}, {1, 2, 4},
                                            {3, 4, 7}, {1, 3, 5}, {2, 3, 6}};
  std::set<std::set<int>> seen;
  for (Eigen::Index r = 0; r < d.coded.rows(); ++r) {
    std::set<int> s;
    for (Eigen::Index j = 0; j < 7; ++j)
      if (d.coded(r, j) != 0.0) s.insert(static_cast<int>(j) + 1);
    seen.insert(s);
  }
  CHECK(seen == expected);
  const Design d6 = box_behnken(6, 0);
  std::set<std::set<int>> seen6;
  for (Eigen::Index r = 0; r < d6.coded.rows(); ++r) {
    std::set<int> s;
    for (Eigen::Index j = 0; j < 6; ++j)
      if (d6.coded(r, j) != 0.0) s.insert(static_cast<int>(j) + 1);
    seen6.insert(s);
  }
  CHECK(seen6 ==
        std::set<std::set<int>>{{1, 2, 4}, {2, 3, 5}, {3, 4, 6}, {1, 4, 5}, {2, 5, 6}, {1, 3, 6}});
}

TEST_CASE("the full quadratic model is estimable on every Box-Behnken design", "[bbd]") {
  for (std::size_t k = 3; k <= 7; ++k) {
    CAPTURE(k);
    const Eigen::MatrixXd m = test::quadratic_model_matrix(box_behnken(k).coded);
    CHECK(test::rank(m) == m.cols());
    // With a single centre point it is still estimable; with none it is not (sum x_i^2 constant).
    const Eigen::MatrixXd one = test::quadratic_model_matrix(box_behnken(k, 1).coded);
    CHECK(test::rank(one) == one.cols());
    const Eigen::MatrixXd none = test::quadratic_model_matrix(box_behnken(k, 0).coded);
    CHECK(test::rank(none) == none.cols() - 1);
  }
}

TEST_CASE("Box-Behnken refuses k outside 3..7", "[bbd]") {
  CHECK_THROWS_WITH(box_behnken(2), Catch::Contains("3 to 7") && Catch::Contains("ccd"));
  CHECK_THROWS_AS(box_behnken(8), demcal::InputError);
  CHECK_THROWS_AS(box_behnken_center_points(8), demcal::InputError);
}
