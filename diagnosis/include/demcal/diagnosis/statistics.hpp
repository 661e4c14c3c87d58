#pragma once
// Part 1 of the diagnosis: is there a sim-to-real gap beyond the validation uncertainty?
// (docs/diagnosis.md, "Validation uncertainty" and "Tests of significance").
//
// Every observation i gives a relative error e_i = (S_i - D_i) / s_i with s_i = |D_i| (s_i = 1,
// an absolute error, where |D_i| <= GapOptions::absolute_below, by default only D_i = 0), so groups
// of different units compare. Its uncertainty components scale the same way, u / s_i. The
// independent parts (u_meas, u_seed) are uncorrelated between observations; u_input and u_num are
// correlated inside a block (one experiment: one run per parameter set and seed) and independent
// across blocks and of each other, so
//   C = diag((u_meas^2 + u_seed^2) / s^2) + sum_blocks (A + b b^T) restricted to the block,
//   b_i = u_num,i / s_i (the preset's error, of one sign over an experiment),
//   A_ij = (1/(K-1)) sum_k d_ki d_kj,  d_ki = (P_ki - mean_k P_ki) / s_i,              (Eq. 1)
// the sample covariance of the predictions P_ki of the K in-tolerance parameter sets behind u_input
// (Observation::input_predictions): a set that raises E_T may lower a chroma, so their input errors
// need not share a sign. Without input predictions A_ij = a_i a_j, a_i = u_input,i / s_i: full
// correlation. A_ii = a_i^2 either way (u_input is the sets' sample standard deviation).
// A group's gap is the mean relative error over its n members, and its validation uncertainty
// u_val^2 = w^T C w with w_i = 1/n on the members:
//   u_val^2 = (1/n^2) [ sum_i (u_meas,i^2 + u_seed,i^2) / s_i^2
//           + sum_blocks (1/(K-1)) sum_k (sum_{i in block} d_ki)^2   (or (sum_{i in block} a_i)^2)
//           + sum_blocks (sum_{i in block} b_i)^2 ]                                      (Eq. 2)
// z = gap / u_val, p = 2 (1 - Phi(|z|)), Holm-adjusted over the reported groups. The global test
// counts every observation once: chi2 = e^T C^-1 e with N degrees of freedom (Eq. 3). C is
// block-diagonal (blocks are independent), so chi2 is the sum of the blocks' own
//   chi2_b = e_b^T C_b^-1 e_b  on  N_b degrees of freedom,                              (Eq. 3b)
// which says where a significant global test sees its gap when no group mean does (a pattern
// within an experiment that averages out over a group). Their p are Holm-adjusted over the blocks.
//
// Estimated components (docs/diagnosis.md, "Estimated uncertainties"; Eq. 3c). u_seed from R
// replicas, u_meas from n repeats and u_input from K sets are sample estimates with R - 1, n - 1
// and K - 1 degrees of freedom (Observation::dof_*), so z is not normal and chi2 is not
// chi-square: with 4 replicas z is close to Student's t on 3 dof, Pr(|t| > 2.94) = 0.06 where
// the normal says 0.003. Where any component is estimated, the p of the global test, of the
// blocks and of the groups come from a parametric bootstrap of the null hypothesis instead: M
// draws (GapOptions::null_draws, seeded) of
//   e* ~ N(0, C),   u*^2 = u^2 chi2_nu / nu for each estimated u (one chi2 per observation
//   and component; for u_input K new sets drawn from N(P_mean, A), shared by the block),
//   C* = Eq. 1 of the u*,   chi2* = e*^T C*^-1 e*,  chi2*_b likewise,  z*_g = w^T e* / sqrt(w^T C*
//   w)
// and p = (1 + #{chi2* >= chi2}) / (1 + M) (for a group, #{|z*_g| >= |z_g|}). The statistic is
// nearly pivotal (its distribution hardly depends on the true u), so the plug-in of C is a small
// error; the draws treat the estimation errors of different observations as independent, which
// holds for chroma readings and less for one run's E_T and its segments.            (Eq. 3c)
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "demcal/diagnosis/observations.hpp"

