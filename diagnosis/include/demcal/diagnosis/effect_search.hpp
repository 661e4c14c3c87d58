#pragma once
// Part 2 of the diagnosis, the search (docs/diagnosis.md, "Searching the effects"): for each
// candidate effect, how well does the calibrated model with that effect added predict held-out
// data it was not fitted to?
//
// Per candidate with k parameters theta in a box [lo, hi]^k (coded t in [-1, 1]^k), the effect is
// simulated at the 2k + 1 points of a star design (the centre, then -1 and +1 on each axis) at
// the seed of a baseline run without it, and each observation's change against that baseline
// (common random numbers: the seed-to-seed scatter cancels in the difference) is interpolated by
// the separable quadratic through the star points
//   Delta_i(t) = a_i + sum_j (b_ij t_j + c_ij t_j^2),                                    (Eq. 7)
//   a_i = Delta_i(0), b_ij = (Delta_i(+e_j) - Delta_i(-e_j)) / 2,
//   c_ij = (Delta_i(+e_j) + Delta_i(-e_j)) / 2 - Delta_i(0).
// The model with the effect predicts S_i + Delta_i(t). Its parameters are fitted on the
// calibration data and the fold's fitting part by weighted least squares,
//   t_hat = argmin_{t in [-1, 1]^k} sum_i ((S_i + Delta_i(t) - D_i) / u_i)^2,           (Eq. 8)
//   u_i^2 = u_meas,i^2 + u_seed,i^2 + u_input,i^2 + u_num,i^2,
// by a grid of `grid` values per axis and a finer grid around the best (a deterministic search
// that finds the global minimum of Eq. 8 on the box to the grid's resolution, which a gradient
// method from one start would not on the quadratic's several minima). Several effects add their
// Delta_i (no interaction), fitted jointly by coordinate descent over the effects.
//
// A candidate's base parameters (SearchParameter::base) interact with its own: a refitted base
// factor changes what the effect adds (a multiplicative effect on a shifted set, for one). Each
// pair (own j, base l) therefore adds the corner t_j = t_l = +1 to the design and a bilinear
// term to Eq. 7,
//   Delta_i(t) += sum_(j,l) d_ijl t_j t_l,
//   d_ijl = Delta_i(e_j + e_l) - Delta_i(e_j) - Delta_i(e_l) + Delta_i(0),
// which makes the surrogate exact for a change that is bilinear in the two (2k + 1 + k m points
// for k own and m base parameters).
//
// Screening (docs/diagnosis.md, "Screening"). With more candidates than `screen`, each is first
// scored on its sensitivity signature alone: the change at the centre of its star, a_i =
// Delta_i(0), and for each base parameter l the change its +1 shift adds, b_il = Delta_i(e_l) -
// Delta_i(0) (points of the star design, so a candidate that passes reuses them). The linear
// model
//   Delta_i(alpha, beta) = alpha a_i + sum_l beta_l b_il,  alpha in [-2, 2], beta_l in [-1, 1],
//                                                                                      (Eq. 9)
// is fitted per fold by the weighted least squares of Eq. 8 (projected coordinate descent, the
// exact minimum of a convex quadratic on a box) and scored on the fold's test group by Eq. 5, as
// the ranking is: the residual pattern projected on the signature, judged on test data only.
// The best `screen` candidates by that score, and every candidate whose points cost no
// simulation (SearchCandidate::remeasured), get the full star design; the others are reported
// with their screening score and left out of the ranking and the selection.
//
// Each fold's test group is then predicted with the fitted effect (the test data never enter the
// fit), and its gaps before and after are scored by Eq. 5 and 6 (scoring.hpp): the ranking, the
// greedy selection and the verdict use test data only. The best `confirm` candidates are
// simulated again at the parameters fitted on the calibration data and all held-out data, so
// that the shrink they report is a simulation's, not the interpolation's.
#include <cstdint>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "demcal/diagnosis/holdout.hpp"
#include "demcal/diagnosis/observations.hpp"
#include "demcal/diagnosis/scoring.hpp"
#include "demcal/diagnosis/statistics.hpp"

