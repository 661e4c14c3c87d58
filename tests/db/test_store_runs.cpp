// The run life cycle: claims, results, failures, interruptions, reuse of identical configurations,
// and the all-or-nothing commit of a result.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <limits>
#include <thread>

#include "db_support.hpp"
#include "demcal/db/store.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

using namespace demcal::db;
using demcal::InvariantError;
using demcal::testing::campaign_spec;
using demcal::testing::RawDb;
using demcal::testing::spec_for;
using demcal::testing::TempDir;

TEST_CASE("a claimed run becomes done together with its responses", "[db][runs]") {
  TempDir dir;
  Store s(dir.file("s.sqlite"));
  const RunSpec spec = spec_for(0.3);
  const RunClaim claim = s.begin_run(spec);
  CHECK(claim.outcome == ClaimOutcome::claimed);
  CHECK(claim.status == RunStatus::running);
  CHECK(claim.attempt == 1);

  auto running = s.run(claim.id);
  REQUIRE(running);
  CHECK(running->status == RunStatus::running);
  CHECK(running->config_hash == spec.config_hash());
  CHECK(running->config == spec.config());
  CHECK(running->parameters == spec.parameters);
  CHECK(running->material == "lactose");
  CHECK(running->experiment_kind == "angle_of_repose");
  CHECK(running->fidelity == "coarse");
  CHECK(running->seed == 1);
  CHECK(running->demcal_version == demcal::version());
  CHECK(running->git_revision == demcal::git_revision());
  CHECK(running->started_at.size() == 24); // 2024-05-01T12:00:00.000Z
  CHECK(running->started_at.back() == 'Z');
  CHECK(running->ended_at.empty());
  CHECK_FALSE(running->wall_time_s);
  CHECK(running->responses.empty());
  CHECK_FALSE(s.find_done_run(spec.config_hash()));

  const nlohmann::json curve = {{0.0, 0.0}, {0.01, 1.5e3}, {0.02, 2.75e3}};
  s.finish_run(claim.id, {Response::scalar("repose_angle", 31.25),
                          Response::curve_of("profile", curve), Response::scalar("mass", 0.1)});
  auto done = s.find_done_run(spec.config_hash());
  REQUIRE(done);
  CHECK(done->id == claim.id);
  CHECK(done->status == RunStatus::done);
  CHECK(done->reason.empty());
  CHECK(done->ended_at >= done->started_at);
  REQUIRE(done->wall_time_s);
  CHECK(*done->wall_time_s >= 0.0);
  REQUIRE(done->responses.size() == 3); // by name
  CHECK(done->responses[0].name == "mass");
  CHECK(done->responses[0].value == 0.1);
  CHECK(done->responses[1].name == "profile");
  CHECK(done->responses[1].curve == curve);
  CHECK(done->responses[2].name == "repose_angle");
  CHECK_FALSE(done->responses[2].is_curve());
  CHECK(done->responses[2].value == 31.25);
}

TEST_CASE("the wall time spans the claim to the result", "[db][runs]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  Store a(path);
  SECTION("measured by the claiming connection") {
    const RunId id = a.begin_run(spec_for(0.3)).id;
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    a.finish_run(id, {});
    const double w = *a.run(id)->wall_time_s;
    CHECK(w >= 0.06);
    CHECK(w < 10.0);
  }
  SECTION("from the stored timestamps when another connection finishes it") {
    const RunId id = a.begin_run(spec_for(0.3)).id;
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    Store b(path);
    b.fail_run(id, "solver diverged");
    const double w = *a.run(id)->wall_time_s;
    CHECK(w >= 0.055); // millisecond timestamps
    CHECK(w < 10.0);
  }
}

