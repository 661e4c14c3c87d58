// The effect search of part 2 (effect_search.hpp, Eqs. 7-8) on an analytic model whose answers
// are known: data from a truth with a rate-dependent bias, a calibrated model without it, and
// candidates that are the right effect, a wrong one the calibration data refute, and one that
// changes nothing. The right effect ranks first with its truth's parameter, is the only one
// selected, and explains the gap; the star surrogate interpolates a quadratic exactly.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "demcal/diagnosis/effect_search.hpp"
#include "demcal/diagnosis/observations.hpp"
#include "helpers.hpp"

using namespace demcal::diagnosis;
using demcal::diagnosis::testing::input_error;

namespace {

// Flow energies at four tip speeds, three observations each (E_T and two segments); the truth
// D = S0 (1 + beta (ln(100 / v) - x0)) with beta = 0.3 and 1 % noise, measured with u_meas = 1 %.
// The model without the effect is calibrated at 100 mm/s: it predicts S = S0 (1 - beta x0),
// which is D there. With x0 = 0 (the effect's reference speed is the calibration's) the
// calibration is right as it stands; with x0 > 0 it has compensated for the missing effect.
struct Case {
  std::vector<Observation> obs;
  std::vector<double> x; // ln(100 / v) per observation
  std::vector<std::size_t> calibration, held_out;
  std::vector<Fold> folds;
  std::vector<Group> groups;
  GapSummary part1;
};

Case rate_case(double x0 = 0.0) {
  Case c;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.01);
  const double speeds[] = {100, 70, 40, 10};
  std::size_t i = 0;
  for (double v : speeds) {
    Group g{"ft4/P/E@" + std::to_string(static_cast<int>(v)), {}};
    for (int k = 0; k < 3; ++k, ++i) {
      Observation o;
      o.id = ft4_segment_id("P", v, 10.0 * k, 10.0 * (k + 1));
      const double s0 = 100.0 + 20.0 * k;
      o.predicted = s0 * (1.0 - 0.3 * x0);
      const double x = std::log(100.0 / v);
      o.measured = s0 * (1.0 + 0.3 * (x - x0)) * (1.0 + noise(rng));
      o.u_meas = 0.01 * o.measured;
      o.block = "ft4/P@" + std::to_string(static_cast<int>(v));
      c.obs.push_back(o);
      c.x.push_back(x);
      g.members.push_back(i);
      (v == 100 ? c.calibration : c.held_out).push_back(i);
    }
    if (v != 100) c.groups.push_back(g);
  }
  // Leave one held-out group out in turn.
  for (const Group& g : c.groups) {
    Fold f;
    f.test_group = g.name;
    f.test = g.members;
    for (std::size_t j : c.held_out)
      if (std::find(g.members.begin(), g.members.end(), j) == g.members.end()) f.fit.push_back(j);
    c.folds.push_back(f);
  }
  std::vector<Observation> held;
  std::vector<Group> local;
  for (std::size_t j : c.held_out)
    held.push_back(c.obs[j]);
  for (std::size_t gi = 0; gi < c.groups.size(); ++gi)
    local.push_back({c.groups[gi].name, {3 * gi, 3 * gi + 1, 3 * gi + 2}});
  c.part1 = compute_gap(held, local);
  return c;
}

std::vector<SearchCandidate> candidates() {
  return {{"offset", {{"shift", -0.5, 0.5}}},
          {"rate", {{"beta", 0.0, 1.0}}},
          {"inert", {{"a", 0.0, 1.0}, {"b", -1.0, 1.0}}}};
}

