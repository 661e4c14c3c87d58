// Latin hypercube sampling: stratification, determinism and the maximin criterion.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "demcal/doe/design.hpp"
#include "demcal/doe/random.hpp"
#include "demcal/util/error.hpp"

using namespace demcal::doe;

namespace {

void check_one_point_per_stratum(const Design& d) {
  const std::size_t n = d.runs();
  for (Eigen::Index j = 0; j < d.coded.cols(); ++j) {
    std::vector<int> hits(n, 0);
    for (Eigen::Index i = 0; i < d.coded.rows(); ++i) {
      const double x = d.coded(i, j);
      REQUIRE(x >= -1.0);
      REQUIRE(x < 1.0);
      const auto s = static_cast<std::size_t>(std::floor((x + 1.0) * static_cast<double>(n) / 2.0));
      REQUIRE(s < n);
      ++hits[s];
    }
    CHECK(std::all_of(hits.begin(), hits.end(), [](int h) { return h == 1; }));
  }
}

} // namespace

TEST_CASE("portable random mappings", "[lhs][random]") {
  // The standard fixes mt19937_64's sequence ([rand.predef]); our mappings sit on top of it.
  std::mt19937_64 g;
  g.discard(9999);
  CHECK(g() == 9981545732273789042ULL);
  std::mt19937_64 a(7);
  const double u = uniform01(a);
  std::mt19937_64 b(7);
  CHECK(u == static_cast<double>(b() >> 11) / 9007199254740992.0);
  // uniform_below covers [0, n) evenly: 60000 draws of 6 values within 4 sigma of 10000 each.
  std::mt19937_64 c(11);
  std::vector<int> count(6, 0);
  for (int i = 0; i < 60000; ++i)
    ++count[uniform_below(c, 6)];
  for (int h : count)
    CHECK(std::abs(h - 10000) < 4 * 92);
  // Shuffle is a permutation.
  std::vector<int> v(50);
  for (int i = 0; i < 50; ++i)
    v[static_cast<std::size_t>(i)] = i;
  std::mt19937_64 e(3);
  portable_shuffle(v, e);
  std::vector<int> sorted = v;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < 50; ++i)
    CHECK(sorted[static_cast<std::size_t>(i)] == i);
  CHECK(v != sorted);
}

TEST_CASE("LHS has one point per stratum in every column", "[lhs]") {
  for (std::size_t n : {2u, 3u, 10u, 37u, 100u})
    for (std::size_t k : {1u, 3u, 7u}) {
      CAPTURE(n, k);
      LhsOptions o;
      o.seed = 100 + n * k;
      const Design d = latin_hypercube(n, k, o);
      CHECK(d.kind == "lhs");
      CHECK(d.runs() == n);
      CHECK(d.factors() == k);
      check_one_point_per_stratum(d);
      o.criterion = LhsCriterion::random;
      check_one_point_per_stratum(latin_hypercube(n, k, o));
    }
}

TEST_CASE("LHS is deterministic for a seed and differs between seeds", "[lhs]") {
  LhsOptions o;
  o.seed = 42;
  const Design a = latin_hypercube(20, 4, o);
  const Design b = latin_hypercube(20, 4, o);
  CHECK((a.coded.array() == b.coded.array()).all()); // bit-identical
  o.seed = 43;
  const Design c = latin_hypercube(20, 4, o);
  CHECK((a.coded - c.coded).cwiseAbs().maxCoeff() > 0.1);
  // Golden values: the generator uses only mt19937_64 and demcal's own mappings, so these hold with
  // any standard library. They were computed by an independent Python implementation of
  // mt19937_64 and of the shuffle and stratum placement described in latin_hypercube.cpp.
  LhsOptions g;
  g.seed = 2024;
  g.criterion = LhsCriterion::random;
  const Design r = latin_hypercube(4, 2, g);
  INFO("first row " << r.coded(0, 0) << " " << r.coded(0, 1));
  CHECK(r.coded(0, 0) == Approx(-0.8328514095207558).epsilon(1e-15));
  CHECK(r.coded(0, 1) == Approx(0.7835474484018206).epsilon(1e-15));
}

TEST_CASE("maximin LHS spreads points better than a plain random LHS", "[lhs]") {
  int better = 0;
  double sum_ratio = 0.0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    LhsOptions o;
    o.seed = seed;
    const double dm = min_pairwise_distance(latin_hypercube(20, 3, o).coded);
    o.criterion = LhsCriterion::random;
    const double dr = min_pairwise_distance(latin_hypercube(20, 3, o).coded);
    better += dm > dr ? 1 : 0;
    sum_ratio += dm / dr;
  }
  CHECK(better == 10);
  CHECK(sum_ratio / 10.0 > 1.5);
  // More candidates never hurt: the best of 200 is at least as good as the best of 1.
  LhsOptions few, many;
  few.candidates = 1;
  few.exchanges_per_entry = 0;
  many.exchanges_per_entry = 0;
  CHECK(min_pairwise_distance(latin_hypercube(15, 2, many).coded) >=
        min_pairwise_distance(latin_hypercube(15, 2, few).coded));
}

TEST_CASE("min_pairwise_distance and LHS refusals", "[lhs]") {
  Eigen::MatrixXd p(3, 2);
  p << 0, 0, 3, 4, 0, 1;
  CHECK(min_pairwise_distance(p) == Approx(1.0));
  CHECK(std::isinf(min_pairwise_distance(p.topRows(1))));
  CHECK_THROWS_AS(latin_hypercube(1, 2), demcal::InputError);
  CHECK_THROWS_AS(latin_hypercube(5, 0), demcal::InputError);
}
