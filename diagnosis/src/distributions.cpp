#include "demcal/diagnosis/distributions.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::diagnosis {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
// Smallest magnitude the Lentz method lets a denominator take (NR's FPMIN): avoids 0 / 0 while
// staying far from the underflow of the products.
constexpr double kTiny = std::numeric_limits<double>::min() / kEps;
// Both expansions converge in O(sqrt(a)) terms near x = a (NR section 6.2); this bound is reached
// only for a beyond any number of observations the diagnosis sees, and then fails loudly.
constexpr int kMaxTerms = 100000;

// x^a e^-x / Gamma(a), the common prefactor of Eqs. 6.2.5 and 6.2.7, in logarithms.
double prefactor(double a, double x) {
  return std::exp(a * std::log(x) - x - std::lgamma(a));
}

// P(a, x) = x^a e^-x / Gamma(a + 1) * sum_n x^n / ((a + 1) ... (a + n)) (NR Eq. 6.2.5).
double gamma_series(double a, double x) {
  double ap = a, term = 1.0 / a, sum = term;
  for (int n = 0; n < kMaxTerms; ++n) {
    ap += 1.0;
    term *= x / ap;
    sum += term;
    if (std::abs(term) < std::abs(sum) * kEps) return sum * prefactor(a, x);
  }
  throw InvariantError("incomplete gamma series did not converge for a = " + fmt_g(a) +
                       ", x = " + fmt_g(x));
}

// Q(a, x) = x^a e^-x / Gamma(a) * 1 / (x + 1 - a - 1 (1 - a) / (x + 3 - a - 2 (2 - a) / (x + 5 - a
// - ...))), the even part of the continued fraction (NR Eq. 6.2.7), by the modified Lentz method
// (NR section 5.2): h_i = h_{i-1} C_i D_i with a_i = -i (i - a), b_i = x + 2 i + 1 - a.
double gamma_continued_fraction(double a, double x) {
  double b = x + 1.0 - a, c = 1.0 / kTiny, d = 1.0 / b, h = d;
  for (int i = 1; i < kMaxTerms; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < kEps) return prefactor(a, x) * h;
  }
  throw InvariantError("incomplete gamma continued fraction did not converge for a = " + fmt_g(a) +
                       ", x = " + fmt_g(x));
}

void check_arguments(double a, double x) {
  if (!(a > 0.0) || !std::isfinite(a) || !(x >= 0.0))
    throw InvariantError("incomplete gamma needs a > 0 finite and x >= 0 (a = " + fmt_g(a) +
                         ", x = " + fmt_g(x) + ")");
}

} // namespace

double regularized_gamma_p(double a, double x) {
  check_arguments(a, x);
  if (x == 0.0) return 0.0;
  if (std::isinf(x)) return 1.0;
  return x < a + 1.0 ? gamma_series(a, x) : 1.0 - gamma_continued_fraction(a, x);
}

double regularized_gamma_q(double a, double x) {
  check_arguments(a, x);
  if (x == 0.0) return 1.0;
  if (std::isinf(x)) return 0.0;
  return x < a + 1.0 ? 1.0 - gamma_series(a, x) : gamma_continued_fraction(a, x);
}

double chi2_survival(double x, double dof) {
  if (!(dof > 0.0)) throw InvariantError("chi-square needs dof > 0, got " + fmt_g(dof));
  if (!(x > 0.0)) {
    if (std::isnan(x)) throw InvariantError("chi-square survival of NaN");
    return 1.0;
  }
  return regularized_gamma_q(0.5 * dof, 0.5 * x);
}

double chi2_upper_quantile(double alpha, double dof) {
  if (!(alpha > 0.0 && alpha < 1.0))
    throw InvariantError("chi-square quantile needs alpha in (0, 1), got " + fmt_g(alpha));
  double lo = 0.0, hi = std::max(1.0, dof);
  // Bracket: the survival falls below any alpha > 0 eventually (its tail is e^(-x/2) x^(dof/2)).
  while (chi2_survival(hi, dof) > alpha)
    hi *= 2.0;
  for (int i = 0; i < 400 && hi - lo > 1e-14 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (chi2_survival(mid, dof) > alpha ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double normal_two_sided_p(double z) {
  if (std::isnan(z)) throw InvariantError("normal p-value of NaN");
  return std::erfc(std::abs(z) / std::numbers::sqrt2);
}

double chi2_deviate(std::mt19937_64& rng, int dof) {
  if (dof < 1)
    throw InvariantError("a chi-square deviate needs dof >= 1, got " + std::to_string(dof));
  double sum = 0.0;
  for (int k = 0; k < dof; ++k) {
    const double z = standard_normal(rng);
    sum += z * z;
  }
  return sum;
}

double standard_normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - uniform01(rng); // (0, 1]
  const double u2 = uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

} // namespace demcal::diagnosis