/// The analytic model: the effects' changes of S at these parameters. "rate" and "rate_x0" scale
/// by 1 + beta (x - x0) (x0 = 0 and x0 of the case); a base shift t of "base:m" (the calibrated
/// scale) multiplies S by 1 + t / 2, which interacts with the effect's factor.
PointPrediction simulate(const Case& c,
                         const std::map<std::string, std::map<std::string, double>>& effects,
                         int& calls, double x0 = 0.0) {
  ++calls;
  PointPrediction p;
  for (std::size_t i = 0; i < c.obs.size(); ++i) {
    double s = c.obs[i].predicted;
    if (auto e = effects.find("rate"); e != effects.end()) s *= 1.0 + e->second.at("beta") * c.x[i];
    for (const char* name : {"rate_x0", "rate_x0_refit"})
      if (auto e = effects.find(name); e != effects.end()) {
        s *= 1.0 + e->second.at("beta") * (c.x[i] - x0);
        if (auto m = e->second.find(std::string(kBasePrefix) + "m"); m != e->second.end())
          s *= 1.0 + 0.5 * m->second;
      }
    if (auto e = effects.find("offset"); e != effects.end()) s *= 1.0 + e->second.at("shift");
    // "rate" at its design points (beta = 0, 0.5, 1), but between them it also moves the
    // calibration data (x = 0) by 1 + 0.2 sin(2 pi beta), which its surrogate cannot see.
    if (auto e = effects.find("rate_lying"); e != effects.end()) {
      const double beta = e->second.at("beta");
      s *= 1.0 + beta * c.x[i];
      if (c.x[i] == 0.0) s *= 1.0 + 0.2 * std::sin(2.0 * std::numbers::pi * beta);
    }
    p.predicted.push_back(s);
  }
  p.runs = {static_cast<std::int64_t>(calls)};
  return p;
}

/// The PointSimulator over the analytic model: each point in turn (`calls` counts points).
PointSimulator batch(const Case& c, int& calls, double x0 = 0.0) {
  return [&c, &calls, x0](const std::vector<EffectPoint>& points) {
    std::vector<PointPrediction> out;
    for (const EffectPoint& p : points)
      out.push_back(simulate(c, p, calls, x0));
    return out;
  };
}

std::vector<double> baseline(const Case& c) {
  std::vector<double> b;
  for (const Observation& o : c.obs)
    b.push_back(o.predicted);
  return b;
}

} // namespace

TEST_CASE("the star surrogate interpolates a separable quadratic exactly", "[search]") {
  // Delta(t) = 1 + 2 t0 - t1 + 3 t0^2 + 0.5 t1^2 at the five star points; one observation is
  // undefined (a NaN at one point).
  auto f = [](double t0, double t1) { return 1 + 2 * t0 - t1 + 3 * t0 * t0 + 0.5 * t1 * t1; };
  std::vector<std::vector<double>> delta;
  for (const std::vector<double>& t : star_design(2)) {
    delta.push_back({f(t[0], t[1]), t[0] > 0 ? std::nan("") : 1.0});
  }
  REQUIRE(delta.size() == 5);
  const StarSurrogate s(2, delta);
  CHECK(s.defined(0));
  CHECK_FALSE(s.defined(1));
  for (double t0 : {-1.0, -0.3, 0.0, 0.7})
    for (double t1 : {-0.6, 0.2, 1.0})
      CHECK(s.delta(0, {t0, t1}) == Approx(f(t0, t1)).epsilon(1e-12));
  const SearchCandidate c{"e", {{"p", 2.0, 4.0}, {"q", -1.0, 1.0}}};
  const auto values = decode(c, {0.5, -1.0});
  CHECK(values.at("p") == Approx(3.5));
  CHECK(values.at("q") == Approx(-1.0));
}

