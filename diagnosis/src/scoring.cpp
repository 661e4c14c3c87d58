#include "demcal/diagnosis/scoring.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "demcal/diagnosis/distributions.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::diagnosis {

namespace {

void validate_options(const ScoreOptions& o) {
  if (!(o.alpha > 0.0 && o.alpha < 1.0))
    throw InputError("alpha must be in (0, 1), got " + fmt_g(o.alpha));
  if (!(o.penalty_per_parameter >= 0.0) || !std::isfinite(o.penalty_per_parameter))
    throw InputError("the penalty per parameter must be finite and >= 0, got " +
                     fmt_g(o.penalty_per_parameter));
  if (!(o.noise_correlation >= -1.0 && o.noise_correlation <= 1.0))
    throw InputError("the noise correlation must be in [-1, 1], got " + fmt_g(o.noise_correlation));
}

std::vector<double> gaps_of(const std::vector<GroupGap>& g) {
  std::vector<double> out;
  for (const GroupGap& x : g)
    out.push_back(x.gap);
  return out;
}

// The evaluator's contract: the same groups in the same order on every call.
void check_same_groups(const std::vector<GroupGap>& baseline, const std::vector<GroupGap>& other) {
  DEMCAL_ASSERT(baseline.size() == other.size(), "the evaluator changed the number of groups");
  for (std::size_t i = 0; i < baseline.size(); ++i)
    DEMCAL_ASSERT(baseline[i].group == other[i].group,
                  "the evaluator changed group " + baseline[i].group + " to " + other[i].group);
}

} // namespace

EffectScore score_effect(const std::vector<double>& before, const std::vector<double>& after,
                         const std::vector<double>& u_val, int k_params,
                         const ScoreOptions& options) {
  validate_options(options);
  DEMCAL_ASSERT(before.size() == after.size() && before.size() == u_val.size(),
                "before, after and u_val of different sizes");
  DEMCAL_ASSERT(k_params >= 0, "a negative number of parameters");
  const double rho = options.noise_correlation;
  EffectScore s;
  s.parameters = k_params;
  double var = 0.0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    DEMCAL_ASSERT(u_val[i] > 0.0 && std::isfinite(u_val[i]), "u_val must be finite and > 0");
    const double x = before[i] / u_val[i], y = after[i] / u_val[i];
    s.chi2_before += x * x;
    s.chi2_after += y * y;
    var += 4.0 * (x * x + y * y - 2.0 * rho * x * y) + 4.0 * (1.0 - rho * rho); // Eq. 6
  }
  s.improvement = s.chi2_before - s.chi2_after;
  s.score = s.improvement - options.penalty_per_parameter * k_params; // Eq. 5
  // Rounding can leave a tiny negative variance when x = y and rho = 1.
  s.score_sd = std::sqrt(std::max(0.0, var));
  return s;
}

