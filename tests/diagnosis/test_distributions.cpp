// The incomplete gamma function, the chi-square survival and quantile, Holm's correction and the
// portable random numbers against closed forms and published values.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <vector>

#include "demcal/diagnosis/distributions.hpp"
#include "demcal/diagnosis/statistics.hpp"
#include "demcal/util/error.hpp"

using namespace demcal::diagnosis;

namespace {

// Q(k, x) for integer k: e^-x sum_{j < k} x^j / j! (the Poisson tail identity), summed with each
// term in logarithms so k = 100 does not overflow. Independent of the series and the fraction.
double q_integer(int k, double x) {
  double sum = 0.0;
  for (int j = 0; j < k; ++j)
    sum += std::exp(j * std::log(x) - x - std::lgamma(j + 1.0));
  return sum;
}

} // namespace

TEST_CASE("P and Q of the incomplete gamma function match closed forms", "[gamma]") {
  for (double x : {0.01, 0.3, 1.0, 2.5, 7.0, 30.0}) {
    // a = 1: P = 1 - e^-x; a = 1/2: Q = erfc(sqrt x).
    CHECK(regularized_gamma_p(1.0, x) == Approx(1.0 - std::exp(-x)).epsilon(1e-13));
    CHECK(regularized_gamma_q(0.5, x) == Approx(std::erfc(std::sqrt(x))).epsilon(1e-12));
    CHECK(regularized_gamma_p(3.0, x) + regularized_gamma_q(3.0, x) == Approx(1.0).epsilon(1e-14));
  }
  // Integer a on both sides of x = a + 1, where the implementation switches method.
  for (int k : {2, 5, 20, 100}) {
    for (double f : {0.3, 0.8, 0.99, 1.01, 1.3, 2.0}) {
      const double x = f * (k + 1);
      CHECK(regularized_gamma_q(k, x) == Approx(q_integer(k, x)).epsilon(1e-11));
    }
  }
  CHECK(regularized_gamma_p(2.0, 0.0) == 0.0);
  CHECK(regularized_gamma_q(2.0, 0.0) == 1.0);
  CHECK(regularized_gamma_q(2.0, INFINITY) == 0.0);
  CHECK_THROWS_AS(regularized_gamma_p(0.0, 1.0), demcal::InvariantError);
  CHECK_THROWS_AS(regularized_gamma_p(1.0, -1.0), demcal::InvariantError);
}

TEST_CASE("the chi-square survival function matches its tables", "[chi2]") {
  // Upper 5 % and 1 % points (Abramowitz and Stegun 1964, Table 26.8, and any statistics table).
  CHECK(chi2_survival(3.841458820694124, 1) == Approx(0.05).epsilon(1e-10));
  CHECK(chi2_survival(18.307038053275146, 10) == Approx(0.05).epsilon(1e-10));
  CHECK(chi2_survival(3.84, 1) == Approx(0.05).margin(1e-4));
  CHECK(chi2_survival(18.307, 10) == Approx(0.05).margin(1e-5));
  CHECK(chi2_survival(6.635, 1) == Approx(0.01).margin(1e-5));
  CHECK(chi2_survival(23.209, 10) == Approx(0.01).margin(1e-5));
  CHECK(chi2_survival(124.342, 100) == Approx(0.05).margin(1e-5));
  CHECK(chi2_survival(135.807, 100) == Approx(0.01).margin(1e-5));
  // Two degrees of freedom: e^(-x/2); one: erfc(sqrt(x/2)).
  for (double x : {0.1, 1.0, 5.0, 40.0}) {
    CHECK(chi2_survival(x, 2) == Approx(std::exp(-x / 2)).epsilon(1e-13));
    CHECK(chi2_survival(x, 1) == Approx(std::erfc(std::sqrt(x / 2))).epsilon(1e-12));
  }
  CHECK(chi2_survival(0.0, 3) == 1.0);
  CHECK(chi2_survival(-1.0, 3) == 1.0);
  CHECK_THROWS_AS(chi2_survival(1.0, 0.0), demcal::InvariantError);
}

