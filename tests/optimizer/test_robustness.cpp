// Failure paths: model exceptions across the C/Ipopt callbacks, broken models, invalid options,
// silence on stdout, the quasi-Newton fallback, limits and reports.
#include <catch2/catch.hpp>
#include <cstdio>
#include <iostream>
#include <unistd.h>

#include "demcal/util/error.hpp"
#include "optimizer/models.hpp"

using namespace demcal::optimizer;
using namespace demcal::optimizer::test;
using Catch::Matchers::Contains;

namespace {

const std::vector<std::string> kAll{"cobyla", "bobyqa", "slsqp", "direct", "crs2", "ipopt"};

/// A curved 2-target, 3-factor problem that is in tolerance off-centre, so that all four stages
/// (minimisation, nearest centre, intervals, directions) run.
struct Curved {
  QuadraticResponse a{
      10.0, vec({2.0, 1.0, -0.5}),
      (Eigen::MatrixXd(3, 3) << 0.8, 0.3, 0.0, 0.3, -0.4, 0.2, 0.0, 0.2, 0.6).finished()};
  QuadraticResponse b{
      5.0, vec({0.5, 0.0, -1.0}),
      (Eigen::MatrixXd(3, 3) << -0.2, 0.0, 0.1, 0.0, 0.5, 0.0, 0.1, 0.0, 0.3).finished()};
};

/// Runs fn with file descriptor 1 redirected to a temporary file; returns what was written.
template <class F> std::string capture_stdout(F&& fn) {
  std::cout.flush();
  std::fflush(stdout);
  std::FILE* tmp = std::tmpfile();
  REQUIRE(tmp != nullptr);
  const int saved = dup(STDOUT_FILENO);
  REQUIRE(saved >= 0);
  REQUIRE(dup2(fileno(tmp), STDOUT_FILENO) >= 0);
  try {
    fn();
  } catch (...) {
    std::fflush(stdout);
    dup2(saved, STDOUT_FILENO);
    close(saved);
    std::fclose(tmp);
    throw;
  }
  std::cout.flush();
  std::fflush(stdout);
  dup2(saved, STDOUT_FILENO);
  close(saved);
  std::string out;
  std::rewind(tmp);
  for (int c = std::fgetc(tmp); c != EOF; c = std::fgetc(tmp))
    out.push_back(static_cast<char>(c));
  std::fclose(tmp);
  return out;
}

} // namespace

TEST_CASE("A model exception is rethrown after the solver stops, for every algorithm",
          "[optimizer][robustness][exceptions]") {
  const Curved c;
  for (const std::string& alg : kAll) {
    INFO(alg);
    // Total value() calls of a clean run, to place failures at the start, in the middle (the
    // constrained sub-problems) and at the very first call.
    const FaultyModel probe(c.a);
    const Problem clean({{"a", 11.5, 1.0, &probe}, {"b", 5.6, 1.0, &c.b}});
    REQUIRE(solve(clean, options_for(alg)).status == Status::in_tolerance);
    const std::size_t total = probe.calls(FaultyModel::Where::value);
    REQUIRE(total > 20);
    for (const std::size_t at : {std::size_t{0}, std::size_t{7}, total / 2}) {
      INFO("throw at value() call " << at << " of " << total);
      const FaultyModel bad(c.a, FaultyModel::Where::value, at);
      const Problem p({{"a", 11.5, 1.0, &bad}, {"b", 5.6, 1.0, &c.b}});
      CHECK_THROWS_MATCHES(solve(p, options_for(alg)), ModelFailure,
                           Catch::Matchers::Message("model failure at call " + std::to_string(at)));
      // The solver was stopped: the model was not called again after it threw.
      CHECK(bad.calls(FaultyModel::Where::value) == at + 1);
    }
  }
}

TEST_CASE("Exceptions from gradient() and hessian() cross no callback either",
          "[optimizer][robustness][exceptions]") {
  const Curved c;
  for (const std::string alg : {"slsqp", "ipopt"}) {
    INFO(alg);
    const FaultyModel bad(c.a, FaultyModel::Where::gradient, 3);
    const Problem p({{"a", 11.5, 1.0, &bad}, {"b", 5.6, 1.0, &c.b}});
    CHECK_THROWS_AS(solve(p, options_for(alg)), ModelFailure);
    CHECK(bad.calls(FaultyModel::Where::gradient) == 4);
  }
  const FaultyModel bad(c.a, FaultyModel::Where::hessian, 1);
  const Problem p({{"a", 11.5, 1.0, &bad}, {"b", 5.6, 1.0, &c.b}});
  CHECK_THROWS_AS(solve(p, options_for("ipopt")), ModelFailure);
  CHECK(bad.calls(FaultyModel::Where::hessian) == 2);
  // The next solve is unaffected by the aborted one.
  const Problem good({{"a", 11.5, 1.0, &c.a}, {"b", 5.6, 1.0, &c.b}});
  CHECK(solve(good, options_for("ipopt")).status == Status::in_tolerance);
}

