// Scoring of candidate effects (Eqs. 4-6 of scoring.hpp), greedy forward selection and the final
// verdict, on analytic cases whose answers follow by hand.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "demcal/diagnosis/distributions.hpp"
#include "demcal/diagnosis/scoring.hpp"
#include "helpers.hpp"

using namespace demcal::diagnosis;
using demcal::diagnosis::testing::input_error;

namespace {

GroupGap gap(const std::string& name, double g, double u) {
  GroupGap out;
  out.group = name;
  out.n = 1;
  out.gap = g;
  out.u_val = u;
  out.z = g / u;
  out.p = normal_two_sided_p(out.z);
  out.p_holm = out.p;
  return out;
}

bool has(const std::vector<std::string>& set, const std::string& name) {
  return std::find(set.begin(), set.end(), name) != set.end();
}

} // namespace

TEST_CASE("the effect that removes a known bias scores best", "[score]") {
  // Scaled gaps before: 5, 0, -1 (chi2 26).
  const std::vector<double> before = {0.10, 0.0, -0.02}, u = {0.02, 0.01, 0.02};
  const EffectScore a = score_effect(before, {0.0, 0.0, -0.02}, u, 1);  // removes the bias
  const EffectScore b = score_effect(before, {0.05, 0.0, -0.02}, u, 1); // removes half of it
  const EffectScore c = score_effect(before, {0.10, 0.0, -0.02}, u, 3); // removes nothing
  CHECK(a.chi2_before == Approx(26.0));
  CHECK(a.chi2_after == Approx(1.0));
  CHECK(a.improvement == Approx(25.0));
  CHECK(a.score == Approx(23.0));
  CHECK(b.score == Approx(26.0 - 7.25 - 2.0));
  CHECK(a.score > b.score);
  CHECK(c.score == Approx(-6.0)); // three parameters for nothing: -2 k
  CHECK(c.score < 0.0);
  // Shared noise (rho = 1): Var = 4 sum (x - y)^2 exactly.
  CHECK(a.score_sd == Approx(std::sqrt(4.0 * 25.0)));
  CHECK(c.score_sd == 0.0);
  CHECK(a.parameters == 1);

  ScoreOptions independent;
  independent.noise_correlation = 0.0;
  const EffectScore ai = score_effect(before, {0.0, 0.0, -0.02}, u, 1, independent);
  CHECK(ai.score_sd == Approx(std::sqrt((4.0 * 25 + 4) + 4.0 + (4.0 * 2 + 4))));
  ScoreOptions bic;
  bic.penalty_per_parameter = std::log(30.0);
  CHECK(score_effect(before, {0.0, 0.0, -0.02}, u, 2, bic).score ==
        Approx(25.0 - 2 * std::log(30.0)));

  ScoreOptions bad;
  bad.noise_correlation = 1.5;
  input_error([&] { score_effect(before, before, u, 1, bad); });
  bad = {};
  bad.penalty_per_parameter = -1;
  input_error([&] { score_effect(before, before, u, 1, bad); });
  CHECK_THROWS_AS(score_effect(before, {0.0}, u, 1), demcal::InvariantError);
}

