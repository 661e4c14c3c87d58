// Campaign files: defaults, the resolved configuration and its hash, and rejection of bad input
// with the file, the JSON path and the allowed range, before anything runs.
#include <catch2/catch.hpp>

#include "calibration/support.hpp"
#include "demcal/db/hash.hpp"

using namespace demcal::calibration;
using demcal::InputError;
using demcal::testing::seed_campaign;
using json = nlohmann::json;

namespace {

CampaignFile parse(const json& j) {
  return parse_campaign(j, "cfg.json", SimulatorRegistry());
}

/// Parses and builds the campaign, as the CLI does before opening the store.
void build(const json& j) {
  const CampaignFile f = parse(j);
  make_campaign(f);
}

void rejects(const json& j, const std::string& what) {
  INFO(j.dump());
  REQUIRE_THROWS_AS(build(j), InputError);
  REQUIRE_THROWS_WITH(build(j), Catch::Contains("cfg.json") && Catch::Contains(what));
}

} // namespace

TEST_CASE("A campaign file gives the documented defaults", "[calibration][config]") {
  json j = seed_campaign();
  for (const char* k :
       {"design", "surrogate", "optimizer", "refine", "seed", "on_failure", "tolerance"})
    j.erase(k);
  const CampaignFile f = parse(j);
  const Options& o = f.options;
  CHECK(o.name.empty());
  CHECK(o.space.size() == 7);
  CHECK(o.space.derived().size() == 2);
  CHECK(o.design.name == "pb12");
  CHECK(o.surrogate == demcal::surrogate::ModelKind::linear);
  CHECK(o.algorithm == "cobyla");
  CHECK(o.multistart == 4);
  CHECK(o.tolerance == Approx(0.03));
  CHECK_FALSE(o.aim.has_value());
  CHECK(o.refine.rounds == 3);
  CHECK(o.refine.fit == RefineFit::local);
  CHECK(o.seed == 1);
  CHECK(o.replicates == 1);
  CHECK(o.on_failure == OnFailure::continue_campaign);
  REQUIRE(o.targets.size() == 2);
  CHECK(o.targets[0].response == "E_T");
  CHECK(o.targets[1].weight == 1.0);

  const Campaign c = make_campaign(f);
  CHECK(c.initial_runs() == 12);
  CHECK(c.plan().rows() == 12);
  CHECK(c.plan().cols() == 7);
  CHECK(c.name() == "campaign-" + c.config_hash().substr(0, 12));
  CHECK(c.config_hash() == demcal::db::canonical_hash(c.config()));
  // The resolved configuration spells out the defaults (a quarter of the tolerance as the aim).
  CHECK(c.config().at("optimizer").at("aim") == Approx(0.0075));
  CHECK(c.config().at("refine").at("design").at("name") == "pb12");
  CHECK(c.config().at("simulator").at("kind") == "analytic");
}

TEST_CASE("The campaign's identity follows its configuration, not how it is run",
          "[calibration][config]") {
  const CampaignFile f = parse(seed_campaign());
  const Campaign one = make_campaign(f, 1);
  const Campaign four = make_campaign(f, 4, [](const Progress&) {});
  CHECK(one.config_hash() == four.config_hash());
  json other = seed_campaign();
  other["targets"][0]["measured"] = 150.0;
  CHECK(make_campaign(parse(other)).config_hash() != one.config_hash());
  json slow = seed_campaign();
  slow["simulator"]["sleep_s"] = 0.1; // changes no result
  CHECK(make_campaign(parse(slow)).config_hash() == one.config_hash());
  // The data's provenance is stored with the calibrations, outside the identity.
  json sourced = seed_campaign();
  sourced["data"] = {{"name", "lab 2024"},
                     {"source", "lab notebook 7"},
                     {"content", {{"provenance", {"E_T: lab"}}}}};
  const CampaignFile sf = parse(sourced);
  REQUIRE(sf.options.dataset.has_value());
  CHECK(sf.options.dataset->name == "lab 2024");
  CHECK(sf.options.dataset->source == "lab notebook 7");
  CHECK(sf.options.dataset->content.at("provenance")[0] == "E_T: lab");
  CHECK(make_campaign(sf).config_hash() == one.config_hash());
  json named = seed_campaign();
  named["name"] = "lactose-ft4";
  CHECK(make_campaign(parse(named)).name() == "lactose-ft4");
}