TEST_CASE("an identical configuration is served from the store, never recomputed", "[db][runs]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  Store s(path);
  const RunId first = s.begin_run(spec_for(0.3)).id;
  s.finish_run(first, {Response::scalar("repose_angle", 30.0)});

  // The same configuration written differently: keys in another order, an integer as a double.
  RunSpec same;
  same.seed = 1;
  same.fidelity = "coarse";
  same.material = "lactose";
  same.experiment_kind = "angle_of_repose";
  same.experiment = {{"particles", 2000.0},
                     {"material", {{"density", 1540}, {"name", "lactose"}}},
                     {"geometry", {{"drum_radius", 0.05}}}};
  same.parameters = {{"rolling_friction", 0.1}, {"friction", 0.3}};
  REQUIRE(same.config_hash() == spec_for(0.3).config_hash());

  const RunClaim again = s.begin_run(same);
  CHECK(again.outcome == ClaimOutcome::stored);
  CHECK(again.status == RunStatus::done);
  CHECK(again.id == first);
  CHECK(again.attempt == 1);
  RawDb raw(path);
  CHECK(raw.integer("SELECT count(*) FROM runs") == 1);
  CHECK(raw.integer("SELECT count(*) FROM responses") == 1);

  // Another seed is another run.
  const RunClaim other = s.begin_run(spec_for(0.3, 2));
  CHECK(other.outcome == ClaimOutcome::claimed);
  CHECK(other.id != first);
  CHECK(raw.integer("SELECT count(*) FROM runs") == 2);
}

TEST_CASE("rerunning a completed campaign adds no row", "[db][runs]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  Store s(path);
  const CampaignId c1 = s.open_campaign(campaign_spec("repose-lhs"));
  std::vector<RunSpec> design;
  for (double f : {0.2, 0.4, 0.6, 0.8})
    for (std::int64_t seed : {1, 2})
      design.push_back(spec_for(f, seed));

  auto run_campaign = [&](CampaignId c) {
    int computed = 0;
    for (const auto& spec : design) {
      const RunClaim claim = s.begin_run(spec, c);
      if (claim.outcome != ClaimOutcome::claimed) continue;
      ++computed;
      s.finish_run(claim.id, {Response::scalar("repose_angle", 20.0 + 10.0 * spec.seed)});
    }
    return computed;
  };
  CHECK(run_campaign(c1) == 8);
  s.set_campaign_status(c1, CampaignStatus::done);
  RawDb raw(path);
  const auto runs_before = raw.integer("SELECT count(*) FROM runs");
  const auto responses_before = raw.integer("SELECT count(*) FROM responses");

  // Same name and configuration: the same campaign, and nothing to compute.
  CHECK(s.open_campaign(campaign_spec("repose-lhs")) == c1);
  CHECK(run_campaign(c1) == 0);
  CHECK(raw.integer("SELECT count(*) FROM runs") == runs_before);
  CHECK(raw.integer("SELECT count(*) FROM responses") == responses_before);
  CHECK(raw.integer("SELECT count(*) FROM campaigns") == 1);
  CHECK(raw.integer("SELECT count(*) FROM campaign_runs") == 8);
  CHECK(s.run_counts(c1).done == 8);
  CHECK(s.run_counts(c1).total() == 8);
  CHECK(s.campaign(c1)->status == CampaignStatus::done);

  SECTION("another campaign reuses the runs it shares, and lists them as its own") {
    const CampaignId c2 = s.open_campaign(campaign_spec("repose-rerun-half"));
    CHECK(c2 != c1);
    int computed = 0;
    for (std::size_t i = 0; i < 4; ++i) {
      const RunClaim claim = s.begin_run(design[i], c2);
      CHECK(claim.outcome == ClaimOutcome::stored);
      computed += claim.outcome == ClaimOutcome::claimed;
    }
    CHECK(computed == 0);
    CHECK(raw.integer("SELECT count(*) FROM runs") == runs_before);
    const auto mine = s.runs({.campaign = c2});
    REQUIRE(mine.size() == 4);
    for (const auto& r : mine) {
      CHECK(r.campaign == c1); // who computed it
      CHECK(r.campaign_name == "repose-lhs");
    }
    CHECK(s.run_counts(c2).done == 4);
  }

  SECTION("the same name with another configuration is refused") {
    auto changed = campaign_spec("repose-lhs");
    changed.seeds = {1, 2, 3};
    REQUIRE_THROWS_AS(s.open_campaign(changed), demcal::InputError);
    REQUIRE_THROWS_WITH(s.open_campaign(changed),
                        Catch::Contains("repose-lhs") && Catch::Contains(path));
    CHECK(raw.integer("SELECT count(*) FROM campaigns") == 1);
  }
}

