// Validation uncertainty (Eqs. 1-2 of statistics.hpp), the global test (Eq. 3) on hand-computed
// examples, the JSON summary and the uncertainty-component helpers.
#include <catch2/catch.hpp>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "demcal/diagnosis/distributions.hpp"
#include "demcal/diagnosis/statistics.hpp"
#include "helpers.hpp"

using namespace demcal::diagnosis;
using demcal::diagnosis::testing::input_error;
using demcal::diagnosis::testing::observation;

namespace {

// Two observations in block X (one with a negative D), one with D = 0 (absolute error) and no
// block, one alone in block Y.
std::vector<Observation> hand_example() {
  return {observation("a", 100, 110, 2, 1, 3, 4, "X"), observation("b", -50, -45, 1, 0, 1, 0, "X"),
          observation("c", 0, 0.3, 0.1, 0, 0, 0.2), observation("d", 10, 9, 0.5, 0, 0.2, 0, "Y")};
}

} // namespace

TEST_CASE("relative errors and their covariance follow Eq. 1", "[uval]") {
  const std::vector<Observation> obs = hand_example();
  CHECK(relative_error(obs[0]) == Approx(0.1));
  CHECK(relative_error(obs[1]) == Approx(0.1)); // scaled by |D|
  CHECK(relative_error(obs[2]) == Approx(0.3)); // D = 0: absolute
  CHECK(relative_error(obs[3]) == Approx(-0.1));
  GapOptions wide;
  wide.absolute_below = 20; // |D| = 10 is now absolute too
  CHECK(relative_error(obs[3], wide) == Approx(-1.0));

  const Eigen::MatrixXd c = relative_covariance(obs);
  CHECK(c(0, 0) == Approx((4 + 1 + 9 + 16) / 1e4));
  CHECK(c(1, 1) == Approx((1 + 1) / 2500.0));
  CHECK(c(0, 1) == Approx(3.0 * 1.0 / (100 * 50)));
  CHECK(c(1, 0) == c(0, 1));
  CHECK(c(2, 2) == Approx(0.01 + 0.04));
  CHECK(c(3, 3) == Approx((0.25 + 0.04) / 100));
  CHECK(c(0, 2) == 0.0);
  CHECK(c(0, 3) == 0.0); // other block
  CHECK(c(2, 3) == 0.0);
}

TEST_CASE("a group's u_val adds correlated parts linearly within a block (Eq. 2)", "[uval]") {
  const std::vector<Observation> obs = hand_example();
  const GroupGap g = group_gap(obs, {"all", {0, 1, 2, 3}});
  CHECK(g.n == 4);
  CHECK(g.gap == Approx((0.1 + 0.1 + 0.3 - 0.1) / 4));
  const double independent = (5e-4 + 4e-4 + 0.01 + 0.0025) / 16;
  const double block_x = std::pow((0.03 + 0.02) / 4, 2) + std::pow(0.04 / 4, 2);
  const double block_y = std::pow(0.02 / 4, 2);
  const double alone = std::pow(0.2 / 4, 2);
  CHECK(g.u_val == Approx(std::sqrt(independent + block_x + block_y + alone)).epsilon(1e-13));
  CHECK(g.z == Approx(g.gap / g.u_val));
  CHECK(g.p == Approx(normal_two_sided_p(g.z)));

  // The same as w^T C w with w = 1/n on the members.
  const Eigen::MatrixXd c = relative_covariance(obs);
  const Eigen::VectorXd w = Eigen::VectorXd::Constant(4, 0.25);
  CHECK(g.u_val == Approx(std::sqrt(w.dot(c * w))).epsilon(1e-13));
  const GroupGap sub = group_gap(obs, {"x", {1, 3}});
  Eigen::VectorXd w2 = Eigen::VectorXd::Zero(4);
  w2(1) = w2(3) = 0.5;
  CHECK(sub.u_val == Approx(std::sqrt(w2.dot(c * w2))).epsilon(1e-13));
  CHECK_THROWS_AS(group_gap(obs, {"empty", {}}), demcal::InvariantError);
  CHECK_THROWS_AS(group_gap(obs, {"far", {7}}), demcal::InvariantError);
}

