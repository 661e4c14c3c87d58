// Bad scenario files are rejected before anything runs, naming the JSON path and the allowed range.
#include <catch2/catch.hpp>

#include "demcal/util/error.hpp"
#include "support.hpp"

using namespace demcal;
using namespace demcal::engine;
using nlohmann::json;

namespace {

json valid() {
  return {
      {"domain", {{"min", {-0.1, -0.1, -0.01}}, {"max", {0.1, 0.1, 0.1}}}},
      {"materials",
       {{{"name", "ball"}, {"shear_modulus", 1e8}, {"poisson_ratio", 0.3}, {"density", 2500}},
        {{"name", "steel"}, {"youngs_modulus", 2e11}, {"poisson_ratio", 0.3}, {"density", 7800}}}},
      {"interactions",
       {{{"materials", {"ball", "steel"}}, {"restitution", 0.5}, {"friction", 0.3}},
        {{"materials", {"ball", "ball"}}, {"restitution", 0.5}, {"friction", 0.3}}}},
      {"particles",
       {{{"id", 1}, {"position", {0, 0, 0.01}}, {"radius", 0.005}, {"material", "ball"}},
        {{"id", 2}, {"position", {0.02, 0, 0.01}}, {"radius", 0.005}, {"material", "ball"}}}},
      {"walls",
       {{{"name", "floor"}, {"type", "plane"}, {"point", {0, 0, 0}}, {"material", "steel"}}}},
      {"time_step", 1e-5},
      {"duration", 0.01}};
}

/// The message of the InputError a scenario raises ("" if it is accepted).
std::string rejection(const json& j) {
  try {
    (void)parse_scenario(j, "bad.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

} // namespace

TEST_CASE("A valid scenario is accepted", "[unit][input]") {
  CHECK(rejection(valid()).empty());
}

TEST_CASE("Bad scenarios name the file and the JSON path and the allowed range", "[unit][input]") {
  json j = valid();
  SECTION("wrong type") {
    j["particles"][0]["radius"] = "big";
    const std::string m = rejection(j);
    CHECK_THAT(m, Catch::Contains("bad.json: /particles/0/radius") &&
                      Catch::Contains("expected a number"));
  }
  SECTION("missing key") {
    j["materials"][0].erase("density");
    CHECK_THAT(rejection(j), Catch::Contains("/materials/0") && Catch::Contains("\"density\""));
  }
  SECTION("negative radius") {
    j["particles"][1]["radius"] = -0.001;
    CHECK_THAT(rejection(j),
               Catch::Contains("/particles/1/radius") && Catch::Contains("allowed: > 0"));
  }
  SECTION("restitution above 1") {
    j["interactions"][0]["restitution"] = 1.2;
    CHECK_THAT(rejection(j),
               Catch::Contains("/interactions/0/restitution") && Catch::Contains("[0, 1]"));
  }
  SECTION("time step above the Rayleigh limit") {
    j["time_step"] = 1e-3;
    CHECK_THAT(rejection(j), Catch::Contains("/time_step") && Catch::Contains("Rayleigh time") &&
                                 Catch::Contains("allowed <= 0.3"));
    j["time_step"] = {{"dt", 1e-3}, {"force", true}};
    CHECK(rejection(j).empty());
  }
  SECTION("unknown key") {
    j["walls"][0]["colour"] = "red";
    CHECK_THAT(rejection(j), Catch::Contains("/walls/0/colour") && Catch::Contains("unknown key"));
  }
  SECTION("unknown material") {
    j["particles"][0]["material"] = "sand";
    CHECK_THAT(rejection(j),
               Catch::Contains("/particles/0/material") && Catch::Contains("unknown material"));
  }
  SECTION("missing interaction") {
    j["interactions"].erase(1);
    CHECK_THAT(rejection(j), Catch::Contains("/interactions") && Catch::Contains("(ball, ball)"));
  }
  SECTION("Poisson ratio out of range") {
    j["materials"][1]["poisson_ratio"] = 0.5;
    CHECK_THAT(rejection(j),
               Catch::Contains("/materials/1/poisson_ratio") && Catch::Contains("(-1, 0.5)"));
  }
  SECTION("particle outside the domain") {
    j["particles"][0]["position"] = {1.0, 0, 0};
    CHECK_THAT(rejection(j),
               Catch::Contains("/particles/0/position") && Catch::Contains("outside the domain"));
  }
  SECTION("over-full generation region") {
    j["generate"] = {
        {{"count", 100000},
         {"material", "ball"},
         {"radius", 0.005},
         {"region", {{"type", "box"}, {"min", {-0.05, -0.05, 0.0}}, {"max", {0.05, 0.05, 0.05}}}}}};
    CHECK_THAT(rejection(j),
               Catch::Contains("/generate/0/count") && Catch::Contains("could place only"));
  }
}

TEST_CASE("Generation is seeded and reproducible", "[unit][input]") {
  json j = valid();
  j["time_step"] = 2e-6;
  j["generate"] = {
      {{"count", 50},
       {"material", "ball"},
       {"radius_min", 0.002},
       {"radius_max", 0.004},
       {"region", {{"type", "box"}, {"min", {-0.05, -0.05, 0.0}}, {"max", {0.05, 0.05, 0.05}}}}}};
  const Scenario a = parse_scenario(j, "a.json"), b = parse_scenario(j, "b.json");
  j["seed"] = 2;
  const Scenario c = parse_scenario(j, "c.json");
  REQUIRE(a.setup.particles.size() == 52);
  CHECK(a.setup.particles.x[40].x == b.setup.particles.x[40].x);
  CHECK(a.setup.particles.x[40].x != c.setup.particles.x[40].x);
  for (std::size_t i = 0; i < a.setup.particles.size(); ++i)
    for (std::size_t k = i + 1; k < a.setup.particles.size(); ++k)
      REQUIRE(norm(a.setup.particles.x[i] - a.setup.particles.x[k]) >=
              a.setup.particles.r[i] + a.setup.particles.r[k]);
}