TEST_CASE("the right effect ranks first with its truth's parameter and explains the gap",
          "[search]") {
  const Case c = rate_case();
  REQUIRE(c.part1.significant_global);
  int calls = 0;
  const EffectSearch r = search_effects(c.obs, c.calibration, c.held_out, c.folds, c.groups,
                                        c.part1, candidates(), baseline(c), batch(c, calls));
  // Star designs (3 + 3 + 5 points), three confirmations, and no joint simulation: one effect.
  // The inert effect's fit stays at its centre (a flat objective keeps the start), a point its
  // star has simulated already: 13 distinct points.
  CHECK(r.simulations == 13);
  CHECK(calls == 13);
  REQUIRE(r.ranking.size() == 3);
  CHECK(r.ranking[0].effect == "rate");
  // The surrogate of an effect linear in beta is exact, so the fit finds the truth's beta to the
  // noise's precision.
  CHECK(r.ranking[0].params.at("beta") == Approx(0.3).margin(0.02));
  CHECK(r.ranking[0].params_sd.at("beta") < 0.02);
  CHECK(r.ranking[0].score.score > 100.0);
  // The offset cannot move the held-out data without breaking the calibration data: it is
  // fitted near 0 and scores below the right effect; the inert one scores its penalty, -2 k.
  CHECK(r.ranking[1].effect == "offset");
  CHECK(r.ranking[1].score.score < r.ranking[0].score.score);
  CHECK(r.ranking[2].effect == "inert");
  CHECK(r.ranking[2].score.score == Approx(-4.0));
  for (const RankedEffect& e : r.ranking)
    CHECK(e.confirmed.has_value());
  for (const GroupGap& g : r.ranking[0].gap_after)
    CHECK(std::abs(g.z) < 3.0);
  REQUIRE(r.selection.selected == std::vector<std::string>{"rate"});
  CHECK(r.verdict.verdict == "explained");
  // The calibration data (one group each) stay where the calibration put them.
  REQUIRE(r.calibration_after.size() == c.calibration.size());
  for (const GroupGap& g : r.calibration_after)
    CHECK_FALSE(g.significant);
  for (std::size_t g = 0; g < r.held_out_after.size(); ++g)
    CHECK(std::abs(r.held_out_after[g].gap) < std::abs(r.held_out_before[g].gap));
  const nlohmann::json j = to_json(r.ranking[0]);
  for (const char* key : {"effect", "score", "score_sd", "params", "gap_before", "gap_after"})
    CHECK(j.contains(key));
}

TEST_CASE("an effect the calibration compensated for is found once its base factor is refitted",
          "[search]") {
  // The effect is normalised at 40 mm/s, so it changes the 100 mm/s calibration data too: the
  // calibration without it has lowered the scale m by the factor 1 - beta x0. Alone, the effect
  // cannot fit the held-out speeds without breaking the calibration data; with m refitted (a
  // base parameter, shift t: S (1 + t / 2)) it recovers the truth: beta = 0.3 and
  // 1 + t / 2 = 1 / (1 - beta x0).
  const double x0 = std::log(100.0 / 40.0);
  const Case c = rate_case(x0);
  REQUIRE(c.part1.significant_global);
  int calls = 0;
  const std::vector<SearchCandidate> list = {
      {"rate_x0", {{"beta", 0.0, 1.0}}},
      {"rate_x0_refit", {{"beta", 0.0, 1.0}, {"m", -1.0, 1.0, true}}}};
  CHECK(list[1].own_parameters() == 1);
  REQUIRE(interaction_pairs(list[1]) == AxisPairs{{0, 1}});
  const EffectSearch r = search_effects(c.obs, c.calibration, c.held_out, c.folds, c.groups,
                                        c.part1, list, baseline(c), batch(c, calls, x0));
  // Star designs of 3 and 2 x 2 + 1 + 1 corner points, two confirmations.
  CHECK(r.simulations == 3 + 6 + 2);
  REQUIRE(r.ranking.size() == 2);
  CHECK(r.ranking[0].effect == "rate_x0_refit");
  // The change is bilinear in (beta, t), which the corner term makes exact: the fit is the
  // truth's to the noise and the grid.
  CHECK(r.ranking[0].params.at("beta") == Approx(0.3).margin(0.02));
  const double t_truth = 2.0 * (1.0 / (1.0 - 0.3 * x0) - 1.0);
  CHECK(r.ranking[0].params.at(std::string(kBasePrefix) + "m") == Approx(t_truth).margin(0.03));
  // The penalty counts the effect's own parameter only: both pay 2.
  CHECK(r.ranking[0].score.score > r.ranking[1].score.score + 50.0);
  REQUIRE(r.selection.selected == std::vector<std::string>{"rate_x0_refit"});
  CHECK(r.verdict.verdict == "explained");
  REQUIRE(r.ranking[0].confirmed.has_value());
  for (const GroupGap& g : *r.ranking[0].confirmed)
    CHECK(std::abs(g.z) < 3.0);
}