TEST_CASE("the global test counts each observation once with the full covariance", "[global]") {
  const std::vector<Observation> obs = hand_example();
  const GlobalTest t = global_test(obs);
  // Block X by the 2 x 2 inverse, the other two alone.
  const double c00 = 3e-3, c11 = 8e-4, c01 = 6e-4, det = c00 * c11 - c01 * c01;
  const double x = 0.01 * (c11 - 2 * c01 + c00) / det;
  const double expected = x + 0.09 / 0.05 + 0.01 / 2.9e-3;
  CHECK(t.chi2 == Approx(expected).epsilon(1e-12));
  CHECK(t.dof == 4);
  CHECK(t.p == Approx(chi2_survival(expected, 4)).epsilon(1e-12));
  // Eq. 3b: the blocks in the order of their first observations, an unblocked one under its id.
  REQUIRE(t.blocks.size() == 3);
  CHECK(t.blocks[0].block == "X");
  CHECK(t.blocks[0].dof == 2);
  CHECK(t.blocks[0].chi2 == Approx(x).epsilon(1e-12));
  CHECK(t.blocks[1].block == "c");
  CHECK(t.blocks[1].chi2 == Approx(0.09 / 0.05).epsilon(1e-12));
  CHECK(t.blocks[2].block == "Y");
  CHECK(t.blocks[2].p == Approx(chi2_survival(0.01 / 2.9e-3, 1)).epsilon(1e-12));
  CHECK(t.blocks[0].chi2 + t.blocks[1].chi2 + t.blocks[2].chi2 == Approx(t.chi2).epsilon(1e-12));

  // Proportional u_input and no independent part: C is singular.
  const std::vector<Observation> singular = {observation("s1", 1, 1.1, 0, 0, 0.1, 0, "Z"),
                                             observation("s2", 2, 2.1, 0, 0, 0.2, 0, "Z")};
  try {
    global_test(singular);
    FAIL("expected an InvariantError");
  } catch (const demcal::InvariantError& e) {
    CHECK(std::string(e.what()).find("singular") != std::string::npos);
  }
}

TEST_CASE("compute_gap reports groups with Holm p-values and a verdict", "[summary]") {
  std::vector<Observation> obs;
  for (int i = 0; i < 4; ++i)
    obs.push_back(observation("small" + std::to_string(i), 10, 10.1, 0.5));
  for (int i = 0; i < 4; ++i)
    obs.push_back(observation("big" + std::to_string(i), 1000, 1000 + (i % 2 ? 5 : -5), 20));
  const std::vector<Group> groups = {{"small", {0, 1, 2, 3}}, {"big", {4, 5, 6, 7}}};
  const GapSummary quiet = compute_gap(obs, groups);
  CHECK_FALSE(quiet.significant_global);
  CHECK(quiet.verdict == "no_significant_gap");
  CHECK(quiet.dof == 8);
  REQUIRE(quiet.groups.size() == 2);
  CHECK(quiet.groups[0].gap == Approx(0.01));
  CHECK(quiet.groups[0].u_val == Approx(0.05 / 2)); // four independent 5 %: 5 % / sqrt(4)
  CHECK(quiet.groups[1].gap == Approx(0.0).margin(1e-15));

  for (int i = 0; i < 4; ++i)
    obs[static_cast<std::size_t>(i)].predicted = 11.5; // +15 %: z = 6
  const GapSummary loud = compute_gap(obs, groups);
  CHECK(loud.significant_global);
  CHECK(loud.verdict == "not_explained");
  CHECK(loud.groups[0].z == Approx(6.0));
  CHECK(loud.groups[0].significant);
  CHECK_FALSE(loud.groups[1].significant);
  const std::vector<double> holm = holm_adjust({loud.groups[0].p, loud.groups[1].p});
  CHECK(loud.groups[0].p_holm == holm[0]);
  CHECK(loud.groups[1].p_holm == holm[1]);

  // Every observation is its own block here: the 4 shifted ones are significant after Holm.
  REQUIRE(loud.blocks.size() == 8);
  CHECK(loud.blocks[0].block == "small0");
  CHECK(loud.blocks[0].chi2 == Approx(9.0)); // (15 % / 5 %)^2
  std::vector<double> pb;
  for (const BlockTest& b : loud.blocks)
    pb.push_back(b.p);
  const std::vector<double> holm_blocks = holm_adjust(pb);
  for (std::size_t b = 0; b < loud.blocks.size(); ++b) {
    CHECK(loud.blocks[b].p_holm == holm_blocks[b]);
    CHECK(loud.blocks[b].significant == (b < 4));
  }

  const nlohmann::json j = to_json(loud);
  CHECK(j.at("verdict") == "not_explained");
  CHECK(j.at("blocks").size() == 8);
  CHECK(j.at("blocks").at(0).at("block") == "small0");
  CHECK(j.at("dof") == 8);
  std::set<std::string> keys;
  for (const auto& [k, v] : j.at("groups").at(0).items())
    keys.insert(k);
  CHECK(keys ==
        std::set<std::string>{"group", "n", "gap", "u_val", "z", "p", "p_holm", "significant"});
  CHECK(j.at("groups").at(0).at("group") == "small");
  CHECK(j.at("groups").at(0).at("significant") == true);

  GapOptions bad;
  bad.alpha = 1.5;
  CHECK(input_error([&] { compute_gap(obs, groups, bad); }).find("alpha") != std::string::npos);
  input_error([&] { compute_gap({}, {}); });
}