TEST_CASE("a failed run records its reason and is served unless retried", "[db][runs]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  Store s(path);
  const RunSpec spec = spec_for(0.9);
  const RunId id = s.begin_run(spec).id;
  s.fail_run(id, "particles left the domain at t = 0.41 s");
  auto r = s.run(id);
  CHECK(r->status == RunStatus::failed);
  CHECK(r->reason == "particles left the domain at t = 0.41 s");
  CHECK_FALSE(r->ended_at.empty());
  CHECK(r->wall_time_s);
  CHECK_FALSE(s.find_done_run(spec.config_hash()));

  const RunClaim served = s.begin_run(spec);
  CHECK(served.outcome == ClaimOutcome::stored);
  CHECK(served.status == RunStatus::failed);
  CHECK(served.id == id);

  const RunClaim retried = s.begin_run(spec, std::nullopt, {.retry_failed = true});
  CHECK(retried.outcome == ClaimOutcome::claimed);
  CHECK(retried.id == id);
  CHECK(retried.attempt == 2);
  r = s.run(id);
  CHECK(r->status == RunStatus::running);
  CHECK(r->reason.empty());
  CHECK(r->ended_at.empty());
  s.finish_run(id, {Response::scalar("repose_angle", 44.0)});
  CHECK(s.run(id)->status == RunStatus::done);
  CHECK(RawDb(path).integer("SELECT count(*) FROM runs") == 1);
}

TEST_CASE("planned runs are pending and claimed in place", "[db][runs]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  Store s(path);
  const CampaignId c = s.open_campaign(campaign_spec("planned"));
  std::vector<RunId> planned;
  for (double f : {0.1, 0.2, 0.3})
    planned.push_back(s.plan_run(spec_for(f), c));
  CHECK(s.run_counts(c).pending == 3);
  CHECK(s.run(planned[0])->attempts == 0);
  CHECK(s.run(planned[0])->started_at.empty());
  // Planning again is a no-op.
  CHECK(s.plan_run(spec_for(0.1), c) == planned[0]);

  const RunClaim claim = s.begin_run(spec_for(0.2), c);
  CHECK(claim.outcome == ClaimOutcome::claimed);
  CHECK(claim.id == planned[1]);
  CHECK(claim.attempt == 1);
  CHECK(s.run_counts(c).pending == 2);
  CHECK(s.run_counts(c).running == 1);
  CHECK(RawDb(path).integer("SELECT count(*) FROM runs") == 3);
}

