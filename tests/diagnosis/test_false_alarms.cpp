// Monte Carlo of part 1 on synthetic data whose noise follows the stated uncertainties exactly:
// a model that matches within noise is flagged at the nominal rate, a bias of 4 u_val in one
// group is found in that group and does not leak into the others.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "demcal/diagnosis/distributions.hpp"
#include "demcal/diagnosis/observations.hpp"
#include "demcal/diagnosis/statistics.hpp"
#include "demcal/surrogate/distributions.hpp"
#include "helpers.hpp"

using namespace demcal::diagnosis;
using demcal::diagnosis::testing::observation;

namespace {

constexpr int kDraws = 2000;
constexpr double kAlpha = 0.05;
// Two-sided 99.9 % normal quantile: the binomial intervals below are the normal approximation
// n p +- 3.29 sqrt(n p (1 - p)), good to well under one count at n = 2000, p = 0.05.
constexpr double kZ999 = 3.2905267314919255;

// An FT4 campaign (one material, one block: every observation shares the calibrated inputs and
// the preset) and a mixing experiment (its own block), with the truth as both D and S.
std::vector<Observation> truth() {
  std::vector<Observation> obs;
  const std::string ft4 = "ft4/P_32", mix = "mix/dry_P_5_W_6";
  // Relative components of FT4 energies: 2 % repeat scatter, 1.5 % seed, 2 % input, 3 % preset.
  const auto energy = [&](const std::string& id, double v) {
    obs.push_back(observation(id, v, v, 0.02 * v, 0.015 * v, 0.02 * v, 0.03 * v, ft4));
  };
  const double speeds[] = {100, 70, 40, 10};
  for (double s : speeds)
    energy(ft4_energy_id("P_32", s), 2200 * std::pow(100 / s, 0.15));
  for (double s : {100.0, 40.0})
    for (int d = 0; d < 4; ++d)
      energy(ft4_segment_id("P_32", s, 10 * d, 10 * (d + 1)), 300 + 120 * d + (s < 50 ? 60 : 0));
  obs.push_back(observation(bulk_density_id("P_32"), 1005.88, 1005.88, 3, 2, 4, 5, ft4));
  // Chroma (C* about 20-30) of 8 points at 3 stops: instrument noise 0.3, seed 0.5; inputs and
  // mesh correlated over the experiment.
  for (double t : {0.0, 60.0, 120.0})
    for (int p = 1; p <= 8; ++p) {
      const double c = 22 + 0.8 * p + t / 60;
      obs.push_back(observation(chroma_id("dry_P_5_W_6", t, p), c, c, 0.3, 0.5, 0.4, 0.3, mix));
    }
  for (double t : {0.0, 60.0, 120.0}) {
    const double r = 0.9 * std::exp(-t / 100);
    obs.push_back(observation(rsd_id("dry_P_5_W_6", t), r, r, 0.03, 0.04, 0.02, 0.02, mix));
  }
  obs.push_back(observation(fill_level_id("dry_P_5_W_6"), 20, 20, 0.5, 0.2, 0.3, 0.2, mix));
  return obs;
}

// One synthetic experiment: D = truth + u_meas N, S = truth + u_seed N + (shared per block)
// u_input N_in + u_num N_num, so the relative errors have the covariance of Eq. 1 (up to the
// O(u_meas / D) effect of scaling by the noisy D). Where the block's members carry input
// predictions P_ki of K sets, the input error is sum_k (P_ki - mean_k P_ki) N_k / sqrt(K - 1) with
// N_k shared by the block, whose covariance is Eq. 1's sample covariance A exactly.
std::vector<Observation> draw(const std::vector<Observation>& t, std::mt19937_64& rng) {
  struct Shared {
    double zi = 0, zn = 0;
    std::vector<double> zk;
  };
  std::map<std::string, Shared> block;
  for (const Observation& o : t)
    if (!block.count(o.block)) {
      Shared& z = block[o.block];
      z.zi = standard_normal(rng);
      z.zn = standard_normal(rng);
      for (std::size_t k = 0; k < o.input_predictions.size(); ++k)
        z.zk.push_back(standard_normal(rng));
    }
  std::vector<Observation> out = t;
  for (Observation& o : out) {
    const Shared& z = block.at(o.block);
    double input = o.u_input * z.zi;
    if (!o.input_predictions.empty()) {
      const auto k_sets = static_cast<double>(o.input_predictions.size());
      double mean = 0.0;
      for (double v : o.input_predictions)
        mean += v / k_sets;
      input = 0.0;
      for (std::size_t k = 0; k < o.input_predictions.size(); ++k)
        input += (o.input_predictions[k] - mean) * z.zk[k] / std::sqrt(k_sets - 1.0);
    }
    o.measured += o.u_meas * standard_normal(rng);
    o.predicted += o.u_seed * standard_normal(rng) + input + o.u_num * z.zn;
  }
  return out;
}

struct Interval {
  double lo, hi;
};
Interval binomial999(double p, int n) {
  const double mean = p * n, sd = std::sqrt(n * p * (1 - p));
  return {(mean - kZ999 * sd) / n, (mean + kZ999 * sd) / n};
}

} // namespace

