// What is built on the runs: campaigns as records, surrogates, lab datasets and calibrations.
#include <catch2/catch.hpp>

#include <limits>

#include "db_support.hpp"
#include "demcal/db/store.hpp"
#include "demcal/util/error.hpp"

using namespace demcal::db;
using demcal::testing::campaign_spec;
using demcal::testing::RawDb;
using demcal::testing::spec_for;
using demcal::testing::TempDir;
using json = nlohmann::json;

TEST_CASE("status words round-trip", "[db][records]") {
  for (auto s : {RunStatus::pending, RunStatus::running, RunStatus::done, RunStatus::failed,
                 RunStatus::interrupted})
    CHECK(parse_run_status(to_string(s)) == s);
  for (auto s : {CampaignStatus::running, CampaignStatus::done, CampaignStatus::failed})
    CHECK(parse_campaign_status(to_string(s)) == s);
  for (auto s : {CalibrationStatus::optimised, CalibrationStatus::verified,
                 CalibrationStatus::rejected, CalibrationStatus::failed})
    CHECK(parse_calibration_status(to_string(s)) == s);
  CHECK_FALSE(parse_run_status("Done"));
  CHECK_FALSE(parse_campaign_status(""));
  CHECK(run_status_words() == "pending, running, done, failed, interrupted");
}

TEST_CASE("a campaign is stored with its full configuration", "[db][campaigns]") {
  TempDir dir;
  Store s(dir.file("s.sqlite"));
  const CampaignSpec spec = campaign_spec("repose");
  const CampaignId id = s.open_campaign(spec);
  auto c = s.campaign(id);
  REQUIRE(c);
  CHECK(c->name == "repose");
  CHECK(c->design == "lhs");
  CHECK(c->factors == spec.factors);
  CHECK(c->fidelity == "coarse");
  CHECK(c->seeds == std::vector<std::int64_t>{1, 2});
  CHECK(c->config == spec.config);
  CHECK(c->config_hash.size() == 64);
  CHECK(c->status == CampaignStatus::running);
  CHECK(c->created_at == c->updated_at);
  CHECK(s.find_campaign("repose")->id == id);
  CHECK_FALSE(s.find_campaign("other"));
  CHECK_FALSE(s.campaign(CampaignId{id.value + 1}));

  const CampaignId second = s.open_campaign(campaign_spec("shear"));
  const auto all = s.campaigns();
  REQUIRE(all.size() == 2);
  CHECK(all[0].id == id);
  CHECK(all[1].id == second);

  s.set_campaign_status(id, CampaignStatus::failed);
  CHECK(s.campaign(id)->status == CampaignStatus::failed);
  CHECK_THROWS_AS(s.set_campaign_status(CampaignId{99}, CampaignStatus::done),
                  demcal::InvariantError);
  CHECK_THROWS_AS(s.open_campaign(campaign_spec("")), demcal::InputError);
}

TEST_CASE("surrogates are stored per campaign", "[db][surrogates]") {
  TempDir dir;
  Store s(dir.file("s.sqlite"));
  const CampaignId c = s.open_campaign(campaign_spec("repose"));
  const json coefficients = {{"repose_angle", {12.5, 30.25, -4.0}}};
  const SurrogateId q =
      s.add_surrogate({c,
                       "quadratic",
                       coefficients,
                       {{"r2", 0.97}, {"undefined", std::numeric_limits<double>::quiet_NaN()}}});
  const SurrogateId g = s.add_surrogate({c, "gaussian_process", {{"length_scale", 0.3}}, {}});
  auto r = s.surrogate(q);
  REQUIRE(r);
  CHECK(r->campaign == c);
  CHECK(r->type == "quadratic");
  CHECK(r->coefficients == coefficients);
  CHECK(r->diagnostics["r2"] == 0.97);
  // JSON has no NaN: an undefined diagnostic is kept as null instead of failing the calibration.
  CHECK(r->diagnostics["undefined"].is_null());
  const auto all = s.surrogates(c);
  REQUIRE(all.size() == 2);
  CHECK(all[1].id == g);
  CHECK(s.surrogates(CampaignId{c.value + 1}).empty());
  CHECK_THROWS_AS(s.add_surrogate({CampaignId{77}, "quadratic", {}, {}}), demcal::InvariantError);
}

TEST_CASE("a dataset name always means the same data", "[db][datasets]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  Store s(path);
  const DatasetSpec spec{"lactose-aor-2024",
                         "lactose",
                         "lab notebook 12, p. 40",
                         {{"repose_angle", {{"mean", 38.2}, {"sd", 1.1}}}}};
  const DatasetId id = s.put_dataset(spec);
  auto d = s.dataset(id);
  REQUIRE(d);
  CHECK(d->name == "lactose-aor-2024");
  CHECK(d->material == "lactose");
  CHECK(d->source == "lab notebook 12, p. 40");
  CHECK(d->content == spec.content);
  CHECK(s.find_dataset("lactose-aor-2024")->id == id);

  CHECK(s.put_dataset(spec) == id);
  DatasetSpec changed = spec;
  changed.content["repose_angle"]["mean"] = 39.0;
  REQUIRE_THROWS_AS(s.put_dataset(changed), demcal::InputError);
  REQUIRE_THROWS_WITH(s.put_dataset(changed), Catch::Contains("lactose-aor-2024"));
  CHECK(RawDb(path).integer("SELECT count(*) FROM datasets") == 1);
  CHECK(s.datasets().size() == 1);
  CHECK_FALSE(s.find_dataset("missing"));
}