namespace demcal::diagnosis {

struct GapOptions {
  /// Significance level of the global test and of the Holm-adjusted group tests; in (0, 1).
  double alpha = 0.05;
  /// |D| at or below this uses the absolute error (s = 1) instead of the relative one; >= 0.
  double absolute_below = 0.0;
  /// Draws of Eq. 3c's bootstrap where components are estimated (>= 100: a Holm step over 14
  /// groups at 5 % needs p resolved to about 1 / 300), and its seed.
  std::size_t null_draws = 4000;
  std::uint64_t null_seed = 20261222;
};

struct GroupGap {
  std::string group;
  std::size_t n = 0;        // members
  double gap = 0;           // mean relative error, Eq. 2's numerator
  double u_val = 0;         // its validation uncertainty, Eq. 2
  double z = 0;             // gap / u_val
  double p = 1;             // two-sided normal p-value of z
  double p_holm = 1;        // Holm-adjusted over the reported groups
  bool significant = false; // p_holm < alpha
};

/// One block's share of the global test (Eq. 3b); observations without a block are each their own.
struct BlockTest {
  std::string block; // the block's name; an unblocked observation's id
  double chi2 = 0;   // e_b^T C_b^-1 e_b
  int dof = 0;       // N_b
  double p = 1;      // chi-square survival of chi2 at dof
  double p_holm = 1; // Holm-adjusted over the blocks
  bool significant = false;
};

struct GlobalTest {
  double chi2 = 0; // e^T C^-1 e, Eq. 3
  int dof = 0;     // N, the number of observations
  double p = 1;    // chi-square survival of chi2 at dof
  /// Eq. 3b per block, in the order of their first observations (p_holm and significant set by
  /// compute_gap).
  std::vector<BlockTest> blocks;
};

struct GapSummary {
  double alpha = 0.05;
  double chi2 = 0;
  int dof = 0;
  double p_global = 1;
  bool significant_global = false; // p_global < alpha
  std::vector<GroupGap> groups;
  std::vector<BlockTest> blocks; // Eq. 3b, Holm-adjusted over the blocks
  /// "no_significant_gap" (p_global >= alpha) or "not_explained" (part 1 alone explains nothing;
  /// part 2's effects may, scoring.hpp's final_verdict).
  std::string verdict;
  /// Where the p come from: reference_text(...) of the observations and options.
  std::string reference;
};

/// s_i of the header: |D| above options.absolute_below, else 1.
double error_scale(const Observation& o, const GapOptions& options = {});
/// e_i = (S_i - D_i) / s_i.
double relative_error(const Observation& o, const GapOptions& options = {});

/// C of Eq. 1 (N x N, symmetric positive semi-definite).
Eigen::MatrixXd relative_covariance(const std::vector<Observation>& observations,
                                    const GapOptions& options = {});

/// One group's gap, u_val (Eq. 2), z and unadjusted p (p_holm = p, significant unset).
GroupGap group_gap(const std::vector<Observation>& observations, const Group& group,
                   const GapOptions& options = {});

/// The global chi-square test (Eq. 3) over all observations, by an LDLT factorisation of C.
/// InvariantError when C is singular (observations of one block with no independent uncertainty
/// whose input and numerical errors span fewer directions than there are observations).
GlobalTest global_test(const std::vector<Observation>& observations,
                       const GapOptions& options = {});

/// True when some observation has an estimated component: a finite dof_meas, dof_seed or
/// dof_input with that uncertainty > 0.
bool has_estimated_components(const std::vector<Observation>& observations);

/// "chi-square and normal distributions (every uncertainty known)" or "parametric bootstrap of
/// M draws (estimated uncertainties, Eq. 3c)".
std::string reference_text(const std::vector<Observation>& observations,
                           const GapOptions& options = {});

/// Eq. 3c: replaces the p of `gaps` (group_gap of `groups`, in order), and, when `global` is
/// given, of the global test and its blocks, by the parametric bootstrap. Does nothing when no
/// component is estimated. p_holm and significant are left to the caller.
void bootstrap_p_values(const std::vector<Observation>& observations,
                        const std::vector<Group>& groups, const GapOptions& options,
                        std::vector<GroupGap>& gaps, GlobalTest* global);

/// Holm's (1979) step-down adjusted p-values, in the input's order: with p sorted ascending,
/// p_holm_(i) = max_{j <= i} min(1, (m - j + 1) p_(j)). Rejecting where p_holm < alpha is Holm's
/// procedure; ties keep their input order.
std::vector<double> holm_adjust(const std::vector<double>& p);

/// Part 1: validates the observations and options (InputError), runs the global test and the group
/// tests with Holm's correction over `groups`, and sets the verdict from the global test.
GapSummary compute_gap(const std::vector<Observation>& observations,
                       const std::vector<Group>& groups, const GapOptions& options = {});

/// {"group", "n", "gap", "u_val", "z", "p", "p_holm", "significant"}.
nlohmann::json to_json(const GroupGap& g);
/// {"block", "chi2", "dof", "p", "p_holm", "significant"}.
nlohmann::json to_json(const BlockTest& b);
/// {"alpha", "chi2", "dof", "p_global", "significant_global", "verdict", "reference",
/// "groups": [...], "blocks": [...]}.
nlohmann::json to_json(const GapSummary& s);

/// Sample standard deviation (n - 1 in the denominator) of at least 2 values; InputError otherwise.
/// The seed-to-seed spread of replicas, or the spread of S over in-tolerance parameter sets
/// (u_input).
double replica_sd(const std::vector<double>& values);
/// Standard uncertainty of a mean of repeats: replica_sd / sqrt(n), n >= 2. u_meas from repeated
/// measurements, and u_seed from the replicas of a simulation, are both this.
double measurement_u(const std::vector<double>& repeats);

struct InToleranceSample {
  std::vector<Eigen::VectorXd> points; // accepted, in the order drawn
  std::vector<double> errors;          // f at each accepted point
  std::size_t tries = 0;               // points drawn
  double acceptance_rate = 0;          // accepted / tries (0 when nothing was drawn)
};

/// Rejection sampling of the parameter sets that fit the calibration data equally well: uniform
/// points of the box [lo, hi] (component j = lo_j + (hi_j - lo_j) uniform01, j in order) are kept
/// when f(x) <= tolerance (a NaN is rejected), until n_wanted are kept or max_tries drawn. Seeded
/// std::mt19937_64 with uniform01, so a seed gives the same points on every platform. Returns what
/// it found, however little: the caller decides whether it is enough. lo and hi of one size with
/// lo <= hi are the caller's invariant.
InToleranceSample in_tolerance_sample(const std::function<double(const Eigen::VectorXd&)>& f,
                                      const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                      double tolerance, std::size_t n_wanted, std::uint64_t seed,
                                      std::size_t max_tries);

} // namespace demcal::diagnosis
