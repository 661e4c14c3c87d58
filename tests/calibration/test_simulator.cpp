// The simulator interface: the registration table and the analytic simulator's closed form,
// noise, failure regions, curves and configuration identity.
#include <catch2/catch.hpp>

#include <cmath>
#include <set>

#include "calibration/support.hpp"
#include "demcal/db/hash.hpp"

using namespace demcal::calibration;
using demcal::InputError;
using demcal::InvariantError;
using demcal::JsonNode;
using json = nlohmann::json;

namespace {

std::unique_ptr<Simulator> make(const json& j) {
  return SimulatorRegistry().make(JsonNode(j, "sim.json"));
}

const AnalyticSimulator& analytic(const std::unique_ptr<Simulator>& s) {
  return dynamic_cast<const AnalyticSimulator&>(*s);
}

/// y = 3 + 2 u_a - 0.5 u_b^2 + 4 u_a u_b with u_a = (a - 1) / 2 and u_b = b.
json small() {
  return json::parse(R"({"kind": "analytic",
    "offsets": {"a": 1}, "scales": {"a": 2},
    "responses": {"y": {"constant": 3, "terms": [
      {"of": ["a"], "coefficient": 2}, {"of": ["b", "b"], "coefficient": -0.5},
      {"of": ["a", "b"], "coefficient": 4}]}}})");
}

std::unique_ptr<Simulator> dummy_make(const JsonNode&) {
  return nullptr;
}

} // namespace

TEST_CASE("The registry builds the analytic simulator and names the kinds it knows",
          "[calibration][simulator]") {
  const SimulatorRegistry registry;
  REQUIRE(registry.names() == std::vector<std::string>{"analytic"});
  REQUIRE(registry.find("analytic") != nullptr);
  CHECK(registry.find("ft4") == nullptr);
  const auto s = make(small());
  CHECK(s->kind() == "analytic");
  CHECK(s->fidelity() == "exact");
  CHECK(s->material() == "synthetic");
  CHECK(s->responses() == std::vector<std::string>{"y"});

  json bad = small();
  bad["kind"] = "ft5";
  REQUIRE_THROWS_AS(make(bad), InputError);
  REQUIRE_THROWS_WITH(make(bad), Catch::Contains("sim.json: /kind") &&
                                     Catch::Contains("unknown simulator kind \"ft5\"") &&
                                     Catch::Contains("registered: analytic"));
  bad.erase("kind");
  REQUIRE_THROWS_WITH(make(bad), Catch::Contains("missing required key \"kind\""));
}

TEST_CASE("A kind registered twice is a programming error", "[calibration][simulator]") {
  static const SimulatorKind extra[] = {{"analytic", "a second analytic", &dummy_make}};
  REQUIRE_THROWS_AS(SimulatorRegistry({builtin_simulator_kinds(), extra}), InvariantError);
  static const SimulatorKind other[] = {{"other", "another kind", &dummy_make}};
  const SimulatorRegistry two({builtin_simulator_kinds(), other});
  CHECK(two.names() == std::vector<std::string>{"analytic", "other"});
  // A factory that returns no simulator is a bug in the factory, not the user's input.
  REQUIRE_THROWS_AS(two.make(JsonNode(json{{"kind", "other"}}, "x.json")), InvariantError);
}

TEST_CASE("The analytic simulator evaluates its closed form", "[calibration][simulator]") {
  const auto s = make(small());
  for (double a : {-1.0, 1.0, 2.5})
    for (double b : {-0.5, 0.0, 0.75}) {
      const Parameters p = {{"a", a}, {"b", b}, {"unused", 7.0}};
      const double ua = (a - 1.0) / 2.0;
      const double expected = 3.0 + 2.0 * ua - 0.5 * b * b + 4.0 * ua * b;
      const SimulationResult r = s->run(p, 1);
      REQUIRE(r.status == SimulationResult::Status::done);
      CHECK(r.reason.empty());
      CHECK(r.scalars.at("y") == Approx(expected).epsilon(1e-14));
      CHECK(analytic(s).exact("y", p) == Approx(expected).epsilon(1e-14));
      CHECK(r.wall_time_s >= 0.0);
    }
}

TEST_CASE("Analytic noise is deterministic per seed and parameters and has the configured spread",
          "[calibration][simulator]") {
  json j = small();
  j["responses"]["y"]["noise_sd"] = 0.5;
  const auto s = make(j);
  const Parameters p = {{"a", 2.0}, {"b", 0.25}};
  const double exact = analytic(s).exact("y", p);
  // The same seed and parameters: the same number, as a run served from the store would be.
  CHECK(s->run(p, 7).scalars.at("y") == s->run(p, 7).scalars.at("y"));
  CHECK(make(j)->run(p, 7).scalars.at("y") == s->run(p, 7).scalars.at("y"));
  CHECK(s->run(p, 7).scalars.at("y") != s->run(p, 8).scalars.at("y"));
  CHECK(s->run(p, 7).scalars.at("y") != s->run({{"a", 2.0}, {"b", 0.2500001}}, 7).scalars.at("y"));
  // Over many seeds the deviations are N(0, 0.5^2): mean within 4 standard errors of 0, standard
  // deviation within 10 %.
  constexpr int n = 4000;
  double sum = 0.0, sum2 = 0.0;
  for (int seed = 0; seed < n; ++seed) {
    const double d = s->run(p, seed).scalars.at("y") - exact;
    sum += d;
    sum2 += d * d;
  }
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  CHECK(std::abs(mean) < 4.0 * 0.5 / std::sqrt(double(n)));
  CHECK(sd == Approx(0.5).epsilon(0.1));
}