TEST_CASE("a running row left by a killed process is resumed as the same row", "[db][runs]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const RunSpec spec = spec_for(0.5);

  // The child claims a run and dies by SIGKILL mid-run: no destructor, no rollback, the SQLite
  // connection never closed, the WAL left behind, exactly as when a campaign is killed.
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    try {
      Store s(path);
      const CampaignId c = s.open_campaign(campaign_spec("killed"));
      if (s.begin_run(spec, c).outcome != ClaimOutcome::claimed) ::_exit(4);
    } catch (...) {
      ::_exit(3);
    }
    ::kill(::getpid(), SIGKILL);
    ::_exit(5); // not reached
  }
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  REQUIRE(WIFSIGNALED(status));
  REQUIRE(WTERMSIG(status) == SIGKILL);

  Store s(path);
  const auto c = s.find_campaign("killed");
  REQUIRE(c);
  auto left = s.runs({.campaign = c->id});
  REQUIRE(left.size() == 1);
  const RunId id = left[0].id;
  CHECK(left[0].status == RunStatus::running);

  // Until the resume declares the old process dead, the row looks like work in progress.
  const RunClaim early = s.begin_run(spec, c->id);
  CHECK(early.outcome == ClaimOutcome::busy);
  CHECK(early.id == id);

  CHECK(s.mark_interrupted(c->id, "demcal was killed during the run") == 1);
  auto r = s.run(id);
  CHECK(r->status == RunStatus::interrupted);
  CHECK(r->reason == "demcal was killed during the run");

  const RunClaim resumed = s.begin_run(spec, c->id);
  CHECK(resumed.outcome == ClaimOutcome::claimed);
  CHECK(resumed.id == id);
  CHECK(resumed.attempt == 2);
  s.finish_run(id, {Response::scalar("repose_angle", 35.0)});
  CHECK(s.run(id)->status == RunStatus::done);
  CHECK(s.run(id)->attempts == 2);
  RawDb raw(path);
  CHECK(raw.integer("SELECT count(*) FROM runs") == 1);
  CHECK(raw.integer("SELECT count(*) FROM campaign_runs") == 1);
}

TEST_CASE("mark_interrupted touches only running runs of the given campaign", "[db][runs]") {
  TempDir dir;
  Store s(dir.file("s.sqlite"));
  const CampaignId a = s.open_campaign(campaign_spec("a"));
  const CampaignId b = s.open_campaign(campaign_spec("b"));
  const RunId a_running = s.begin_run(spec_for(0.1), a).id;
  const RunId a_done = s.begin_run(spec_for(0.2), a).id;
  s.finish_run(a_done, {});
  const RunId b_running = s.begin_run(spec_for(0.3), b).id;
  const RunId loose = s.begin_run(spec_for(0.4)).id;

  CHECK(s.mark_interrupted(a, "resume") == 1);
  CHECK(s.run(a_running)->status == RunStatus::interrupted);
  CHECK(s.run(a_done)->status == RunStatus::done);
  CHECK(s.run(b_running)->status == RunStatus::running);
  CHECK(s.run(loose)->status == RunStatus::running);
  CHECK(s.mark_interrupted(a, "resume") == 0);

  CHECK(s.mark_interrupted(std::nullopt, "resume all") == 2);
  CHECK(s.run(b_running)->status == RunStatus::interrupted);
  CHECK(s.run(loose)->reason == "resume all");

  SECTION("a single run") {
    const RunId own = s.begin_run(spec_for(0.5)).id;
    s.mark_interrupted(own, "SIGINT");
    CHECK(s.run(own)->status == RunStatus::interrupted);
    CHECK(s.run(own)->reason == "SIGINT");
    // Only a running run can be interrupted.
    CHECK_THROWS_AS(s.mark_interrupted(own, "again"), InvariantError);
    CHECK_THROWS_AS(s.mark_interrupted(a_done, "late"), InvariantError);
    CHECK(s.run(a_done)->status == RunStatus::done);
    // A process thought dead may still deliver its result: the work is valid.
    s.finish_run(own, {Response::scalar("repose_angle", 28.0)});
    CHECK(s.run(own)->status == RunStatus::done);
  }
}