TEST_CASE("score_sd is the exact spread of the improvement under Gaussian noise", "[score]") {
  const std::vector<double> before = {0.04, -0.01, 0.02}, after = {0.01, 0.015, 0.0},
                            u = {0.01, 0.01, 0.02};
  ScoreOptions opt;
  opt.noise_correlation = 0.6;
  const EffectScore s = score_effect(before, after, u, 0, opt);
  std::mt19937_64 rng(5);
  const int n = 20000;
  double sum = 0.0, sum2 = 0.0;
  for (int d = 0; d < n; ++d) {
    double imp = 0.0;
    for (std::size_t i = 0; i < before.size(); ++i) {
      const double nb = standard_normal(rng);
      const double na = 0.6 * nb + std::sqrt(1 - 0.36) * standard_normal(rng);
      const double x = before[i] / u[i] + nb, y = after[i] / u[i] + na;
      imp += x * x - y * y;
    }
    sum += imp;
    sum2 += imp * imp;
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  // Standard errors: sd / sqrt(n) for the mean, about sd / sqrt(2 n) for the sd (n = 20000).
  CHECK(std::abs(mean - s.improvement) < 4 * s.score_sd / std::sqrt(n));
  CHECK(sd == Approx(s.score_sd).epsilon(4 / std::sqrt(2.0 * n)));
}

TEST_CASE("greedy selection names both true effects and stops", "[greedy]") {
  // Truth: effect a removes a 5 u_val bias in g1, b (two parameters) a -6 u_val bias in g2; c does
  // nothing; d removes 0.5 u_val of noise in g3, less than any significant drop.
  const std::vector<Candidate> candidates = {{"a", 1}, {"b", 2}, {"c", 1}, {"d", 1}};
  std::vector<std::vector<std::string>> calls;
  const GapEvaluator evaluate = [&](const std::vector<std::string>& set) {
    calls.push_back(set);
    return std::vector<GroupGap>{
        gap("g1", has(set, "a") ? 0.0 : 0.05, 0.01), gap("g2", has(set, "b") ? 0.0 : -0.06, 0.01),
        gap("g3", has(set, "d") ? 0.0 : 0.005, 0.01), gap("g4", 0.0, 0.01)};
  };
  const Selection sel = greedy_selection(candidates, evaluate);
  CHECK(sel.selected == std::vector<std::string>{"b", "a"});
  REQUIRE(sel.steps.size() == 2);
  CHECK(sel.steps[0].score.improvement == Approx(36.0));
  CHECK(sel.steps[0].score.score == Approx(32.0));
  CHECK(sel.steps[0].threshold == Approx(chi2_upper_quantile(0.05, 2)));
  CHECK(sel.steps[0].significant);
  CHECK(sel.steps[1].score.score == Approx(23.0));
  CHECK(sel.steps[1].threshold == Approx(3.841458820694124).epsilon(1e-10));
  REQUIRE(sel.stopped.has_value());
  CHECK(sel.stopped->name == "d");
  CHECK(sel.stopped->score.improvement == Approx(0.25));
  CHECK_FALSE(sel.stopped->significant);
  CHECK(sel.baseline[1].gap == -0.06);
  CHECK(sel.final_gaps[0].gap == 0.0);
  CHECK(sel.final_gaps[1].gap == 0.0);
  // The evaluator saw the selection in order: baseline, 4 + 3 + 2 trials, the final set.
  CHECK(calls.front().empty());
  CHECK(calls.size() == 11);
  CHECK(calls[5] == std::vector<std::string>{"b", "a"});
  CHECK(calls.back() == std::vector<std::string>{"b", "a"});

  const nlohmann::json j = to_json(sel);
  CHECK(j.at("selected") == nlohmann::json({"b", "a"}));
  CHECK(j.at("stopped").at("name") == "d");
  CHECK(j.at("steps").at(0).at("score") == Approx(32.0));

  // Every candidate used up: no stopping step.
  const Selection all = greedy_selection({{"a", 1}, {"b", 1}}, evaluate);
  CHECK(all.selected.size() == 2);
  CHECK_FALSE(all.stopped.has_value());
  CHECK(greedy_selection({}, evaluate).selected.empty());

  input_error([&] { greedy_selection({{"a", 1}, {"a", 2}}, evaluate); });
  input_error([&] { greedy_selection({{"a", -1}}, evaluate); });
  const GapEvaluator unstable = [](const std::vector<std::string>& set) {
    return std::vector<GroupGap>{gap(set.empty() ? "g1" : "other", 0.05, 0.01)};
  };
  CHECK_THROWS_AS(greedy_selection({{"a", 1}}, unstable), demcal::InvariantError);
}

TEST_CASE("greedy selection does not name an effect whose improvement is within its noise",
          "[greedy]") {
  // "over" moves a 3 u_val gap by 4.5 u_val, to -1.5: chi2 drops by 9 - 2.25 = 6.75, above the
  // chi-square threshold 3.84 at one parameter, but the drop's sd (Eq. 6, rho = 1) is
  // 2 x 4.5 = 9 and 6.75 < 1.645 x 9: not named. "exact" removes a 5 u_val gap: 25 > 1.645 x 10.
  const GapEvaluator overshoot = [](const std::vector<std::string>& set) {
    return std::vector<GroupGap>{gap("g1", has(set, "over") ? -0.015 : 0.03, 0.01)};
  };
  const Selection none = greedy_selection({{"over", 1}}, overshoot);
  CHECK(none.selected.empty());
  REQUIRE(none.stopped.has_value());
  CHECK(none.stopped->score.improvement == Approx(6.75));
  CHECK(none.stopped->score.improvement > none.stopped->threshold);
  CHECK(none.stopped->score.score_sd == Approx(9.0));
  CHECK(none.stopped->score_threshold == Approx(1.6448536 * 9.0).epsilon(1e-6));
  CHECK_FALSE(none.stopped->significant);
  const GapEvaluator clean = [](const std::vector<std::string>& set) {
    return std::vector<GroupGap>{gap("g1", has(set, "exact") ? 0.0 : 0.05, 0.01)};
  };
  const Selection one = greedy_selection({{"exact", 1}}, clean);
  CHECK(one.selected == std::vector<std::string>{"exact"});
  CHECK(one.steps.front().score_threshold == Approx(1.6448536 * 10.0).epsilon(1e-6));
  CHECK(to_json(one).at("steps").at(0).contains("score_threshold"));
}

TEST_CASE("verdicts follow part 1 and the Holm-corrected after-gaps", "[verdict]") {
  GapSummary quiet;
  quiet.significant_global = false;
  GapSummary loud;
  loud.significant_global = true;
  const std::vector<GroupGap> big = {gap("g1", 0.05, 0.01), gap("g2", 0.0, 0.01)};
  CHECK(final_verdict(quiet, big, true).verdict == "no_significant_gap");
  CHECK(final_verdict(quiet, big, true).remaining.empty());

  const Verdict left = final_verdict(loud, big, true);
  CHECK(left.verdict == "not_explained");
  CHECK(left.remaining == std::vector<std::string>{"g1"});
  CHECK(to_json(left).at("remaining") == nlohmann::json({"g1"}));

  CHECK(final_verdict(loud, {gap("g1", 0.005, 0.01), gap("g2", -0.01, 0.01)}, true).verdict ==
        "explained");
  // No effect named: a significant global test stays unexplained, under the groups still
  // significant, else the experiments significant by Eq. 3b, else the global test itself.
  const std::vector<GroupGap> within = {gap("g1", 0.005, 0.01), gap("g2", -0.01, 0.01)};
  CHECK(final_verdict(loud, big, false).remaining == std::vector<std::string>{"g1"});
  const Verdict bare = final_verdict(loud, within, false);
  CHECK(bare.verdict == "not_explained");
  CHECK(bare.remaining == std::vector<std::string>{"the global test"});
  GapSummary patterned = loud;
  BlockTest quiet_block, loud_block;
  quiet_block.block = "ft4/P_5@100";
  loud_block.block = "ft4/P_5@50";
  loud_block.significant = true;
  patterned.blocks = {quiet_block, loud_block};
  CHECK(final_verdict(patterned, within, false).remaining ==
        std::vector<std::string>{"ft4/P_5@50 (by experiment)"});
  CHECK(final_verdict(patterned, within, true).verdict == "explained");
  // z = 2.5 is beyond 1.96 but within Holm's threshold over 10 groups (p 0.012 x 10 > 0.05).
  std::vector<GroupGap> ten;
  for (int i = 0; i < 10; ++i) {
    // Appended, not "g" + to_string: GCC 12's -Wrestrict misfires on that (GCC bug 105329).
    std::string name = "g";
    name += std::to_string(i);
    ten.push_back(gap(name, i == 0 ? 0.025 : 0.0, 0.01));
  }
  CHECK(final_verdict(loud, ten, true).verdict == "explained");
  CHECK(final_verdict(loud, {ten[0]}, true).verdict == "not_explained");
  input_error([&] { final_verdict(loud, big, true, 0.0); });
}