TEST_CASE("input predictions give u_input the sets' sample covariance (Eq. 1)", "[uval]") {
  // Block X: a and b predicted by 3 sets, b moving against a; c in X without u_input; d alone.
  std::vector<Observation> obs = {
      observation("a", 100, 110, 2, 0, 0, 4, "X"), observation("b", -50, -45, 1, 0, 0, 0, "X"),
      observation("c", 20, 21, 1, 0, 0, 0, "X"), observation("d", 10, 9, 0.5, 0, 0, 0, "")};
  set_input_predictions(obs[0], {107, 110, 113}); // deviations -3 0 3, sd 3
  set_input_predictions(obs[1], {-44, -45, -46}); // deviations 1 0 -1, sd 1
  set_input_predictions(obs[3], {8.5, 9.5});      // deviations -0.5 0.5
  CHECK(obs[0].u_input == Approx(3.0));
  CHECK(obs[1].u_input == Approx(1.0));
  CHECK(obs[3].u_input == Approx(std::sqrt(0.5)));
  validate_observations(obs);

  const Eigen::MatrixXd c = relative_covariance(obs);
  CHECK(c(0, 0) == Approx((4 + 9 + 16) / 1e4));
  CHECK(c(1, 1) == Approx((1 + 1) / 2500.0));
  // (1/2) ((-3)(1) + 0 + (3)(-1)) / (100 * 50): the sets' covariance, of the opposite sign to
  // what full correlation (+3 / 5000) would give; u_num of b is 0.
  CHECK(c(0, 1) == Approx(-3.0 / 5000));
  CHECK(c(0, 2) == 0.0);
  CHECK(c(3, 3) == Approx((0.25 + 0.5) / 100));

  // Eq. 2: the per-set sums of d over the members, (1/(K-1)) sum_k (sum_i d_ki)^2.
  const GroupGap g = group_gap(obs, {"ab", {0, 1}});
  const double d1 = -0.03 + 0.02, d3 = 0.03 - 0.02;
  const double input = (d1 * d1 + d3 * d3) / 2;
  const double independent = 4e-4 + 4e-4, num = 0.04 * 0.04;
  CHECK(g.u_val == Approx(std::sqrt(independent + input + num) / 2).epsilon(1e-13));
  Eigen::VectorXd w = Eigen::VectorXd::Zero(4);
  w(0) = w(1) = 0.5;
  CHECK(g.u_val == Approx(std::sqrt(w.dot(c * w))).epsilon(1e-13));
  const GroupGap all = group_gap(obs, {"all", {0, 1, 2, 3}});
  const Eigen::VectorXd w4 = Eigen::VectorXd::Constant(4, 0.25);
  CHECK(all.u_val == Approx(std::sqrt(w4.dot(c * w4))).epsilon(1e-13));

  // Deviations of one sign in proportion to u_input: the same C as full correlation.
  std::vector<Observation> same = obs, full = obs;
  set_input_predictions(same[1], {-46, -45, -44});
  full[0].input_predictions.clear();
  full[1].input_predictions = {};
  full[1].u_input = 1.0;
  full[3].input_predictions.clear();
  CHECK(relative_covariance(same).isApprox(relative_covariance(full), 1e-13));
  CHECK(group_gap(same, {"ab", {0, 1}}).u_val ==
        Approx(group_gap(full, {"ab", {0, 1}}).u_val).epsilon(1e-13));

  // Validation: a block mixing sets with full correlation, different counts, a u_input that is
  // not the predictions' sd, a single prediction.
  std::vector<Observation> mixed = obs;
  mixed[2].u_input = 0.5;
  CHECK(input_error([&] { validate_observations(mixed); }).find("same sets") != std::string::npos);
  std::vector<Observation> counts = obs;
  set_input_predictions(counts[1], {-44, -45, -46, -45});
  CHECK(input_error([&] { validate_observations(counts); }).find("block \"X\"") !=
        std::string::npos);
  std::vector<Observation> off = obs;
  off[0].u_input = 2.0;
  CHECK(input_error([&] { validate_observations(off); }).find("sample standard deviation") !=
        std::string::npos);
  std::vector<Observation> one = obs;
  one[3].input_predictions = {9.0};
  input_error([&] { validate_observations(one); });
  Observation bad = obs[0];
  input_error([&] { set_input_predictions(bad, {1.0, std::nan("")}); });
}