TEST_CASE("Campaign files accept the object forms", "[calibration][config]") {
  json j = seed_campaign();
  j["design"] = {{"name", "ccd"}, {"ccd", "face"}, {"center_points", 2}};
  j["surrogate"] = "quadratic";
  j["optimizer"] = {
      {"algorithm", "slsqp"}, {"objective", "absolute"}, {"multistart", 2}, {"aim", 0.5}};
  j["refine"] = {{"rounds", 2}, {"design", "bbd"}, {"scale", 0.3}, {"shrink", 0.7}, {"fit", "all"}};
  j["replicates"] = 2;
  j["on_failure"] = "stop";
  const CampaignFile f = parse(j);
  CHECK(f.options.design.ccd == demcal::doe::CcdType::face);
  CHECK(f.options.design.center_points == std::size_t{2});
  CHECK(f.options.objective == demcal::optimizer::ObjectiveKind::absolute_relative);
  CHECK(*f.options.aim == Approx(0.005));
  CHECK(f.options.refine.design->name == "bbd");
  CHECK(f.options.refine.fit == RefineFit::all);
  CHECK(f.options.on_failure == OnFailure::stop);
  const Campaign c = make_campaign(f);
  // 2^7 factorial + 14 face-centred star points + 2 centre points, twice (two seeds).
  CHECK(c.initial_runs() == 2 * (128 + 14 + 2));
}

TEST_CASE("Bad campaign files are refused with file, JSON path and allowed range",
          "[calibration][config]") {
  json j = seed_campaign();
  j["factors"][1]["high"] = 0.2; // inverted: low 0.3
  rejects(j, "/factors/1/high: value 0.2 out of range; allowed: > 0.3");
  j = seed_campaign();
  j["tolerence"] = 3;
  rejects(j, "/tolerence: unknown key");
  j = seed_campaign();
  j["tolerance"] = 0;
  rejects(j, "/tolerance: value 0 out of range; allowed: (0, 100]");
  j = seed_campaign();
  j["targets"][0]["response"] = "E_TT";
  rejects(j, "/targets/0/response: \"E_TT\" is not a response of the analytic simulator");
  j = seed_campaign();
  j["targets"][1]["response"] = "E_T";
  rejects(j, "/targets/1/response: \"E_T\" is a target twice");
  j = seed_campaign();
  j["targets"][0]["measured"] = 0;
  rejects(j, "/targets/0/measured: must not be 0");
  j = seed_campaign();
  j["targets"][0]["weight"] = -1;
  rejects(j, "/targets/0/weight: value -1 out of range; allowed: > 0");
  j = seed_campaign();
  j["targets"] = json::array();
  rejects(j, "/targets: expected at least 1 entries");
  j = seed_campaign();
  j["design"] = "pb13";
  rejects(j, "/design: unknown design \"pb13\"");
  j = seed_campaign();
  j["design"] = {{"name", "pb12"}, {"ccd", "face"}};
  rejects(j, "/design/ccd: applies only to the ccd design");
  j = seed_campaign();
  j["optimizer"] = "newton";
  rejects(j, "/optimizer: \"newton\" is not one of: cobyla, bobyqa, slsqp, direct, crs2, ipopt");
  j = seed_campaign();
  j["optimizer"] = {{"aim", 5}}; // above the 1 % tolerance
  rejects(j, "/optimizer/aim: value 5 out of range; allowed: (0, 1]");
  j = seed_campaign();
  j["refine"] = 2.5;
  rejects(j, "/refine: expected an integer number of rounds");
  j = seed_campaign();
  j["refine"] = {{"rounds", 99}};
  rejects(j, "/refine/rounds: value 99 out of range; allowed: [0, 50]");
  j = seed_campaign();
  j["on_failure"] = "retry";
  rejects(j, "/on_failure: \"retry\" is not one of: continue, stop, replace");
  j = seed_campaign();
  j["seed"] = -1;
  rejects(j, "/seed: value -1 out of range");
  j = seed_campaign();
  j["simulator"]["responses"]["E_T"]["noise"] = 1;
  rejects(j, "/simulator/responses/E_T/noise: unknown key");
  j = seed_campaign();
  j.erase("simulator");
  rejects(j, "missing required key \"simulator\"");
  j = seed_campaign();
  j["data"] = {{"name", ""}};
  rejects(j, "/data/name: must not be empty");
  j = seed_campaign();
  j["data"] = {{"name", "lab"}, {"content", 3}};
  rejects(j, "/data/content: must be an object");
  j = seed_campaign();
  j["data"] = {{"name", "lab"}, {"lab", "x"}};
  rejects(j, "/data/lab: unknown key \"lab\"");
}

