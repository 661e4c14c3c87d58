// t and F tail probabilities against values computed with mpmath (30 digits) and closed forms.
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "demcal/surrogate/distributions.hpp"

using namespace demcal::surrogate;

TEST_CASE("regularised incomplete beta", "[stats]") {
  CHECK(regularized_incomplete_beta(2.5, 7.5, 0.3) == Approx(0.678943485866181630).epsilon(1e-12));
  CHECK(regularized_incomplete_beta(50.0, 0.5, 0.9) == Approx(0.001204149832559813).epsilon(1e-10));
  // I_x(1, 1) = x; I_x(a, 1) = x^a.
  CHECK(regularized_incomplete_beta(1.0, 1.0, 0.37) == Approx(0.37).epsilon(1e-14));
  CHECK(regularized_incomplete_beta(3.0, 1.0, 0.6) == Approx(0.216).epsilon(1e-13));
  CHECK(regularized_incomplete_beta(2.0, 3.0, 0.0) == 0.0);
  CHECK(regularized_incomplete_beta(2.0, 3.0, 1.0) == 1.0);
}

TEST_CASE("Student t two-sided p-values", "[stats]") {
  // Critical values t_{0.975}(10) = 2.228138851986, t_{0.975}(3) = 3.182446305284.
  CHECK(student_t_two_sided_p(2.228138851986, 10) == Approx(0.05).epsilon(1e-9));
  CHECK(student_t_two_sided_p(-3.182446305284, 3) == Approx(0.05).epsilon(1e-9));
  CHECK(student_t_two_sided_p(22.0 / 6.0, 3) == Approx(0.0350815147154819354).epsilon(1e-12));
  CHECK(student_t_two_sided_p(0.001, 200) == Approx(0.999203112301138831).epsilon(1e-12));
  CHECK(student_t_two_sided_p(40.0, 5) == Approx(1.84119621717729531e-7).epsilon(1e-9));
  CHECK(student_t_two_sided_p(0.0, 4) == 1.0);
  // df = 1 is the Cauchy distribution: p = 1 - 2 atan(t) / pi.
  CHECK(student_t_two_sided_p(1.7, 1) ==
        Approx(1.0 - 2.0 * std::atan(1.7) / std::numbers::pi).epsilon(1e-13));
}

TEST_CASE("F upper tail", "[stats]") {
  CHECK(f_upper_tail(4.102821015130, 2, 10) == Approx(0.05).epsilon(1e-9));
  CHECK(f_upper_tail(2.0 / 3.0, 1, 3) == Approx(0.474021388495063953).epsilon(1e-12));
  // d1 = 2 has the closed form (1 + 2 f / d2)^(-d2 / 2).
  for (double f : {0.1, 1.0, 3.7, 25.0})
    CHECK(f_upper_tail(f, 2, 7) == Approx(std::pow(1.0 + 2.0 * f / 7.0, -3.5)).epsilon(1e-12));
  // F(1, d) is t(d)^2.
  CHECK(f_upper_tail(2.5 * 2.5, 1, 6) == Approx(student_t_two_sided_p(2.5, 6)).epsilon(1e-13));
  CHECK(f_upper_tail(0.0, 3, 4) == 1.0);
  CHECK(f_upper_tail(INFINITY, 3, 4) == 0.0);
}