Selection greedy_selection(const std::vector<Candidate>& candidates, const GapEvaluator& evaluate,
                           const ScoreOptions& options) {
  validate_options(options);
  std::set<std::string> names;
  for (const Candidate& c : candidates) {
    if (c.name.empty()) throw InputError("a candidate effect without a name");
    if (!names.insert(c.name).second)
      throw InputError("candidate effect \"" + c.name + "\" is listed twice");
    if (c.parameters < 0)
      throw InputError("candidate effect \"" + c.name + "\" adds a negative number of parameters");
  }
  Selection sel;
  sel.baseline = evaluate({});
  std::vector<double> u;
  for (const GroupGap& g : sel.baseline)
    u.push_back(g.u_val);
  std::vector<double> current = gaps_of(sel.baseline);
  std::vector<bool> used(candidates.size(), false);
  for (;;) {
    std::optional<SelectionStep> best;
    std::size_t best_index = 0;
    std::vector<double> best_gaps;
    for (std::size_t c = 0; c < candidates.size(); ++c) {
      if (used[c]) continue;
      std::vector<std::string> trial = sel.selected;
      trial.push_back(candidates[c].name);
      const std::vector<GroupGap> after = evaluate(trial);
      check_same_groups(sel.baseline, after);
      const std::vector<double> gaps = gaps_of(after);
      const EffectScore score = score_effect(current, gaps, u, candidates[c].parameters, options);
      if (!best || score.score > best->score.score) {
        best = SelectionStep{candidates[c].name, score, 0.0, false};
        best_index = c;
        best_gaps = gaps;
      }
    }
    if (!best) break;
    const int k = best->score.parameters;
    best->threshold = k > 0 ? chi2_upper_quantile(options.alpha, k) : 0.0;
    // z_(1 - alpha) of the standard normal: P(Z > z) = alpha <=> P(Z^2 > z^2) = 2 alpha.
    const double z = std::sqrt(chi2_upper_quantile(std::min(2.0 * options.alpha, 0.999), 1.0));
    best->score_threshold = z * best->score.score_sd;
    best->significant = best->score.improvement > best->threshold &&
                        best->score.improvement > best->score_threshold;
    if (!best->significant) {
      sel.stopped = best;
      break;
    }
    used[best_index] = true;
    sel.selected.push_back(best->name);
    sel.steps.push_back(*best);
    current = best_gaps;
  }
  sel.final_gaps = evaluate(sel.selected);
  check_same_groups(sel.baseline, sel.final_gaps);
  return sel;
}

Verdict final_verdict(const GapSummary& part1, const std::vector<GroupGap>& after, bool named,
                      double alpha) {
  if (!(alpha > 0.0 && alpha < 1.0))
    throw InputError("alpha must be in (0, 1), got " + fmt_g(alpha));
  Verdict v;
  if (!part1.significant_global) {
    v.verdict = "no_significant_gap";
    return v;
  }
  std::vector<double> p;
  for (const GroupGap& g : after) {
    DEMCAL_ASSERT(g.u_val > 0.0, "group \"" + g.group + "\" has u_val = 0");
    p.push_back(normal_two_sided_p(g.gap / g.u_val));
  }
  const std::vector<double> adjusted = holm_adjust(p);
  for (std::size_t i = 0; i < after.size(); ++i)
    if (adjusted[i] < alpha) v.remaining.push_back(after[i].group);
  if (!named && v.remaining.empty()) {
    // The gap lies in patterns within experiments that no group mean shows (Eq. 3b).
    for (const BlockTest& b : part1.blocks)
      if (b.significant) v.remaining.push_back(b.block + " (by experiment)");
    if (v.remaining.empty()) v.remaining.push_back("the global test");
  }
  v.verdict = v.remaining.empty() ? "explained" : "not_explained";
  return v;
}

nlohmann::json to_json(const EffectScore& s) {
  return {
      {"chi2_before", s.chi2_before}, {"chi2_after", s.chi2_after}, {"improvement", s.improvement},
      {"parameters", s.parameters},   {"score", s.score},           {"score_sd", s.score_sd}};
}

namespace {

nlohmann::json step_json(const SelectionStep& s) {
  nlohmann::json j = to_json(s.score);
  j["name"] = s.name;
  j["threshold"] = s.threshold;
  j["score_threshold"] = s.score_threshold;
  j["significant"] = s.significant;
  return j;
}

} // namespace

nlohmann::json to_json(const Selection& s) {
  nlohmann::json steps = nlohmann::json::array(), baseline = nlohmann::json::array(),
                 final_gaps = nlohmann::json::array();
  for (const SelectionStep& st : s.steps)
    steps.push_back(step_json(st));
  for (const GroupGap& g : s.baseline)
    baseline.push_back(to_json(g));
  for (const GroupGap& g : s.final_gaps)
    final_gaps.push_back(to_json(g));
  nlohmann::json j = {{"selected", s.selected},
                      {"steps", steps},
                      {"baseline", baseline},
                      {"final_gaps", final_gaps}};
  j["stopped"] = s.stopped ? step_json(*s.stopped) : nlohmann::json(nullptr);
  return j;
}

nlohmann::json to_json(const Verdict& v) {
  return {{"verdict", v.verdict}, {"remaining", v.remaining}};
}

} // namespace demcal::diagnosis
