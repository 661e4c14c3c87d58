#pragma once
// Experimental designs in coded units.
//
// Generators (each cites its construction in the source):
//   plackett_burman   N = 12, 20, 24 by Paley's quadratic-residue construction (Plackett and Burman
//                     1946); up to N - 1 factors, the unused columns returned as dummy columns.
//   box_behnken       k = 3..7 (Box and Behnken 1960): pairs for k = 3, 4, 5, balanced triples for
//                     k = 6, 7; 12/24/40/48/56 runs plus centre points (3/3/6/6/6 by default).
//   central_composite 2^k factorial + 2k star points: rotatable (alpha = F^(1/4)), face-centred
//                     (alpha = 1) or inscribed (star points at +-1, factorial scaled by 1/alpha).
//   full_factorial    2^k in standard (Yates) order.
//   latin_hypercube   one point per stratum in every column, maximin over random restarts with a
//                     pairwise-exchange refinement (Morris and Mitchell 1995), seeded.
// Modifiers: add_center_points, replicate, randomize_run_order.
//
// Random numbers come from std::mt19937_64, whose output sequence the C++ standard fixes, mapped to
// uniforms and integers by demcal's own code (std::uniform_*_distribution and std::shuffle are
// implementation-defined), so a seed gives the same design with every standard library.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace demcal::doe {

/// A design in coded units. Rows of `coded` are in standard order (the order the construction
/// defines, centre points last, replicates stacked); `run_order` says in which order to run them.
struct Design {
  /// "pb12", "pb20", "pb24", "bbd", "ccd-rotatable", "ccd-face", "ccd-inscribed", "ff", "lhs".
  std::string kind;
  Eigen::MatrixXd coded;                // runs x factors, standard order
  std::vector<std::string> dummy_names; // Plackett-Burman columns not assigned to a factor
  Eigen::MatrixXd dummy;                // runs x dummy_names.size(), same rows as `coded`
  std::size_t center_points = 0;        // centre runs in the whole design (all replicates)
  std::size_t replicates = 1;
  /// Star distance of a central composite design, in units of the factorial half-width
  /// (F^(1/4) for rotatable and inscribed, 1 for face-centred); 0 for other designs.
  double alpha = 0.0;
  /// run_order[i] = row of `coded` executed as run i + 1. Identity unless randomised.
  std::vector<std::size_t> run_order;

  std::size_t runs() const { return static_cast<std::size_t>(coded.rows()); }
  std::size_t factors() const { return static_cast<std::size_t>(coded.cols()); }
  /// `coded` with its rows permuted into run order.
  Eigen::MatrixXd coded_in_run_order() const;
  /// Dummy columns in run order (runs x 0 when there are none).
  Eigen::MatrixXd dummy_in_run_order() const;
};

/// Plackett-Burman design with N = runs (12, 20 or 24) for k <= N - 1 factors. Columns 1..k of the
/// cyclic construction are the factors, columns k+1..N-1 are dummies "dummy1", "dummy2", ...
Design plackett_burman(std::size_t runs, std::size_t k);
/// The smallest of N = 12, 20, 24 with N - 1 >= k (so 7 factors give 12 runs).
Design plackett_burman(std::size_t k);

/// Centre points Box and Behnken (1960) recommend: 3, 3, 6, 6, 6 for k = 3..7.
std::size_t box_behnken_center_points(std::size_t k);
/// Box-Behnken design for k = 3..7 with BB 1960's centre points.
Design box_behnken(std::size_t k);
Design box_behnken(std::size_t k, std::size_t center_points);

enum class CcdType { rotatable, face, inscribed };
/// "rotatable", "face", "inscribed".
const char* to_string(CcdType t);
/// Star distance alpha = F^(1/4) with F = 2^k factorial points (Box and Hunter 1957).
double rotatable_alpha(std::size_t k);
/// Central composite design for k = 2..12: 2^k factorial, 2k star, then centre points.
Design central_composite(std::size_t k, CcdType type, std::size_t center_points = 0);

/// Two-level full factorial 2^k for k = 1..16, standard order (factor 1 alternates fastest).
Design full_factorial(std::size_t k, std::size_t center_points = 0);

enum class LhsCriterion { random, maximin };
struct LhsOptions {
  LhsCriterion criterion = LhsCriterion::maximin;
  std::uint64_t seed = 1;
  /// Random Latin hypercubes drawn; the best by the maximin criterion is kept.
  std::size_t candidates = 200;
  /// Pairwise exchanges tried on the best candidate, per run and factor.
  std::size_t exchanges_per_entry = 20;
};
/// Latin hypercube of 2 <= `runs` <= 10000 points in k >= 1 factors, coded to [-1, 1): in every
/// column exactly one point falls in each of the `runs` equal strata, placed uniformly at random
/// inside it. The stratum of a coded value x is floor((x + 1) runs / 2), evaluated in double
/// precision. Maximin compares candidates by their smallest pairwise distance, then by the number
/// of pairs at that distance (fewer is better), as Morris and Mitchell (1995) define the maximin
/// order. The work is capped for large designs (about 5e8 distance terms per phase; no exchanges
/// above 2000 runs), so huge designs get fewer candidates and exchanges; the result is still
/// deterministic.
Design latin_hypercube(std::size_t runs, std::size_t k, const LhsOptions& options = {});
/// Smallest pairwise Euclidean distance between rows (the maximin criterion), +inf for < 2 rows.
double min_pairwise_distance(const Eigen::MatrixXd& points);

/// Appends n centre runs (all factors and dummies at 0) after the existing rows.
Design add_center_points(Design d, std::size_t n);
/// Stacks `times` >= 1 copies of the design (true replicates: every run, centre points included);
/// the run order of copy c is the original one offset by c * runs.
Design replicate(Design d, std::size_t times);
/// A seeded random permutation of the run order (Fisher-Yates on mt19937_64).
Design randomize_run_order(Design d, std::uint64_t seed);

/// A design named the way the CLI and configuration files name it.
struct DesignRequest {
  enum class Type {
    plackett_burman,
    box_behnken,
    central_composite,
    full_factorial,
    latin_hypercube
  };
  Type type = Type::plackett_burman;
  std::size_t pb_runs = 12; // 12, 20, 24
  CcdType ccd = CcdType::rotatable;
  std::size_t lhs_runs = 0;
  /// Centre points per replicate; nullopt = the design's own default (Box-Behnken: BB 1960's
  /// counts; every other design: none).
  std::optional<std::size_t> center_points;
  std::size_t replicates = 1;
  LhsOptions lhs;
  /// Seed of the run-order randomisation; nullopt = standard order.
  std::optional<std::uint64_t> randomize_seed;
};

/// Parses "pb12", "pb20", "pb24", "bbd", "ccd", "ff", "lhs:N" (2 <= N <= 10000). InputError
/// otherwise.
DesignRequest parse_design_request(const std::string& text);
/// Builds the requested design for k factors; InputError when the design does not exist for k.
Design generate(const DesignRequest& request, std::size_t k);

} // namespace demcal::doe
