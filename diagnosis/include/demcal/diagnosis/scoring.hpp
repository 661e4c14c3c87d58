#pragma once
// Part 2 of the diagnosis: which candidate effects (a missing physics, a fidelity, a parameter)
// explain the gap on held-out data? (docs/diagnosis.md, "Scoring effects").
//
// A candidate is refitted on the fitting part and judged on the test part by the test part's
// gaps g_i with their validation uncertainties u_i:
//   chi2 = sum_i (g_i / u_i)^2,                                                      (Eq. 4)
//   score = (chi2_before - chi2_after) - 2 k                                         (Eq. 5)
// for k added parameters: the change of the AIC (Akaike 1974) when chi2 is -2 log L of Gaussian
// gaps, so an effect must remove more than 2 units of chi2 per parameter to score above 0.
// score_sd propagates the gaps' noise exactly for Gaussian noise: with the scaled gaps
// x_i = b_i / u_i, y_i = a_i / u_i (before, after) each of unit variance and correlated by rho,
//   Var(x^2 - y^2) = 4 (x^2 + y^2 - 2 rho x y) + 4 (1 - rho^2),                       (Eq. 6)
// summed over the groups. rho = 1 (the default) says before and after share the noise: the same
// measured data, with an effect that changes the prediction only.
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "demcal/diagnosis/statistics.hpp"

namespace demcal::diagnosis {

struct ScoreOptions {
  /// Significance level of greedy_selection's stopping test and of final_verdict; in (0, 1).
  double alpha = 0.05;
  /// Penalty per added parameter in Eq. 5 (2: the AIC); >= 0.
  double penalty_per_parameter = 2.0;
  /// rho of Eq. 6, the correlation of the before and after gaps' noise; in [-1, 1].
  double noise_correlation = 1.0;
};

struct EffectScore {
  double chi2_before = 0; // Eq. 4 before the effect
  double chi2_after = 0;  // Eq. 4 after
  double improvement = 0; // chi2_before - chi2_after
  int parameters = 0;     // k
  double score = 0;       // Eq. 5
  double score_sd = 0;    // sqrt of Eq. 6 summed over the groups
};

/// Scores one effect from the test part's gaps before and after it (same groups, same order) and
/// their u_val (> 0). Sizes, u_val > 0 and k >= 0 are the caller's invariants; options are
/// validated (InputError).
EffectScore score_effect(const std::vector<double>& before, const std::vector<double>& after,
                         const std::vector<double>& u_val, int k_params,
                         const ScoreOptions& options = {});

struct Candidate {
  std::string name;
  int parameters = 0; // parameters the effect adds (>= 0)
};

/// The test part's group gaps with the given effects switched on (in the order given); the empty
/// set gives the baseline. Every call returns the same groups in the same order.
using GapEvaluator = std::function<std::vector<GroupGap>(const std::vector<std::string>&)>;

struct SelectionStep {
  std::string name;
  EffectScore score;
  double threshold = 0; // chi-square upper alpha quantile at k (0 for k = 0)
  /// z_(1 - alpha) score_sd: what the improvement must exceed to be above 0 beyond its own
  /// noise (Eq. 6; one-sided normal quantile, 1.645 at alpha 0.05).
  double score_threshold = 0;
  bool significant = false; // improvement > threshold and improvement > score_threshold
};

struct Selection {
  std::vector<std::string> selected; // in the order added
  std::vector<SelectionStep> steps;  // one per selected effect
  /// The best remaining candidate when the selection stopped on its insignificance (none when the
  /// candidates ran out).
  std::optional<SelectionStep> stopped;
  std::vector<GroupGap> baseline;   // evaluate({})
  std::vector<GroupGap> final_gaps; // evaluate(selected)
};

/// Forward selection: from the baseline, score every remaining candidate against the current set
/// (Eq. 5, the u_val of the baseline in every step so chi2 keeps one scale), take the best score
/// (the first listed on a tie), and add it while both
///  - its improvement exceeds the chi-square upper alpha quantile at its k parameters (a
///    likelihood-ratio test of the nested models; k = 0: any improvement > 0), and
///  - its improvement exceeds z_(1 - alpha) times its score_sd (it is above 0 beyond the noise
///    of the gaps it is computed from, Eq. 6). The test parts are predicted by fits to other
///    data, so a change d of a gap x (in units of u) improves chi2 by 2 x d - d^2 with sd 2 d:
///    the first test alone would name an effect whose large change happens to pass one noisy
///    group; the second asks that x exceed d / 2 by z.
/// Candidate names must be unique and k >= 0 (InputError).
Selection greedy_selection(const std::vector<Candidate>& candidates, const GapEvaluator& evaluate,
                           const ScoreOptions& options = {});

struct Verdict {
  /// "no_significant_gap" | "explained" | "not_explained".
  std::string verdict;
  /// The groups still significant after the effects (not_explained only).
  std::vector<std::string> remaining;
};

/// "no_significant_gap" when part 1's global test is not significant. Otherwise, with effects
/// named (`named`), "explained" when no group of `after` is significant with Holm's correction at
/// alpha (every |z| within the Holm-corrected threshold, recomputed from gap / u_val), else
/// "not_explained" with those groups. With no effect named nothing explains the significant global
/// test: "not_explained", remaining the significant groups of `after`, or where no group is, the
/// experiments significant by Eq. 3b ("<block> (by experiment)"), or else "the global test".
Verdict final_verdict(const GapSummary& part1, const std::vector<GroupGap>& after, bool named,
                      double alpha = 0.05);

nlohmann::json to_json(const EffectScore& s);
nlohmann::json to_json(const Selection& s);
nlohmann::json to_json(const Verdict& v);

} // namespace demcal::diagnosis