TEST_CASE("A model that returns NaN ends in Status::failed, not in an exception",
          "[optimizer][robustness]") {
  const NanModel m(2);
  const Problem p({{"E", 10.0, 1.0, &m}});
  for (const std::string& alg : kAll) {
    INFO(alg);
    Options o = options_for(alg);
    o.max_evaluations = 500;
    Summary s;
    REQUIRE_NOTHROW(s = solve(p, o));
    CHECK(s.status == Status::failed);
    CHECK_THAT(s.message, Contains("no solver run ended usably"));
    CHECK(s.intervals.empty());
  }
}

TEST_CASE("Ipopt writes nothing to stdout", "[optimizer][robustness][ipopt]") {
  const Curved c;
  const Problem p({{"a", 11.5, 1.0, &c.a}, {"b", 5.6, 1.0, &c.b}});
  Summary s;
  const std::string out = capture_stdout([&] { s = solve(p, options_for("ipopt")); });
  CHECK(s.status == Status::in_tolerance);
  CHECK(out.empty());
  // The capture itself works: something printed inside it is seen.
  CHECK(capture_stdout([] { std::printf("seen\n"); }) == "seen\n");
}

TEST_CASE("Without model Hessians Ipopt falls back to quasi-Newton with the same answer",
          "[optimizer][robustness][ipopt]") {
  const Curved c;
  const NoHessian a(c.a);
  const NoHessian b(c.b);
  const Problem exact({{"a", 11.5, 1.0, &c.a}, {"b", 5.6, 1.0, &c.b}});
  const Problem approx({{"a", 11.5, 1.0, &a}, {"b", 5.6, 1.0, &b}});
  REQUIRE_FALSE(approx.has_hessian());
  const Summary se = solve(exact, options_for("ipopt"));
  // NoHessian::hessian() throws InvariantError, so reaching the end proves it was never called.
  const Summary sa = solve(approx, options_for("ipopt"));
  REQUIRE(sa.status == Status::in_tolerance);
  CHECK((sa.x - se.x).lpNorm<Eigen::Infinity>() < 1e-5);
  for (std::size_t j = 0; j < 3; ++j) {
    CHECK(sa.intervals[j].lower == Approx(se.intervals[j].lower).margin(1e-5));
    CHECK(sa.intervals[j].upper == Approx(se.intervals[j].upper).margin(1e-5));
  }
}

TEST_CASE("Invalid options are InputErrors naming the problem", "[optimizer][robustness]") {
  const QuadraticResponse m = linear(10.0, {2.0, 0.0});
  const Problem p({{"E", 10.0, 1.0, &m}});
  Options o = options_for("newton");
  try {
    solve(p, o);
    FAIL("unknown algorithm accepted");
  } catch (const demcal::InputError& e) {
    const std::string what = e.what();
    CHECK_THAT(what, Contains("'newton'"));
    for (const std::string& name : algorithm_names())
      CHECK_THAT(what, Contains(name));
  }
  CHECK(algorithm_names() == kAll);
  auto rejects = [&](auto edit, const char* text) {
    Options bad;
    edit(bad);
    CHECK_THROWS_WITH(solve(p, bad), Contains(text));
  };
  rejects([](Options& b) { b.tolerance = 0.0; }, "tolerance");
  rejects([](Options& b) { b.tolerance = std::nan(""); }, "tolerance");
  rejects([](Options& b) { b.x_tolerance = -1.0; }, "x_tolerance");
  rejects([](Options& b) { b.f_tolerance = -1.0; }, "f_tolerance");
  rejects([](Options& b) { b.kkt_tolerance = 0.0; }, "kkt_tolerance");
  rejects([](Options& b) { b.constraint_tolerance = 0.0; }, "constraint_tolerance");
  rejects([](Options& b) { b.max_evaluations = 0; }, "max_evaluations");
  rejects([](Options& b) { b.multistart = 0; }, "multistart");
  rejects([](Options& b) { b.x0 = vec({0.0}); }, "x0 must have 2");
  rejects([](Options& b) { b.x0 = vec({0.0, 1.5}); }, "outside the factor box");
  rejects([](Options& b) { b.centre = vec({0.0, 0.0, 0.0}); }, "centre must have 2");
}

TEST_CASE("Defaults, limits and reports", "[optimizer][robustness]") {
  const Options defaults;
  CHECK(defaults.algorithm == "slsqp");
  CHECK(defaults.tolerance == 0.03);
  CHECK(defaults.objective == ObjectiveKind::squared_relative);

  const Curved c;
  const Problem p({{"a", 11.5, 1.0, &c.a}, {"b", 5.6, 1.0, &c.b}});
  Options o;
  o.x0 = vec({0.5, -0.5, 0.5});
  const Summary s = solve(p, o);
  REQUIRE(s.status == Status::in_tolerance);
  CHECK(s.starts[0].start == *o.x0);
  CHECK(s.iterations > 0);
  const std::string brief = s.brief_report();
  CHECK_THAT(brief, Contains("in_tolerance"));
  CHECK_THAT(brief, Contains("slsqp"));
  const std::string full = s.full_report();
  CHECK_THAT(full, Contains("a: measured 11.5"));
  CHECK_THAT(full, Contains("factor intervals"));
  CHECK_THAT(full, Contains("nearest the centre"));

  o.max_evaluations = 2; // far too few for SLSQP on a curved problem
  const Summary limited = solve(p, o);
  CHECK_THAT(limited.message, Contains("max_evaluations"));
  CHECK(limited.status != Status::failed); // a truncated run still yields a usable point
}
