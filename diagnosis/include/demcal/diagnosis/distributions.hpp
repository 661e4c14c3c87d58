#pragma once
// The distributions behind the diagnosis's tests (docs/diagnosis.md, "Tests of significance"), and
// the portable random numbers of its samplers.
//
// The regularized incomplete gamma functions follow Numerical Recipes (Press et al. 2007, section
// 6.2): P(a, x) by its series for x < a + 1 (Eq. 6.2.5), Q(a, x) = 1 - P(a, x) by its continued
// fraction, evaluated with the modified Lentz method, otherwise (Eq. 6.2.7); each is computed
// directly where it converges fast, so neither is 1 minus a rounded number near 1.
#include <cstdint>
#include <random>

namespace demcal::diagnosis {

/// P(a, x) = gamma(a, x) / Gamma(a), the lower regularized incomplete gamma function; a > 0,
/// x >= 0 (x = +inf allowed).
double regularized_gamma_p(double a, double x);
/// Q(a, x) = 1 - P(a, x), the upper regularized incomplete gamma function.
double regularized_gamma_q(double a, double x);

/// Survival function of the chi-square distribution with `dof` > 0 degrees of freedom:
/// Pr(X >= x) = Q(dof / 2, x / 2).
double chi2_survival(double x, double dof);
/// The x with chi2_survival(x, dof) = alpha, alpha in (0, 1), found by bisection on
/// chi2_survival (the survival function is strictly decreasing), to a relative 1e-14.
double chi2_upper_quantile(double alpha, double dof);

/// A chi-square deviate with `dof` degrees of freedom, a positive integer: the sum of dof squared
/// standard_normal draws (portable, like standard_normal).
double chi2_deviate(std::mt19937_64& rng, int dof);

/// Two-sided p-value of a standard normal statistic: Pr(|Z| >= |z|) = erfc(|z| / sqrt(2)).
double normal_two_sided_p(double z);

/// Uniform on [0, 1) from the top 53 bits of one engine output. std::mt19937_64's sequence is
/// fixed by the standard, std::uniform_real_distribution is not, so this mapping makes a seed give
/// the same numbers with every standard library.
inline double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

/// A standard normal deviate by the Box-Muller transform (Box and Muller 1958) of two uniform01
/// draws; the first uniform is mapped to (0, 1] so its logarithm is finite. Uses one of the pair:
/// samplers stay simple to reseed and reorder.
double standard_normal(std::mt19937_64& rng);

} // namespace demcal::diagnosis