TEST_CASE("the screening keeps the right effect and the free ones, and spends fewer points",
          "[search]") {
  const Case c = rate_case();
  std::vector<SearchCandidate> list = candidates();
  list.push_back({"inert_measure", {{"a", 0.0, 1.0}}, /*remeasured=*/true});
  int calls = 0;
  EffectSearchOptions o;
  o.screen = 1;
  const EffectSearch r = search_effects(c.obs, c.calibration, c.held_out, c.folds, c.groups,
                                        c.part1, list, baseline(c), batch(c, calls), o);
  // Eq. 9 on the centre points: "rate" is linear in beta, so its signature fits the truth.
  REQUIRE(r.screening.size() == 4);
  CHECK(r.screening[0].effect == "rate");
  CHECK(r.screening[0].score.score > 100.0);
  CHECK(r.screening[0].alpha == Approx(0.6).margin(0.04)); // beta 0.3 = 0.6 x the centre's 0.5
  for (const ScreenedEffect& e : r.screening) {
    CHECK(e.kept == (e.effect == "rate" || e.effect == "inert_measure"));
    CHECK(e.runs.size() == 1);
  }
  // Four centres, the two kept stars' other 2 points each (their centres reused), and one
  // confirmation (inert_measure's fit is its centre): 9 points where the full search of four
  // candidates asks 16.
  CHECK(r.simulations == 9);
  CHECK(calls == 9);
  REQUIRE(r.ranking.size() == 2);
  CHECK(r.ranking[0].effect == "rate");
  CHECK(r.ranking[0].params.at("beta") == Approx(0.3).margin(0.02));
  REQUIRE(r.selection.selected == std::vector<std::string>{"rate"});
  CHECK(r.verdict.verdict == "explained");
  const nlohmann::json j = to_json(r.screening[0]);
  for (const char* key : {"effect", "score", "score_sd", "alpha", "kept", "runs"})
    CHECK(j.contains(key));

  int full_calls = 0;
  EffectSearchOptions none;
  none.screen = 0;
  const EffectSearch all = search_effects(c.obs, c.calibration, c.held_out, c.folds, c.groups,
                                          c.part1, list, baseline(c), batch(c, full_calls), none);
  CHECK(all.screening.empty());
  CHECK(all.simulations == 16);
  REQUIRE(all.ranking.size() == 4);
  CHECK(all.ranking[0].effect == "rate");
  CHECK(all.ranking[0].params == r.ranking[0].params);
  CHECK(all.ranking[0].score.score == r.ranking[0].score.score);
}

TEST_CASE("the screening refits the base factors with the signature", "[search]") {
  // As in the compensated case above: without its base factor the effect cannot fit the
  // held-out speeds and keep the calibration data; the screen's base column lets it.
  const double x0 = std::log(100.0 / 40.0);
  const Case c = rate_case(x0);
  int calls = 0;
  const std::vector<SearchCandidate> list = {
      {"offset", {{"shift", -0.5, 0.5}}},
      {"rate_x0", {{"beta", 0.0, 1.0}}},
      {"rate_x0_refit", {{"beta", 0.0, 1.0}, {"m", -1.0, 1.0, true}}}};
  EffectSearchOptions o;
  o.screen = 1;
  const EffectSearch r = search_effects(c.obs, c.calibration, c.held_out, c.folds, c.groups,
                                        c.part1, list, baseline(c), batch(c, calls, x0), o);
  REQUIRE(r.screening.size() == 3);
  CHECK(r.screening[0].effect == "rate_x0_refit");
  CHECK(r.screening[0].runs.size() == 2); // the centre and the base axis's +1
  CHECK(r.screening[0].score.score > r.screening[1].score.score + 50.0);
  REQUIRE(r.ranking.size() == 1);
  CHECK(r.ranking[0].effect == "rate_x0_refit");
  CHECK(r.ranking[0].params.at("beta") == Approx(0.3).margin(0.02));
  CHECK(r.verdict.verdict == "explained");
}

