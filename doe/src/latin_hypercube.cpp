// Latin hypercube sampling (McKay, Beckman and Conover 1979) with the maximin criterion (Johnson,
// Moore and Ylvisaker 1990; Morris and Mitchell 1995).
//
// A random Latin hypercube permutes the n strata of every column independently and places each
// point uniformly inside its stratum. Among such designs a maximin one maximises the smallest
// pairwise distance d1, and among those with equal d1 minimises the number J1 of pairs at d1.
// demcal keeps the best of a number of random candidates, then improves it by exchanges: swapping
// the entries of one column between two rows preserves the Latin property, and an exchange
// involving a row of a closest pair is kept when it improves (d1, J1) -- the elementary move of
// Morris and Mitchell's search, applied greedily.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "demcal/doe/design.hpp"
#include "demcal/doe/random.hpp"
#include "demcal/util/error.hpp"

namespace demcal::doe {

namespace {

// Upper bound on squared-distance terms (pairs x factors) evaluated by each phase.
constexpr double kWorkBudget = 5e8;
// The exchange phase keeps the n x n distance matrix (8 n^2 bytes): only for n up to this.
constexpr std::size_t kExchangeMaxRuns = 2000;

std::size_t stratum(double x, std::size_t n) {
  return static_cast<std::size_t>(std::floor((x + 1.0) * static_cast<double>(n) / 2.0));
}

// A random Latin hypercube in coded units. The point of stratum s is 2 (s + U) / n - 1 with U
// uniform on [0, 1); rounding can push it onto the next stratum's boundary, so it is nudged back
// by ulps until stratum() agrees -- the Latin property holds exactly as the header defines it.
Eigen::MatrixXd random_lhs(std::size_t n, std::size_t k, std::mt19937_64& rng) {
  Eigen::MatrixXd x(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(k));
  std::vector<std::size_t> perm(n);
  const double dn = static_cast<double>(n);
  for (std::size_t j = 0; j < k; ++j) {
    for (std::size_t i = 0; i < n; ++i)
      perm[i] = i;
    portable_shuffle(perm, rng);
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t s = perm[i];
      double v = 2.0 * (static_cast<double>(s) + uniform01(rng)) / dn - 1.0;
      while (stratum(v, n) > s)
        v = std::nextafter(v, -2.0);
      while (stratum(v, n) < s)
        v = std::nextafter(v, 2.0);
      x(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = v;
    }
  }
  return x;
}

struct Score {
  double d1 = std::numeric_limits<double>::infinity(); // smallest squared distance
  std::size_t j1 = 0;                                  // pairs within rounding of d1
  std::size_t a = 0, b = 0;                            // one closest pair
};

// Pairs whose squared distances agree to this relative tolerance count as tied.
constexpr double kTie = 1e-12;

bool better(const Score& s, const Score& t) {
  if (s.d1 > t.d1 * (1.0 + kTie)) return true;
  if (s.d1 < t.d1 * (1.0 - kTie)) return false;
  return s.j1 < t.j1;
}

Eigen::MatrixXd squared_distances(const Eigen::MatrixXd& x) {
  const Eigen::Index n = x.rows();
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j)
      d(i, j) = d(j, i) = (x.row(i) - x.row(j)).squaredNorm();
  return d;
}

void add_pair(Score& s, double v, Eigen::Index i, Eigen::Index j) {
  if (v < s.d1 * (1.0 - kTie)) {
    s.d1 = v;
    s.j1 = 1;
    s.a = static_cast<std::size_t>(i);
    s.b = static_cast<std::size_t>(j);
  } else if (v <= s.d1 * (1.0 + kTie)) {
    ++s.j1;
  }
}

// Score from a stored distance matrix.
Score score(const Eigen::MatrixXd& d) {
  Score s;
  for (Eigen::Index i = 0; i < d.rows(); ++i)
    for (Eigen::Index j = i + 1; j < d.rows(); ++j)
      add_pair(s, d(i, j), i, j);
  return s;
}

// Score computed from the points, without storing the distances.
Score score_points(const Eigen::MatrixXd& x) {
  Score s;
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    for (Eigen::Index j = i + 1; j < x.rows(); ++j)
      add_pair(s, (x.row(i) - x.row(j)).squaredNorm(), i, j);
  return s;
}

void update_row(const Eigen::MatrixXd& x, Eigen::MatrixXd& d, Eigen::Index r) {
  for (Eigen::Index j = 0; j < x.rows(); ++j)
    if (j != r) d(r, j) = d(j, r) = (x.row(r) - x.row(j)).squaredNorm();
}

} // namespace

double min_pairwise_distance(const Eigen::MatrixXd& points) {
  if (points.rows() < 2) return std::numeric_limits<double>::infinity();
  return std::sqrt(score_points(points).d1);
}

Design latin_hypercube(std::size_t runs, std::size_t k, const LhsOptions& options) {
  if (runs < 2) throw InputError("a Latin hypercube needs at least 2 runs");
  if (runs > 10000) throw InputError("a Latin hypercube takes at most 10000 runs");
  if (k < 1) throw InputError("a Latin hypercube needs at least 1 factor");
  std::mt19937_64 rng(options.seed);
  Design d;
  d.kind = "lhs";
  d.coded = random_lhs(runs, k, rng);

  if (options.criterion == LhsCriterion::maximin && runs > 2) {
    const double pair_terms = 0.5 * static_cast<double>(runs) * static_cast<double>(runs - 1);
    const auto affordable = [&](double per_step) {
      return static_cast<std::size_t>(std::max(1.0, kWorkBudget / per_step));
    };
    const std::size_t candidates = std::min(std::max<std::size_t>(options.candidates, 1),
                                            affordable(pair_terms * static_cast<double>(k)));
    Score best = score_points(d.coded);
    for (std::size_t c = 1; c < candidates; ++c) {
      Eigen::MatrixXd x = random_lhs(runs, k, rng);
      const Score s = score_points(x);
      if (better(s, best)) {
        best = s;
        d.coded = std::move(x);
      }
    }
    // Exchange phase: each attempt rescoring costs one pass over the pairs.
    const std::size_t attempts =
        runs > kExchangeMaxRuns
            ? 0
            : std::min(options.exchanges_per_entry * runs * k, affordable(pair_terms));
    Eigen::MatrixXd dist = attempts > 0 ? squared_distances(d.coded) : Eigen::MatrixXd();
    for (std::size_t t = 0; t < attempts; ++t) {
      const auto a = static_cast<Eigen::Index>(uniform_below(rng, 2) ? best.a : best.b);
      auto b = static_cast<Eigen::Index>(uniform_below(rng, runs - 1));
      if (b >= a) ++b;
      const auto c = static_cast<Eigen::Index>(uniform_below(rng, k));
      std::swap(d.coded(a, c), d.coded(b, c));
      const Eigen::VectorXd old_a = dist.row(a).transpose(), old_b = dist.row(b).transpose();
      update_row(d.coded, dist, a);
      update_row(d.coded, dist, b);
      const Score s = score(dist);
      if (better(s, best)) {
        best = s;
        continue;
      }
      std::swap(d.coded(a, c), d.coded(b, c)); // revert
      dist.row(a) = old_a.transpose();
      dist.col(a) = old_a;
      dist.row(b) = old_b.transpose();
      dist.col(b) = old_b;
    }
  }
  d.run_order.resize(runs);
  for (std::size_t i = 0; i < runs; ++i)
    d.run_order[i] = i;
  d.dummy.resize(static_cast<Eigen::Index>(runs), 0);
  return d;
}

} // namespace demcal::doe
