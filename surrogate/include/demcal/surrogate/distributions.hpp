#pragma once
// Tail probabilities of Student's t and Fisher's F, for coefficient t-tests and the lack-of-fit
// F-test. Both reduce to the regularised incomplete beta function I_x(a, b) (Abramowitz and Stegun
// 26.5.27 and 26.6.2), evaluated by its continued fraction (A&S 26.5.8) with the modified Lentz
// algorithm; accurate to about 1e-14 relative in the range statistics use.
namespace demcal::surrogate {

/// I_x(a, b) for a, b > 0 and 0 <= x <= 1.
double regularized_incomplete_beta(double a, double b, double x);
/// P(|T| >= |t|) for T ~ Student t with df > 0 degrees of freedom: I_{df/(df+t^2)}(df/2, 1/2).
double student_t_two_sided_p(double t, double df);
/// P(F >= f) for F ~ F(d1, d2): I_{d2/(d2 + d1 f)}(d2/2, d1/2); 1 for f <= 0, 0 for f = +inf.
double f_upper_tail(double f, double d1, double d2);

} // namespace demcal::surrogate