TEST_CASE("the surrogate's corner term is exact for a bilinear change", "[search]") {
  // Delta(t) = 1 + t0 - 2 t1 + t0^2 + 4 t0 t1 over the design of two axes with the pair (0, 1).
  auto f = [](double t0, double t1) { return 1 + t0 - 2 * t1 + t0 * t0 + 4 * t0 * t1; };
  const AxisPairs pairs{{0, 1}};
  const std::vector<std::vector<double>> design = star_design(2, pairs);
  REQUIRE(design.size() == 6);
  CHECK(design.back() == std::vector<double>{1.0, 1.0});
  std::vector<std::vector<double>> delta;
  for (const std::vector<double>& t : design)
    delta.push_back({f(t[0], t[1])});
  const StarSurrogate s(2, delta, pairs);
  for (double t0 : {-1.0, -0.4, 0.5})
    for (double t1 : {-0.8, 0.3, 1.0})
      CHECK(s.delta(0, {t0, t1}) == Approx(f(t0, t1)).epsilon(1e-12));
}

TEST_CASE("effects that break the calibration data do not explain the gap", "[search]") {
  // The surrogate of "rate_lying" is that of "rate": its fit brings the held-out data in, but the
  // confirmation at the fitted beta shows the 100 mm/s data moved by about 19 %.
  const Case c = rate_case();
  int calls = 0;
  const std::vector<SearchCandidate> list = {{"rate_lying", {{"beta", 0.0, 1.0}}}};
  const EffectSearch r = search_effects(c.obs, c.calibration, c.held_out, c.folds, c.groups,
                                        c.part1, list, baseline(c), batch(c, calls));
  REQUIRE(r.selection.selected == std::vector<std::string>{"rate_lying"});
  CHECK(r.ranking[0].params.at("beta") == Approx(0.3).margin(0.02));
  for (const GroupGap& g : r.held_out_after)
    CHECK_FALSE(g.significant);
  REQUIRE(r.calibration_before.size() == c.calibration.size());
  for (std::size_t g = 0; g < c.calibration.size(); ++g) {
    CHECK_FALSE(r.calibration_before[g].significant);
    CHECK(r.calibration_after[g].significant);
    CHECK(r.calibration_after[g].gap ==
          Approx(0.2 * std::sin(0.6 * std::numbers::pi)).margin(0.03));
  }
  CHECK(r.verdict.verdict == "not_explained");
  for (std::size_t i : c.calibration)
    CHECK(std::find(r.verdict.remaining.begin(), r.verdict.remaining.end(), c.obs[i].id) !=
          r.verdict.remaining.end());
}

TEST_CASE("a gap no candidate removes stays not explained", "[search]") {
  const Case c = rate_case();
  int calls = 0;
  const std::vector<SearchCandidate> wrong = {{"offset", {{"shift", -0.5, 0.5}}},
                                              {"inert", {{"a", 0.0, 1.0}}}};
  const EffectSearch r = search_effects(c.obs, c.calibration, c.held_out, c.folds, c.groups,
                                        c.part1, wrong, baseline(c), batch(c, calls));
  CHECK(r.verdict.verdict == "not_explained");
  CHECK_FALSE(r.verdict.remaining.empty());
}

TEST_CASE("the effect search refuses bad candidates and a split without folds", "[search]") {
  const Case c = rate_case();
  int calls = 0;
  auto run = [&](const std::vector<SearchCandidate>& list, const std::vector<Fold>& folds) {
    search_effects(c.obs, c.calibration, c.held_out, folds, c.groups, c.part1, list, baseline(c),
                   batch(c, calls));
  };
  CHECK_THAT(input_error([&] { run({}, c.folds); }), Catch::Contains("at least one candidate"));
  CHECK_THAT(input_error([&] {
               run({{"rate", {{"beta", 0, 1}}}, {"rate", {{"beta", 0, 1}}}}, c.folds);
             }),
             Catch::Contains("listed twice"));
  CHECK_THAT(input_error([&] {
               run({{"rate", {{"beta", 1, 1}}}}, c.folds);
             }),
             Catch::Contains("lo < hi"));
  CHECK_THAT(input_error([&] {
               run({{"rate", {}}}, c.folds);
             }),
             Catch::Contains("1 to 4 parameters"));
  CHECK_THAT(input_error([&] {
               run({{"rate", {{"m", -1, 1, true}, {"beta", 0, 1}}}}, c.folds);
             }),
             Catch::Contains("base parameters must follow"));
  CHECK_THAT(input_error([&] { run(candidates(), {}); }),
             Catch::Contains("a fold with a test part"));
  CHECK(calls == 0);
}