TEST_CASE("replica and measurement uncertainties", "[components]") {
  const std::vector<double> v = {2, 4, 4, 4, 5, 5, 7, 9}; // mean 5, sum of squares 32
  CHECK(replica_sd(v) == Approx(std::sqrt(32.0 / 7)));
  CHECK(measurement_u(v) == Approx(std::sqrt(32.0 / 7) / std::sqrt(8.0)));
  CHECK(replica_sd({1, 1}) == 0.0);
  CHECK(input_error([] { replica_sd({3}); }).find("at least 2") != std::string::npos);
  input_error([] { measurement_u({}); });
}

TEST_CASE("in-tolerance sampling is seeded and rejects by the tolerance", "[components]") {
  const auto f = [](const Eigen::VectorXd& x) { return std::abs(x(0)) + std::abs(x(1)); };
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(2, -1.0), hi = -lo;
  const InToleranceSample s = in_tolerance_sample(f, lo, hi, 0.5, 400, 11, 100000);
  REQUIRE(s.points.size() == 400);
  REQUIRE(s.errors.size() == 400);
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    CHECK(s.errors[i] <= 0.5);
    CHECK(s.errors[i] == f(s.points[i]));
  }
  // The diamond |x| + |y| <= 0.5 covers 0.5 of the box's area 4.
  const double p = 0.125, se = std::sqrt(p * (1 - p) / static_cast<double>(s.tries));
  CHECK(std::abs(s.acceptance_rate - p) < 4 * se);
  CHECK(s.acceptance_rate == Approx(400.0 / static_cast<double>(s.tries)));

  const InToleranceSample again = in_tolerance_sample(f, lo, hi, 0.5, 400, 11, 100000);
  CHECK(again.tries == s.tries);
  CHECK(again.points == s.points);
  const InToleranceSample other = in_tolerance_sample(f, lo, hi, 0.5, 400, 12, 100000);
  CHECK(other.points != s.points);

  // The first draw is uniform01 mapped onto the box, component by component.
  std::mt19937_64 rng(11);
  const double x0 = -1 + 2 * uniform01(rng), x1 = -1 + 2 * uniform01(rng);
  const InToleranceSample all = in_tolerance_sample(f, lo, hi, 10.0, 1, 11, 5);
  REQUIRE(all.points.size() == 1);
  CHECK(all.points[0](0) == x0);
  CHECK(all.points[0](1) == x1);
  CHECK(all.acceptance_rate == 1.0);

  // Out of tries: what was found, no error; a NaN is never accepted.
  const InToleranceSample few = in_tolerance_sample(f, lo, hi, 0.5, 1000, 3, 100);
  CHECK(few.tries == 100);
  CHECK(few.points.size() < 100);
  const auto nan = [](const Eigen::VectorXd&) { return std::nan(""); };
  const InToleranceSample none = in_tolerance_sample(nan, lo, hi, 0.5, 5, 3, 50);
  CHECK(none.points.empty());
  CHECK(none.acceptance_rate == 0.0);
  CHECK(in_tolerance_sample(f, lo, hi, 0.5, 0, 3, 50).tries == 0);
}