TEST_CASE("the chi-square upper quantile inverts the survival function", "[chi2]") {
  CHECK(chi2_upper_quantile(0.05, 1) == Approx(3.841458820694124).epsilon(1e-12));
  CHECK(chi2_upper_quantile(0.05, 10) == Approx(18.307038053275146).epsilon(1e-12));
  CHECK(chi2_upper_quantile(0.05, 3) == Approx(7.815).margin(5e-4));
  CHECK(chi2_upper_quantile(0.01, 100) == Approx(135.807).margin(5e-4));
  for (double dof : {1.0, 2.0, 7.0, 50.0, 400.0})
    for (double a : {0.5, 0.05, 1e-6})
      CHECK(chi2_survival(chi2_upper_quantile(a, dof), dof) == Approx(a).epsilon(1e-9));
  CHECK_THROWS_AS(chi2_upper_quantile(0.0, 1), demcal::InvariantError);
  CHECK_THROWS_AS(chi2_upper_quantile(1.0, 1), demcal::InvariantError);
}

TEST_CASE("the two-sided normal p-value", "[normal]") {
  CHECK(normal_two_sided_p(0.0) == 1.0);
  CHECK(normal_two_sided_p(1.959963984540054) == Approx(0.05).epsilon(1e-12));
  CHECK(normal_two_sided_p(-2.5758293035489) == Approx(0.01).epsilon(1e-11));
}

TEST_CASE("Holm's step-down correction of a textbook example", "[holm]") {
  // Sorted: 0.005 x 4 = 0.02, 0.01 x 3 = 0.03, 0.03 x 2 = 0.06, 0.04 x 1 = 0.04 -> max 0.06.
  const std::vector<double> adjusted = holm_adjust({0.01, 0.04, 0.03, 0.005});
  REQUIRE(adjusted.size() == 4);
  CHECK(adjusted[0] == 0.03);
  CHECK(adjusted[1] == 0.06);
  CHECK(adjusted[2] == 0.06);
  CHECK(adjusted[3] == 0.02);
  // Capped at 1, monotone in the raw values, ties kept.
  const std::vector<double> capped = holm_adjust({0.5, 0.2, 0.2, 0.9});
  CHECK(capped[1] == 0.8);
  CHECK(capped[2] == 0.8);
  CHECK(capped[0] == 1.0);
  CHECK(capped[3] == 1.0);
  CHECK(holm_adjust({}).empty());
  CHECK(holm_adjust({0.3}) == std::vector<double>{0.3});
}

TEST_CASE("portable uniform and normal draws", "[random]") {
  // The standard fixes mt19937_64's sequence: its 10000th output from the default seed.
  std::mt19937_64 ref;
  ref.discard(9999);
  CHECK(ref() == 9981545732273789042ULL);
  std::mt19937_64 a(7), b(7);
  double sum = 0.0, sum2 = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double u = uniform01(a);
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    const double z = standard_normal(b);
    sum += z;
    sum2 += z * z;
  }
  // Mean and variance of N(0, 1) within 4 standard errors.
  CHECK(std::abs(sum / n) < 4.0 / std::sqrt(n));
  CHECK(std::abs(sum2 / n - 1.0) < 4.0 * std::sqrt(2.0 / n));
}

TEST_CASE("chi-square deviates", "[random]") {
  // Mean dof and variance 2 dof within 4 standard errors (the sample variance of chi2_3, whose
  // kurtosis is 3 + 12 / 3, has the standard error 6 sqrt(6 / n)); reproducible.
  std::mt19937_64 rng(11), again(11);
  double sum = 0.0, sum2 = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double x = chi2_deviate(rng, 3);
    REQUIRE(x == chi2_deviate(again, 3));
    sum += x;
    sum2 += x * x;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  CHECK(std::abs(mean - 3.0) < 4.0 * std::sqrt(6.0 / n));
  CHECK(std::abs(var - 6.0) < 4.0 * 6.0 * std::sqrt(6.0 / n));
}