TEST_CASE("a calibration records its optimum, then its verification", "[db][calibrations]") {
  TempDir dir;
  Store s(dir.file("s.sqlite"));
  const CampaignId c = s.open_campaign(campaign_spec("repose"));
  const SurrogateId sur = s.add_surrogate({c, "quadratic", {{"a", 1}}, {}});
  const DatasetId data = s.put_dataset({"aor", "lactose", "lab", {{"repose_angle", 38.2}}});

  CalibrationSpec spec;
  spec.campaign = c;
  spec.surrogate = sur;
  spec.dataset = data;
  spec.optimiser = "ipopt";
  spec.optimum = {{"friction", 0.42}};
  spec.intervals = {{"friction", {0.38, 0.47}}};
  spec.predicted = {{"repose_angle", 38.0}};
  const CalibrationId id = s.add_calibration(spec);
  auto r = s.calibration(id);
  REQUIRE(r);
  CHECK(r->status == CalibrationStatus::optimised);
  CHECK(r->surrogate == sur);
  CHECK(r->dataset == data);
  CHECK(r->optimum == spec.optimum);
  CHECK(r->intervals == spec.intervals);
  CHECK(r->predicted == spec.predicted);
  CHECK(r->verified.is_null());
  CHECK_FALSE(r->verification_run);
  CHECK_FALSE(r->error);

  const RunId verification = s.begin_run(spec_for(0.42)).id;
  s.finish_run(verification, {Response::scalar("repose_angle", 38.5)});
  s.record_verification(id, verification, {{"repose_angle", 38.5}}, 0.0079,
                        CalibrationStatus::verified);
  r = s.calibration(id);
  CHECK(r->status == CalibrationStatus::verified);
  CHECK(r->verified == json{{"repose_angle", 38.5}});
  CHECK(r->verification_run == verification);
  CHECK(r->error == 0.0079);
  CHECK(r->updated_at >= r->created_at);

  CalibrationSpec failed = spec;
  failed.status = CalibrationStatus::failed;
  failed.reason = "optimiser did not converge in 200 iterations";
  const CalibrationId f = s.add_calibration(failed);
  CHECK(s.calibration(f)->reason == failed.reason);
  REQUIRE(s.calibrations(c).size() == 2);
  CHECK(s.calibrations(c)[0].id == id);

  CHECK_THROWS_AS(
      s.record_verification(CalibrationId{99}, verification, {}, 0.1, CalibrationStatus::rejected),
      demcal::InvariantError);
  CHECK_THROWS_AS(s.record_verification(id, verification, {}, 0.1, CalibrationStatus::optimised),
                  demcal::InvariantError);
  failed.reason.clear();
  CHECK_THROWS_AS(s.add_calibration(failed), demcal::InvariantError);
}

TEST_CASE("records have JSON forms, null where a field does not apply", "[db][records]") {
  TempDir dir;
  Store s(dir.file("s.sqlite"));
  const CampaignId c = s.open_campaign(campaign_spec("json"));
  const RunSpec planned_spec = spec_for(0.1);
  json j = *s.run(s.plan_run(planned_spec));
  CHECK(j["status"] == "pending");
  CHECK(j["campaign_id"].is_null());
  CHECK(j["campaign"].is_null());
  CHECK(j["reason"].is_null());
  CHECK(j["started_at"].is_null());
  CHECK(j["ended_at"].is_null());
  CHECK(j["wall_time_s"].is_null());
  CHECK(j["attempts"] == 0);
  CHECK(j["responses"] == json::object());
  CHECK(j["parameters"] == planned_spec.parameters);
  CHECK(j["config"] == planned_spec.config());
  CHECK(j["config_hash"] == planned_spec.config_hash());
  CHECK(j["experiment"] == "angle_of_repose");

  const RunId done = s.begin_run(spec_for(0.2), c).id;
  s.finish_run(done, {Response::scalar("a", 1.5), Response::curve_of("p", json::array({{0, 1}}))});
  j = *s.run(done);
  CHECK(j["campaign_id"] == c.value);
  CHECK(j["campaign"] == "json");
  CHECK(j["status"] == "done");
  CHECK(j["wall_time_s"].is_number());
  CHECK(j["responses"] == json{{"a", 1.5}, {"p", json::array({{0, 1}})}});
  CHECK(responses_json(s.responses(done), false) == json{{"a", 1.5}});

  const json cj = *s.campaign(c);
  CHECK(cj["name"] == "json");
  CHECK(cj["seeds"] == json::array({1, 2}));
  CHECK(cj["status"] == "running");
  const json counts = s.run_counts(c);
  CHECK(counts == json{{"pending", 0},
                       {"running", 0},
                       {"done", 1},
                       {"failed", 0},
                       {"interrupted", 0},
                       {"total", 1}});
  const json cal = *s.calibration(s.add_calibration({.campaign = c, .optimiser = "nlopt"}));
  CHECK(cal["surrogate_id"].is_null());
  CHECK(cal["verified"].is_null());
  CHECK(cal["error"].is_null());
  CHECK(cal["status"] == "optimised");
}