TEST_CASE("a model that matches within noise alarms at the nominal rate", "[montecarlo]") {
  const std::vector<Observation> t = truth();
  const std::vector<Group> groups = standard_groups(t);
  REQUIRE(groups.size() == 14);
  std::mt19937_64 rng(20240611);
  GapOptions opt;
  opt.alpha = kAlpha;
  int global_alarms = 0, any_group_alarm = 0, any_block_alarm = 0;
  std::vector<double> sum_z(groups.size()), sum_z2(groups.size());
  for (int d = 0; d < kDraws; ++d) {
    const GapSummary s = compute_gap(draw(t, rng), groups, opt);
    global_alarms += s.significant_global ? 1 : 0;
    bool any_block = false;
    for (const BlockTest& b : s.blocks)
      any_block = any_block || b.significant;
    any_block_alarm += any_block ? 1 : 0;
    bool any = false;
    for (std::size_t g = 0; g < groups.size(); ++g) {
      sum_z[g] += s.groups[g].z;
      sum_z2[g] += s.groups[g].z * s.groups[g].z;
      any = any || s.groups[g].significant;
    }
    any_group_alarm += any ? 1 : 0;
  }
  const Interval nominal = binomial999(kAlpha, kDraws);
  const double rate = static_cast<double>(global_alarms) / kDraws;
  INFO("global false-alarm rate " << rate << ", allowed [" << nominal.lo << ", " << nominal.hi
                                  << "]");
  CHECK(rate >= nominal.lo);
  CHECK(rate <= nominal.hi);
  // Holm controls the family-wise rate at alpha (at most, as the groups are correlated).
  const double family = static_cast<double>(any_group_alarm) / kDraws;
  INFO("family-wise group alarm rate " << family);
  CHECK(family <= nominal.hi);
  // The blocks' chi2 (Eq. 3b), Holm-adjusted over the 2 blocks: family-wise at most alpha.
  const double blocks = static_cast<double>(any_block_alarm) / kDraws;
  INFO("family-wise block alarm rate " << blocks);
  CHECK(blocks <= nominal.hi);
  CHECK(blocks >= binomial999(0.5 * kAlpha, kDraws).lo);
  // Every group's z is standard normal: u_val (Eq. 2) accounts for the block correlations. The
  // 99.9 % bounds are Bonferroni-split over the groups (z 3.9): mean +- 3.9 / sqrt(n), variance
  // +- 3.9 sqrt(2 / n).
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const double mean = sum_z[g] / kDraws, var = sum_z2[g] / kDraws - mean * mean;
    INFO(groups[g].name << ": mean z " << mean << ", var z " << var);
    CHECK(std::abs(mean) < 3.9 / std::sqrt(kDraws));
    CHECK(std::abs(var - 1.0) < 3.9 * std::sqrt(2.0 / kDraws));
  }
}