TEST_CASE("An analytic run inside a failure region fails with the region's reason",
          "[calibration][simulator]") {
  json j = small();
  j["fail"] = json::parse(R"([{"where": {"a": [2, 3], "b": [0, 1]},
                               "reason": "particles escaped the vessel"}])");
  const auto s = make(j);
  const SimulationResult in = s->run({{"a", 2.5}, {"b", 1.0}}, 1);
  CHECK(in.status == SimulationResult::Status::failed);
  CHECK(in.reason == "particles escaped the vessel");
  CHECK(in.scalars.empty());
  // Outside in one coordinate: done.
  CHECK(s->run({{"a", 2.5}, {"b", 1.01}}, 1).status == SimulationResult::Status::done);
  CHECK(s->run({{"a", 1.99}, {"b", 0.5}}, 1).status == SimulationResult::Status::done);
}

TEST_CASE("Analytic curves scale their response", "[calibration][simulator]") {
  json j = small();
  j["curves"] = json::parse(R"([{"name": "profile", "response": "y", "points": 5}])");
  const auto s = make(j);
  const SimulationResult r = s->run({{"a", 1.0}, {"b", 0.0}}, 1);
  const Curve& c = r.curves.at("profile");
  REQUIRE(c.size() == 5);
  CHECK(c.front() == std::pair<double, double>{0.0, 0.0});
  CHECK(c[2].first == 0.5);
  CHECK(c.back().second == Approx(r.scalars.at("y")));
}

TEST_CASE("The analytic configuration holds what changes a result and nothing else",
          "[calibration][simulator]") {
  const json base = make(small())->configuration();
  CHECK(base.at("kind") == "analytic");
  CHECK(base.at("fidelity") == "exact");
  json slow = small();
  slow["sleep_s"] = 0.01;
  slow["trace_file"] = "/tmp/unused-trace";
  // A delay and a trace do not change a result: the same configuration, so stored runs are
  // shared between a slow test run and a fast one.
  CHECK(make(slow)->configuration() == base);
  json other = small();
  other["responses"]["y"]["constant"] = 3.5;
  CHECK(make(other)->configuration() != base);
  json noisy = small();
  noisy["responses"]["y"]["noise_sd"] = 0.1;
  CHECK(make(noisy)->configuration() != base);
  // Stable across calls and canonical (no NaN), as the configuration hash needs.
  CHECK(demcal::db::canonical_hash(base) ==
        demcal::db::canonical_hash(make(small())->configuration()));
}

TEST_CASE("The analytic simulator names a parameter it needs and does not get",
          "[calibration][simulator]") {
  const auto s = make(small());
  REQUIRE_NOTHROW(s->validate({{"a", 1.0}, {"b", 2.0}}));
  REQUIRE_THROWS_AS(s->validate({{"a", 1.0}, {"c", 2.0}}), InputError);
  REQUIRE_THROWS_WITH(s->validate({{"a", 1.0}, {"c", 2.0}}),
                      Catch::Contains("parameter \"b\"") && Catch::Contains("response \"y\"") &&
                          Catch::Contains("(a, c)"));
  // A scale of a parameter no response uses is still checked: a misspelt name would otherwise
  // silently leave its response unscaled.
  json j = small();
  j["scales"]["aa"] = 2.0;
  REQUIRE_THROWS_WITH(make(j)->validate({{"a", 1.0}, {"b", 2.0}}),
                      Catch::Contains("parameter \"aa\" used by scales"));
}

TEST_CASE("The analytic configuration is validated with file, path and range",
          "[calibration][simulator]") {
  auto rejects = [](json j, const std::string& what) {
    INFO(j.dump());
    REQUIRE_THROWS_AS(make(j), InputError);
    REQUIRE_THROWS_WITH(make(j), Catch::Contains("sim.json: ") && Catch::Contains(what));
  };
  json j = small();
  j["sleeps"] = 1;
  rejects(j, "/sleeps: unknown key");
  j = small();
  j["responses"]["y"]["noise_sd"] = -1;
  rejects(j, "/responses/y/noise_sd: value -1 out of range; allowed: >= 0");
  j = small();
  j["scales"]["a"] = 0;
  rejects(j, "/scales/a: must not be 0");
  j = small();
  j["responses"]["y"]["terms"][0]["of"] = json::array();
  rejects(j, "/responses/y/terms/0/of: expected at least 1 entries");
  j = small();
  j["fail"] = json::parse(R"([{"where": {"a": [3, 2]}, "reason": "x"}])");
  rejects(j, "/fail/0/where/a/1: value 2 out of range; allowed: >= 3");
  j = small();
  j["fail"] = json::parse(R"([{"where": {"a": [1, 2]}, "reason": ""}])");
  rejects(j, "/fail/0/reason: must not be empty");
  j = small();
  j["curves"] = json::parse(R"([{"name": "c", "response": "z"}])");
  rejects(j, "/curves/0/response: \"z\" is not a response");
  j = small();
  j["responses"] = json::object();
  rejects(j, "/responses: expected at least one response");
  j = small();
  j["sleep_s"] = -0.5;
  rejects(j, "/sleep_s: value -0.5 out of range");
}