TEST_CASE("A design that cannot support the surrogate is refused naming one that can",
          "[calibration][config]") {
  json j = seed_campaign();
  j["surrogate"] = "quadratic";
  rejects(j, "design \"pb12\" cannot support the quadratic surrogate");
  rejects(j, "such as bbd or ccd");
  j = seed_campaign();
  j["surrogate"] = "interaction";
  rejects(j, "such as ff or ccd");
  // The refinement design is checked too, before the first run.
  j = seed_campaign();
  j["design"] = "bbd";
  j["surrogate"] = "quadratic";
  j["refine"] = {{"rounds", 1}, {"design", "pb12"}};
  rejects(j, "refinement design \"pb12\" cannot support the quadratic surrogate");
  // Without refinement rounds the refinement design never runs, so it is not held against.
  j["refine"] = {{"rounds", 0}, {"design", "pb12"}};
  REQUIRE_NOTHROW(build(j));
}

TEST_CASE("Designs the factors do not allow are refused before anything runs",
          "[calibration][config]") {
  // A rotatable CCD's star points push the ratio chi beyond its bound of 1.
  json j = seed_campaign();
  j["design"] = "ccd";
  j["surrogate"] = "quadratic";
  REQUIRE_THROWS_AS(build(j), InputError);
  // Box-Behnken does not exist for one factor.
  j = seed_campaign();
  j["factors"] = json::parse(R"([{"name": "mu_pp", "low": 0.3, "high": 0.9}])");
  j.erase("derived");
  j["design"] = "bbd";
  rejects(j, "design \"bbd\"");
}

TEST_CASE("A planned point the simulator rejects is refused before anything runs",
          "[calibration][config]") {
  // The simulator reads rho_s, which this campaign's factors do not provide.
  json j = seed_campaign();
  j["factors"].erase(6);
  rejects(j, "design run 1");
  rejects(j, "parameter \"rho_s\"");
}

TEST_CASE("A campaign file that is not there or not JSON is an InputError naming it",
          "[calibration][config]") {
  demcal::testing::TempDir dir;
  REQUIRE_THROWS_WITH(read_campaign_file(dir.file("nope.json"), SimulatorRegistry()),
                      Catch::Contains("nope.json: cannot open file"));
  demcal::testing::write_text(dir.file("bad.json"), "{\"simulator\": ");
  REQUIRE_THROWS_WITH(read_campaign_file(dir.file("bad.json"), SimulatorRegistry()),
                      Catch::Contains("bad.json: invalid JSON"));
  demcal::testing::write_text(dir.file("ok.json"), seed_campaign().dump());
  CHECK(read_campaign_file(dir.file("ok.json"), SimulatorRegistry()).file == dir.file("ok.json"));
}