TEST_CASE("a bias of 4 u_val in one group is flagged there and only there", "[montecarlo]") {
  const std::vector<Observation> t = truth();
  const std::vector<Group> groups = standard_groups(t);
  std::size_t target = groups.size();
  for (std::size_t g = 0; g < groups.size(); ++g)
    if (groups[g].name == "ft4/P_32/Ef@40") target = g;
  REQUIRE(target < groups.size());
  // The bias shifts every member's relative error by 4 u_val of the group (computed at the truth).
  const double bias = 4.0 * group_gap(t, groups[target]).u_val;
  std::vector<Observation> biased_truth = t;
  for (std::size_t m : groups[target].members)
    biased_truth[m].predicted *= 1.0 + bias;

  std::mt19937_64 rng_a(77), rng_b(77);
  int flagged = 0, only_target = 0, clean_others = 0, other_changed = 0;
  double sum_z = 0.0;
  for (int d = 0; d < kDraws; ++d) {
    // The same noise on the unbiased and the biased model: only the target's members differ.
    const GapSummary plain = compute_gap(draw(t, rng_a), groups);
    const GapSummary s = compute_gap(draw(biased_truth, rng_b), groups);
    flagged += s.groups[target].significant ? 1 : 0;
    sum_z += s.groups[target].z - plain.groups[target].z;
    bool others = false;
    for (std::size_t g = 0; g < groups.size(); ++g) {
      if (g == target) continue;
      others = others || s.groups[g].significant;
      // Groups of other units (and the other FT4 groups) are untouched: no pooling across groups.
      if (s.groups[g].gap != plain.groups[g].gap || s.groups[g].u_val != plain.groups[g].u_val)
        ++other_changed;
    }
    only_target += (s.groups[target].significant && !others) ? 1 : 0;
    clean_others += others ? 0 : 1;
  }
  CHECK(other_changed == 0);
  CHECK(sum_z / kDraws == Approx(4.0).margin(0.05));
  // Power of the first Holm step at 14 groups: Pr(|N(4, 1)| > z_{alpha / 28} = 2.91) = 0.86; the
  // step-down can only add to it. The family-wise error over the 13 others is at most alpha.
  const double power = static_cast<double>(flagged) / kDraws;
  const double only = static_cast<double>(only_target) / static_cast<double>(flagged);
  const double clean = static_cast<double>(clean_others) / kDraws;
  INFO("flagged in " << power << " of draws; alone among those in " << only
                     << "; no other group flagged in " << clean);
  CHECK(power >= binomial999(0.86, kDraws).lo);
  CHECK(only > 0.95);
  CHECK(clean > 0.95);
}

TEST_CASE("input errors of mixed sign: the sets' sample covariance keeps z standard normal",
          "[montecarlo]") {
  // The truth with input predictions of 5 sets on the mixing block: a set that raises the chroma
  // of the end points lowers that of the central ones, and the FT4 block's sets move E_T and the
  // segments together but the bulk density against them.
  std::vector<Observation> t = truth();
  const double g[] = {1.2, -0.4, 0.9, -1.5, -0.2};
  for (Observation& o : t) {
    const ObservationId id = parse_id(o.id);
    double sign = 1.0;
    if (id.kind == Observable::chroma) sign = (id.point >= 3 && id.point <= 6) ? -1.0 : 1.0;
    if (id.kind == Observable::bulk_density) sign = -1.0;
    std::vector<double> p;
    for (double gk : g)
      p.push_back(o.predicted + sign * o.u_input * gk);
    set_input_predictions(o, p);
    // The draws below take these sets' covariance as the truth (not as an estimate of it), so
    // u_input is known here: no Student-t widening (Eq. 5).
    o.dof_input = std::numeric_limits<double>::infinity();
  }
  const std::vector<Group> groups = standard_groups(t);
  std::vector<Observation> rank_one = t; // the same u_input, fully correlated
  for (Observation& o : rank_one)
    o.input_predictions.clear();
  std::mt19937_64 rng(909);
  GapOptions opt;
  opt.alpha = kAlpha;
  int global_alarms = 0;
  std::vector<double> sum_z(groups.size()), sum_z2(groups.size());
  std::vector<double> sum_z2_rank_one(groups.size());
  for (int d = 0; d < kDraws; ++d) {
    const std::vector<Observation> x = draw(t, rng);
    const GapSummary s = compute_gap(x, groups, opt);
    global_alarms += s.significant_global ? 1 : 0;
    std::vector<Observation> y = x;
    for (Observation& o : y)
      o.input_predictions.clear();
    for (std::size_t k = 0; k < groups.size(); ++k) {
      sum_z[k] += s.groups[k].z;
      sum_z2[k] += s.groups[k].z * s.groups[k].z;
      const double z1 = group_gap(y, groups[k]).z;
      sum_z2_rank_one[k] += z1 * z1;
    }
  }
  const Interval nominal = binomial999(kAlpha, kDraws);
  const double rate = static_cast<double>(global_alarms) / kDraws;
  INFO("global false-alarm rate " << rate);
  CHECK(rate >= nominal.lo);
  CHECK(rate <= nominal.hi);
  for (std::size_t k = 0; k < groups.size(); ++k) {
    const double mean = sum_z[k] / kDraws, var = sum_z2[k] / kDraws - mean * mean;
    INFO(groups[k].name << ": mean z " << mean << ", var z " << var);
    CHECK(std::abs(mean) < 3.9 / std::sqrt(kDraws));
    CHECK(std::abs(var - 1.0) < 3.9 * std::sqrt(2.0 / kDraws));
  }
  // Full correlation adds the central and end points' input errors as if of one sign: a stop's
  // group of both regions gets a u_val too wide, its z a variance well below 1 (no power).
  std::size_t stop = groups.size();
  for (std::size_t k = 0; k < groups.size(); ++k)
    if (groups[k].name == "mix/dry_P_5_W_6/chroma@60s") stop = k;
  REQUIRE(stop < groups.size());
  const double var_rank_one = sum_z2_rank_one[stop] / kDraws;
  INFO("var z of the 60 s stop's chroma under full correlation: " << var_rank_one);
  CHECK(var_rank_one < 0.8);
}