TEST_CASE("a result is committed entirely or not at all", "[db][runs]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  Store s(path);
  const RunSpec spec = spec_for(0.3);
  const RunId id = s.begin_run(spec).id;
  RawDb raw(path);

  SECTION("a response insert that fails rolls back the done status and earlier responses") {
    // The third insert violates PRIMARY KEY (run_id, name) after two rows were written.
    const std::vector<Response> bad = {Response::scalar("a", 1.0), Response::scalar("b", 2.0),
                                       Response::scalar("a", 3.0)};
    REQUIRE_THROWS_AS(s.finish_run(id, bad), StoreError);
    REQUIRE_THROWS_WITH(s.finish_run(id, bad), Catch::Contains(path));
    CHECK(s.run(id)->status == RunStatus::running);
    CHECK(s.run(id)->ended_at.empty());
    CHECK(s.responses(id).empty());
    CHECK(raw.integer("SELECT count(*) FROM responses") == 0);
    CHECK(raw.integer("SELECT count(*) FROM runs WHERE status = 'done'") == 0);
    CHECK_FALSE(s.find_done_run(spec.config_hash()));

    // The store is usable afterwards and the run can still be finished properly.
    s.finish_run(id, {Response::scalar("a", 1.0), Response::scalar("b", 2.0)});
    CHECK(s.run(id)->status == RunStatus::done);
    CHECK(raw.integer("SELECT count(*) FROM responses") == 2);
  }

  SECTION("invalid responses are refused before anything is written") {
    CHECK_THROWS_AS(
        s.finish_run(id, {Response::scalar("a", 1.0),
                          Response::scalar("b", std::numeric_limits<double>::quiet_NaN())}),
        InvariantError);
    CHECK_THROWS_AS(s.finish_run(id, {Response::curve_of("c", nlohmann::json{{"x", 1}})}),
                    InvariantError);
    CHECK_THROWS_AS(s.finish_run(id, {Response::scalar("", 1.0)}), InvariantError);
    CHECK(s.run(id)->status == RunStatus::running);
    CHECK(raw.integer("SELECT count(*) FROM responses") == 0);
  }

  SECTION("a run is finished once") {
    s.finish_run(id, {Response::scalar("a", 1.0)});
    REQUIRE_THROWS_AS(s.finish_run(id, {Response::scalar("a", 2.0)}), InvariantError);
    REQUIRE_THROWS_AS(s.fail_run(id, "late failure"), InvariantError);
    CHECK(s.run(id)->status == RunStatus::done);
    CHECK(s.responses(id).at(0).value == 1.0);
    CHECK_THROWS_AS(s.finish_run(RunId{999}, {}), InvariantError);
  }

  SECTION("a claim for an unknown campaign writes no run") {
    CHECK_THROWS_AS(s.begin_run(spec_for(0.7), CampaignId{42}), InvariantError);
    CHECK(raw.integer("SELECT count(*) FROM runs") == 1);
  }
}

TEST_CASE("runs() selects by material, status and campaign", "[db][runs]") {
  TempDir dir;
  Store s(dir.file("s.sqlite"));
  const CampaignId c = s.open_campaign(campaign_spec("sel"));
  const RunId l1 = s.begin_run(spec_for(0.1, 1, "lactose"), c).id;
  const RunId l2 = s.begin_run(spec_for(0.2, 1, "lactose")).id;
  const RunId m1 = s.begin_run(spec_for(0.1, 1, "mcc"), c).id;
  s.finish_run(l1, {Response::scalar("repose_angle", 30.0)});
  s.fail_run(m1, "blow-up");

  auto ids = [](const std::vector<RunRecord>& rs) {
    std::vector<RunId> out;
    for (const auto& r : rs)
      out.push_back(r.id);
    return out;
  };
  CHECK(ids(s.runs({})) == std::vector<RunId>{l1, l2, m1});
  CHECK(ids(s.runs({.material = "lactose"})) == std::vector<RunId>{l1, l2});
  CHECK(ids(s.runs({.status = RunStatus::failed})) == std::vector<RunId>{m1});
  CHECK(ids(s.runs({.campaign = c})) == std::vector<RunId>{l1, m1});
  CHECK(ids(s.runs({.material = "lactose", .campaign = c, .status = RunStatus::done})) ==
        std::vector<RunId>{l1});
  CHECK(s.runs({.material = "none"}).empty());
  CHECK(s.runs({}, true)[0].responses.size() == 1);
  CHECK(s.runs({}, false)[0].responses.empty());
}