namespace demcal::diagnosis {

/// One parameter of a candidate, searched over [lo, hi] (lo < hi). A `base` parameter is not
/// the effect's own: it shifts a factor of the calibrated parameter set that the effect
/// interacts with (EffectDefinition::interacts_with), refitted together with the effect's
/// parameters (Eq. 8) because the calibration without the effect has pushed it to compensate.
/// Its value is a coded shift in [lo, hi] = [-1, 1] that the simulator translates per material;
/// the score's penalty (Eq. 6) counts only the effect's own parameters.
struct SearchParameter {
  std::string name;
  double lo = 0.0, hi = 1.0;
  bool base = false;
};

/// The name under which a base parameter's coded shift reaches the PointSimulator and the
/// ranking's `params`: kBasePrefix + the factor's name ("base:mu_pp").
inline constexpr const char* kBasePrefix = "base:";

struct SearchCandidate {
  std::string name;
  std::vector<SearchParameter> parameters; // 1 to 4 of the effect's own, then its base ones
  /// Its points cost no simulation: a measurement-only effect re-measured on the baseline's
  /// stored runs. Never pruned by the screening.
  bool remeasured = false;
  /// The effect's own parameters (Eq. 6's k).
  int own_parameters() const;
};

/// Pairs of axes (j, l) whose bilinear term Eq. 7 carries.
using AxisPairs = std::vector<std::pair<std::size_t, std::size_t>>;

/// The star design of Eq. 7 in coded units: the centre, then -1 and +1 on axis 0, 1, ..., then
/// the corner +1, +1 of each pair.
std::vector<std::vector<double>> star_design(std::size_t k, const AxisPairs& pairs = {});
/// The pairs of a candidate: each of its own parameters with each of its base ones.
AxisPairs interaction_pairs(const SearchCandidate& candidate);
/// Natural parameter values of a coded point.
std::map<std::string, double> decode(const SearchCandidate& candidate,
                                     const std::vector<double>& t);

/// What a simulation at one point returned: every observation's prediction (NaN where none, a
/// failed run for instance) and the ids of the runs behind it.
struct PointPrediction {
  std::vector<double> predicted;
  std::vector<std::int64_t> runs;
};

/// One point: the candidate effects switched on at these natural values (effect name ->
/// parameter name -> value; a base parameter's coded shift under kBasePrefix + factor).
using EffectPoint = std::map<std::string, std::map<std::string, double>>;
/// Simulates the model at each point, at the baseline's seed: one prediction per point, in
/// order. The search asks for all points of a design at once, so that an implementation can
/// compute them together (several runs at a time, or on the worker ranks of an MPI job).
using PointSimulator = std::function<std::vector<PointPrediction>(const std::vector<EffectPoint>&)>;

/// Eq. 7 for every observation of one candidate, from the changes at the star points
/// (delta[point][observation]). An observation whose change is not finite at every point is
/// undefined: the candidate predicts it unchanged.
class StarSurrogate {
public:
  StarSurrogate() = default;
  /// `delta` at the points of star_design(k, pairs), in its order.
  StarSurrogate(std::size_t k, const std::vector<std::vector<double>>& delta,
                const AxisPairs& pairs = {});
  std::size_t parameters() const { return k_; }
  bool defined(std::size_t observation) const { return defined_.at(observation) != 0; }
  double delta(std::size_t observation, const std::vector<double>& t) const;

private:
  std::size_t k_ = 0;
  std::vector<char> defined_;
  std::vector<double> a_;
  std::vector<std::vector<double>> b_, c_; // [observation][axis]
  AxisPairs pairs_;
  std::vector<std::vector<double>> d_; // [observation][pair]
};

struct EffectSearchOptions {
  ScoreOptions score;
  int grid = 21;           // values per axis of the coarse grid of Eq. 8; >= 3
  std::size_t confirm = 3; // candidates re-simulated at their fitted parameters
  /// Candidates given the full star design after the screening of Eq. 9 (remeasured ones come
  /// on top); 0, or no more candidates than this: no screening, every candidate in full.
  std::size_t screen = 3;
};

/// One candidate's screening (Eq. 9): its score on the folds' test groups, whether it went on to
/// the full star design, its fitted signature scale alpha and the runs of its signature points.
struct ScreenedEffect {
  std::string effect;
  EffectScore score;
  double alpha = 0.0;
  bool kept = false;
  std::vector<std::int64_t> runs;
};

struct RankedEffect {
  std::string effect;
  EffectScore score;                           // on the folds' test groups
  std::map<std::string, double> params;        // fitted on calibration and all held-out data
  std::map<std::string, double> params_sd;     // sample sd of the folds' fits (0 with one fold)
  std::vector<GroupGap> gap_before, gap_after; // the folds' test groups, interpolated
  /// Re-simulated at `params` (the best `confirm` candidates): every held-out group's gap.
  std::optional<std::vector<GroupGap>> confirmed;
  std::vector<std::int64_t> runs; // the runs of the star design and of the confirmation
};

struct EffectSearch {
  /// Every candidate's screening, best screening score first; empty when none was screened.
  std::vector<ScreenedEffect> screening;
  std::vector<RankedEffect> ranking; // the candidates searched in full, best score first
  Selection selection;               // greedy over the same folds
  Verdict verdict;
  std::vector<GroupGap> held_out_before; // every held-out group, without an effect
  /// Every held-out group with the selected effects at their fitted parameters (simulated when
  /// the selection is one confirmed effect, else interpolated).
  std::vector<GroupGap> held_out_after;
  /// Each calibration observation (one group each) without an effect and with the selected set
  /// at its fit, from the same simulation as held_out_after. One significant after that was not
  /// before is a remaining gap of the verdict: the effects broke the calibration.
  std::vector<GroupGap> calibration_before, calibration_after;
  /// The selected effects at their parameters fitted on all the data (base shifts as
  /// kBasePrefix entries): the diagnosed model's extension; empty when none is selected.
  EffectPoint model;
  std::size_t simulations = 0; // distinct points asked of the simulator
};

/// The search. `observations` carry D, S and the u's; `calibration` and `held_out` index them;
/// `folds` index them too (split_for_part2 over the held-out ones); `groups` are the groups
/// reported over the held-out observations (as part 1's), indexing `observations`; `baseline`:
/// each observation's prediction without any candidate at the search seed. InputError for no
/// candidate, a candidate without parameters or with lo >= hi, repeated names, or no fold.
EffectSearch search_effects(const std::vector<Observation>& observations,
                            const std::vector<std::size_t>& calibration,
                            const std::vector<std::size_t>& held_out,
                            const std::vector<Fold>& folds, const std::vector<Group>& groups,
                            const GapSummary& part1, const std::vector<SearchCandidate>& candidates,
                            const std::vector<double>& baseline, const PointSimulator& simulate,
                            const EffectSearchOptions& options = {});

/// The `ranking` entries of diagnosis.json: {"effect", "score", "score_sd", "params",
/// "params_sd", "gap_before", "gap_after", "confirmed", "runs"}; gap_* are {group: gap}.
nlohmann::json to_json(const RankedEffect& r);
/// {"effect", "score", "score_sd", "alpha", "kept", "runs"}.
nlohmann::json to_json(const ScreenedEffect& s);

} // namespace demcal::diagnosis