namespace {

// One experiment whose u_seed is estimated as diagnose estimates it: R replicas of S, their sample
// sd times sqrt(1 + 1 / R) (D is one realisation of the seed scatter too), so u_seed^2 has R - 1
// degrees of freedom. sigma: the true seed sd of each observation (the truth's u_seed), D's
// instrument noise u_meas known. Without dofs (dof_seed = +inf) the tests would treat the
// estimate as exact.
std::vector<Observation> draw_replicas(const std::vector<Observation>& t, int replicas,
                                       bool with_dof, std::mt19937_64& rng) {
  std::map<std::string, std::pair<double, double>> shared; // block -> (input, num) deviates
  for (const Observation& o : t)
    if (!shared.count(o.block)) shared[o.block] = {standard_normal(rng), standard_normal(rng)};
  std::vector<Observation> out = t;
  for (Observation& o : out) {
    const double sigma = o.u_seed;
    const auto [zi, zn] = shared.at(o.block);
    const double truth = o.predicted;
    std::vector<double> runs;
    for (int r = 0; r < replicas; ++r)
      runs.push_back(truth + sigma * standard_normal(rng));
    const double n = replicas;
    const double mean = std::accumulate(runs.begin(), runs.end(), 0.0) / n;
    const double sd = replica_sd(runs);
    o.measured = truth + o.u_meas * standard_normal(rng) + sigma * standard_normal(rng);
    o.predicted = mean + o.u_input * zi + o.u_num * zn;
    o.u_seed = sd * std::sqrt(1.0 + 1.0 / n);
    o.dof_seed = with_dof ? n - 1.0 : std::numeric_limits<double>::infinity();
  }
  return out;
}

struct Rates {
  double global = 0, groups = 0, blocks = 0;
};

Rates replica_rates(const std::vector<Observation>& t, int replicas, bool with_dof, int draws,
                    std::uint64_t seed) {
  const std::vector<Group> groups = standard_groups(t);
  std::mt19937_64 rng(seed);
  GapOptions opt;
  opt.alpha = kAlpha;
  opt.null_draws = 400; // p resolved to 1/401, enough for Holm over 14 groups at 5 %
  int global = 0, group = 0, block = 0;
  for (int d = 0; d < draws; ++d) {
    const GapSummary s = compute_gap(draw_replicas(t, replicas, with_dof, rng), groups, opt);
    global += s.significant_global ? 1 : 0;
    bool any = false;
    for (const GroupGap& g : s.groups)
      any = any || g.significant;
    group += any ? 1 : 0;
    any = false;
    for (const BlockTest& b : s.blocks)
      any = any || b.significant;
    block += any ? 1 : 0;
  }
  return {static_cast<double>(global) / draws, static_cast<double>(group) / draws,
          static_cast<double>(block) / draws};
}

// The truth with the seed scatter dominant, as at the micro preset: FT4 energies 2 % known
// instrument scatter and 8 % seed, chroma 0.3 and 1.2, input and preset errors small.
std::vector<Observation> seed_dominated() {
  std::vector<Observation> t = truth();
  for (Observation& o : t) {
    const ObservationId id = parse_id(o.id);
    const double v = std::abs(o.measured);
    if (id.kind == Observable::ft4_energy || id.kind == Observable::ft4_segment) {
      o.u_meas = 0.02 * v;
      o.u_seed = 0.08 * v;
    } else {
      o.u_seed = 3.0 * o.u_meas;
    }
    o.u_input *= 0.25;
    o.u_num *= 0.25;
  }
  return t;
}

} // namespace

TEST_CASE("u_seed from replicas: the bootstrap of Eq. 3c against the normal reference",
          "[montecarlo]") {
  const std::vector<Observation> t = seed_dominated();
  constexpr int draws = 500;
  const Rates four = replica_rates(t, 4, true, draws, 515);
  const Rates known = replica_rates(t, 4, false, draws, 515);
  const Rates eight = replica_rates(t, 8, true, draws, 516);
  INFO("4 replicas, Eq. 3c: global "
       << four.global << ", groups " << four.groups << ", blocks " << four.blocks
       << "; taken as known: global " << known.global << ", groups " << known.groups << ", blocks "
       << known.blocks << "; 8 replicas, Eq. 3c: global " << eight.global << ", groups "
       << eight.groups << ", blocks " << eight.blocks);
  const Interval nominal = binomial999(kAlpha, draws);
  // Taking a 3-dof variance estimate as exact alarms many times too often.
  CHECK(known.global > 2.0 * nominal.hi);
  CHECK(known.groups > 2.0 * nominal.hi);
  CHECK(known.blocks > 2.0 * nominal.hi);
  // The bootstrap brings the global test to alpha. The plug-in of C leaves the Holm families
  // somewhat above it at 4 replicas (an observation whose u_seed came out small has a null
  // with too light a tail, since its known u_meas then weighs too much): at most 2 alpha and
  // 3 alpha here, measured 0.084 and 0.124.
  CHECK(four.global >= nominal.lo);
  CHECK(four.global <= nominal.hi);
  CHECK(four.blocks <= 2.0 * kAlpha);
  CHECK(four.groups <= 3.0 * kAlpha);
  // At 8 replicas (7 dof) every family is at alpha.
  CHECK(eight.global >= nominal.lo);
  CHECK(eight.global <= nominal.hi);
  CHECK(eight.blocks <= nominal.hi);
  CHECK(eight.groups <= nominal.hi);
}

TEST_CASE("Eq. 3c for one observation is Student's t", "[dof]") {
  // S - D with u_seed alone, estimated on 3 dof: z is t on 3 dof exactly, so the bootstrap's p
  // is Student's, to its Monte Carlo error (sd sqrt(p (1 - p) / M)).
  Observation o = demcal::diagnosis::testing::observation("ft4/P_5/E_T@50", 1000, 1100, 0, 40);
  o.dof_seed = 3;
  GapOptions opt;
  opt.null_draws = 20000;
  const GapSummary s = compute_gap({o}, {{"one", {0}}}, opt);
  const double p = demcal::surrogate::student_t_two_sided_p(2.5, 3.0);
  CHECK(s.groups[0].z == Approx(2.5));
  CHECK(std::abs(s.groups[0].p - p) < 4.0 * std::sqrt(p * (1 - p) / 20000));
  // chi2 = z^2 on 1 observation: the same tail.
  CHECK(std::abs(s.p_global - p) < 4.0 * std::sqrt(p * (1 - p) / 20000));
  CHECK(s.reference.find("bootstrap of 20000 draws") != std::string::npos);
  // Reproducible: the bootstrap is seeded.
  CHECK(compute_gap({o}, {{"one", {0}}}, opt).groups[0].p == s.groups[0].p);
  // Known, it is the normal's.
  o.dof_seed = std::numeric_limits<double>::infinity();
  const GapSummary k = compute_gap({o}, {{"one", {0}}}, opt);
  CHECK(k.groups[0].p == normal_two_sided_p(2.5));
  CHECK(k.reference.find("every uncertainty known") != std::string::npos);
  // Bad input: a dof that is not a whole number.
  o.dof_seed = 2.5;
  CHECK(demcal::diagnosis::testing::input_error([&] {
          validate_observations({o});
        }).find("dof_seed must be a whole number") != std::string::npos);
}
