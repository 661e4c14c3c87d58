// The surrogate against the simulations (compare.hpp) on the analytic simulator in a temporary
// store: the roles of the runs, LOO predictions against a refit without the run, R^2 and Q^2
// against the surrogate's diagnostics, validation runs stored and reused, the simulator built
// again from the store, and a store of schema version 1 migrated.
#include <catch2/catch.hpp>

#include <sqlite3.h>

#include <cmath>
#include <map>
#include <set>
#include <stdexcept>

#include "calibration/support.hpp"
#include "demcal/db/store.hpp"
#include "demcal/surrogate/basis.hpp"

using namespace demcal::calibration;
using demcal::InputError;
using demcal::testing::seed_campaign;
using demcal::testing::TempDir;
namespace db = demcal::db;
namespace surrogate = demcal::surrogate;
using json = nlohmann::json;

namespace {

Summary run_campaign(const std::string& path, const json& cfg) {
  const CampaignFile f = parse_campaign(cfg, "cfg.json", SimulatorRegistry());
  const Campaign c = make_campaign(f);
  db::Store store(path);
  return c.run(store);
}

const ResponseComparison& response(const CampaignComparison& c, const std::string& name) {
  for (const ResponseComparison& r : c.responses)
    if (r.response == name) return r;
  throw std::runtime_error("no comparison of " + name);
}

/// The fitted points in fit order.
std::vector<const ParityPoint*> fitted_points(const ResponseComparison& r) {
  std::vector<const ParityPoint*> out(r.fitted, nullptr);
  for (const ParityPoint& p : r.points)
    if (p.fitted()) out.at(*p.fitted_index) = &p;
  return out;
}

Eigen::VectorXd coded(const demcal::doe::FactorSpace& space, const Parameters& p) {
  Eigen::VectorXd natural(static_cast<Eigen::Index>(space.size()));
  for (std::size_t j = 0; j < space.size(); ++j)
    natural(static_cast<Eigen::Index>(j)) = p.at(space[j].name);
  return space.encode(natural);
}

void raw_exec(const std::string& path, const std::string& sql) {
  sqlite3* h = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &h) == SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(h, sql.c_str(), nullptr, nullptr, &err);
  const std::string message = err ? err : "";
  sqlite3_free(err);
  sqlite3_close(h);
  INFO(sql << ": " << message);
  REQUIRE(rc == SQLITE_OK);
}

} // namespace

TEST_CASE("compare gives every run of a campaign its role and the surrogate's statistics",
          "[calibration][compare]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const Summary s = run_campaign(path, seed_campaign(1.0, 3));
  REQUIRE(s.best_round());
  REQUIRE(s.rounds.size() >= 2); // refinement rounds ran: every role occurs
  const db::Store store(path, db::OpenMode::read_only);
  const CampaignComparison c = compare_campaign(store, s.campaign);

  CHECK(c.name == s.name);
  CHECK(c.round == s.best_round()->round);
  CHECK(c.best);
  CHECK(c.rounds.size() == s.rounds.size());
  CHECK(c.tolerance == Approx(0.01));
  REQUIRE(c.responses.size() == 2);
  CHECK(c.responses[0].response == "E_T");
  CHECK(c.responses[1].response == "bulk_density");

  const std::size_t k = s.best_round()->round;
  for (std::size_t i = 0; i < c.responses.size(); ++i) {
    const ResponseComparison& r = c.responses[i];
    INFO(r.response);
    REQUIRE(r.surface);
    const surrogate::Diagnostics& d = r.surface->diagnostics();
    CHECK(r.surrogate == s.rounds[k].surrogates[i]);
    CHECK(r.model == "linear");
    CHECK(r.round == static_cast<int>(k));
    CHECK(r.fitted == s.rounds[k].fitted);
    CHECK(r.fitted == d.runs);
    // R^2 and Q^2 recomputed from the returned points are the surrogate's own.
    CHECK(r.r2 == Approx(d.r2).epsilon(1e-9));
    CHECK(r.q2 == Approx(d.q2).epsilon(1e-9));
    CHECK(r.r2 == Approx(s.rounds[k].r2.at(r.response)).epsilon(1e-9));
    CHECK(fitted_points(r).size() == r.fitted);
    for (const ParityPoint* p : fitted_points(r)) {
      REQUIRE(p != nullptr);
      CHECK(std::isfinite(p->loo));
      // The fit's residual: the stored response minus the surface there.
      CHECK(p->simulated - p->predicted ==
            Approx(d.residuals(static_cast<Eigen::Index>(*p->fitted_index))).margin(1e-9));
    }
    // Every done run appears once, with a finite prediction; unfitted runs have no LOO.
    std::set<std::int64_t> ids;
    for (const ParityPoint& p : r.points) {
      CHECK(ids.insert(p.run.value).second);
      CHECK(std::isfinite(p.predicted));
      if (!p.fitted()) CHECK(std::isnan(p.loo));
    }
    CHECK(ids.size() == store.runs({.campaign = s.campaign, .status = db::RunStatus::done}).size());
  }

  // Roles: the design runs are round 0, the verification runs are the rounds' own, the rest
  // refinement runs of rounds >= 1.
  const ResponseComparison& e = response(c, "E_T");
  std::map<std::string, std::size_t> by_role;
  for (const ParityPoint& p : e.points)
    ++by_role[p.role];
  CHECK(by_role["design"] == 12);
  CHECK(by_role["verification"] == s.rounds.size());
  CHECK(by_role["refinement"] == 12 * (s.rounds.size() - 1));
  CHECK(by_role.count("validation") == 0);
  for (const Round& r : s.rounds)
    for (db::RunId v : r.verification_runs) {
      bool found = false;
      for (const ParityPoint& p : e.points)
        if (p.run == v) {
          found = true;
          CHECK(p.role == "verification");
          CHECK(p.round == r.round);
        }
      CHECK(found);
    }
  for (const ParityPoint& p : e.points) {
    if (p.role == "design") CHECK(p.round == 0);
    if (p.role == "refinement") CHECK(p.round >= 1);
  }
  // Points come by round, then role.
  for (std::size_t i = 1; i < e.points.size(); ++i)
    CHECK(e.points[i - 1].round <= e.points[i].round);
  // The best round's verification run was not fitted to its own surrogate: it is held out.
  CHECK(e.held_out.n >= 1);
  CHECK(std::isfinite(e.held_out.rmse));

  const json j = to_json(c);
  CHECK(j.at("round") == c.round);
  CHECK(j.at("responses").size() == 2);
  CHECK(j.at("responses")[0].at("points").size() == e.points.size());
}

TEST_CASE("LOO predictions equal the prediction of a refit without the run",
          "[calibration][compare]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const Summary s = run_campaign(path, seed_campaign(1.0, 0));
  const db::Store store(path, db::OpenMode::read_only);
  const CampaignComparison c = compare_campaign(store, s.campaign);
  for (const ResponseComparison& r : c.responses) {
    INFO(r.response);
    const auto fitted = fitted_points(r);
    const auto n = static_cast<Eigen::Index>(fitted.size());
    const auto k = static_cast<Eigen::Index>(c.space.size());
    Eigen::MatrixXd x(n, k);
    Eigen::VectorXd y(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      x.row(i) = coded(c.space, fitted[static_cast<std::size_t>(i)]->parameters).transpose();
      y(i) = fitted[static_cast<std::size_t>(i)]->simulated;
    }
    for (const Eigen::Index left_out : {Eigen::Index{2}, Eigen::Index{7}}) {
      Eigen::MatrixXd x1(n - 1, k);
      Eigen::VectorXd y1(n - 1);
      for (Eigen::Index i = 0, m = 0; i < n; ++i)
        if (i != left_out) {
          x1.row(m) = x.row(i);
          y1(m++) = y(i);
        }
      const auto refit = surrogate::ResponseSurface::fit(surrogate::parse_model_kind(r.model),
                                                         c.space, x1, y1, r.response);
      const double expected = refit.predict(x.row(left_out).transpose());
      CHECK(fitted[static_cast<std::size_t>(left_out)]->loo == Approx(expected).epsilon(1e-9));
      // And it is not the in-sample prediction (the run pulls the fit towards itself).
      CHECK(fitted[static_cast<std::size_t>(left_out)]->loo !=
            Approx(fitted[static_cast<std::size_t>(left_out)]->predicted).epsilon(1e-12));
    }
  }
}

TEST_CASE("compare takes a round, and refuses an unknown round or campaign",
          "[calibration][compare]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const Summary s = run_campaign(path, seed_campaign(1.0, 3));
  REQUIRE(s.rounds.size() >= 2);
  const db::Store store(path, db::OpenMode::read_only);
  const CampaignComparison c0 = compare_campaign(store, s.campaign, 0);
  CHECK(c0.round == 0);
  CHECK(c0.responses[0].surrogate == s.rounds[0].surrogates[0]);
  CHECK(c0.responses[0].fitted == 12);
  CHECK(c0.best == (s.best_round()->round == 0));
  REQUIRE_THROWS_AS(compare_campaign(store, s.campaign, 99), InputError);
  REQUIRE_THROWS_WITH(compare_campaign(store, s.campaign, 99), Catch::Contains("no round 99"));
  REQUIRE_THROWS_WITH(compare_campaign(store, db::CampaignId{42}),
                      Catch::Contains("no campaign with id 42"));
}

TEST_CASE("Validation runs are stored as runs of the campaign and reused on a rerun",
          "[calibration][compare][validate]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const Summary s = run_campaign(path, seed_campaign(2.0, 2));
  const SimulatorRegistry registry;
  db::Store store(path);
  const db::CampaignRecord record = *store.campaign(s.campaign);
  REQUIRE_FALSE(record.simulator.is_null()); // the campaign file's simulator object
  const auto sim = rebuild_simulator(record, registry);
  const std::size_t runs_before = store.runs({}, false).size();

  CampaignComparison c = compare_campaign(store, s.campaign);
  ValidationOptions o;
  o.points = 3;
  o.seed = 7;
  const ValidationReport v = validate(*sim, c.space, store, c, o);
  CHECK(v.computed == 3);
  CHECK(v.reused == 0);
  CHECK(v.failures.empty());
  REQUIRE(v.runs.size() == 3);
  CHECK(store.runs({}, false).size() == runs_before + 3);
  const auto roles = store.run_roles(s.campaign);
  CHECK(roles.size() == 3);
  for (db::RunId id : v.runs) {
    CHECK(roles.at(id) == "validation");
    CHECK(store.run(id)->status == db::RunStatus::done);
  }
  for (const ResponseComparison& r : c.responses) {
    INFO(r.response);
    CHECK(r.validation.n == 3);
    CHECK(std::isfinite(r.validation.rmse));
    CHECK(std::isfinite(r.validation.r2));
    std::size_t n = 0;
    for (const ParityPoint& p : r.points)
      if (p.role == "validation") {
        ++n;
        CHECK_FALSE(p.fitted());
        CHECK(std::isnan(p.loo));
        CHECK(std::isfinite(p.predicted));
      }
    CHECK(n == 3);
  }
  // Validation points lie in the box, with their derived quantities.
  for (const Parameters& p : v.points) {
    CHECK(p.at("e") >= 0.2);
    CHECK(p.at("e") <= 0.6);
    CHECK(p.at("mu_pg") == Approx(p.at("chi") * p.at("mu_pp")));
  }

  // A rerun with the same seed computes nothing and adds no row; the scores are the same.
  CampaignComparison again = compare_campaign(store, s.campaign);
  for (const ResponseComparison& r : again.responses)
    for (const ParityPoint& p : r.points)
      CHECK(p.role != "validation"); // stored validation runs are validate()'s to score
  const ValidationReport v2 = validate(*sim, again.space, store, again, o);
  CHECK(v2.computed == 0);
  CHECK(v2.reused == 3);
  CHECK(v2.runs == v.runs);
  CHECK(store.runs({}, false).size() == runs_before + 3);
  CHECK(again.responses[0].validation.rmse == c.responses[0].validation.rmse);

  // More points with the same seed: the first three are the same runs.
  CampaignComparison more = compare_campaign(store, s.campaign);
  o.points = 5;
  const ValidationReport v3 = validate(*sim, more.space, store, more, o);
  CHECK(v3.computed == 2);
  CHECK(v3.reused == 3);
  CHECK(std::vector<db::RunId>(v3.runs.begin(), v3.runs.begin() + 3) == v.runs);

  o.points = 0;
  REQUIRE_THROWS_WITH(validate(*sim, more.space, store, more, o),
                      Catch::Contains("at least 1 point"));
}

TEST_CASE("The simulator is built again from the store, and a different one is refused",
          "[calibration][compare][validate]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  json cfg = seed_campaign(2.0, 0);
  cfg["simulator"]["trace_file"] = dir.file("trace.txt");
  const Summary s = run_campaign(path, cfg);
  db::Store store(path);
  const SimulatorRegistry registry;
  const db::CampaignRecord record = *store.campaign(s.campaign);
  CHECK(record.simulator.at("trace_file") == dir.file("trace.txt"));
  CHECK(record.simulator.at("kind") == "analytic");

  // From the simulator object: the same computation, trace file included.
  const auto sim = rebuild_simulator(record, registry);
  CHECK(sim->configuration() == record.config.at("simulator").at("configuration"));

  // Stored without the object (a campaign of an older demcal, or built in code): from the
  // resolved configuration, which the analytic simulator reads back.
  db::CampaignRecord old = record;
  old.simulator = nullptr;
  const auto from_config = rebuild_simulator(old, registry);
  CHECK(from_config->configuration() == sim->configuration());

  // An object that builds another computation is refused, naming the campaign.
  db::CampaignRecord changed = record;
  changed.simulator["responses"]["E_T"]["constant"] = 121;
  REQUIRE_THROWS_WITH(rebuild_simulator(changed, registry),
                      Catch::Contains("is not the one the campaign ran") &&
                          Catch::Contains(s.name));
  db::CampaignRecord unknown = record;
  unknown.simulator["kind"] = "dem-shear-cell";
  REQUIRE_THROWS_AS(rebuild_simulator(unknown, registry), InputError);

  // validate() refuses a simulator that is not the campaign's.
  CampaignComparison c = compare_campaign(store, s.campaign);
  json other = cfg;
  other["simulator"]["responses"]["E_T"]["noise_sd"] = 0.9;
  const CampaignFile f = parse_campaign(other, "other.json", registry);
  ValidationOptions o;
  o.points = 2;
  REQUIRE_THROWS_WITH(validate(*f.simulator, c.space, store, c, o),
                      Catch::Contains("is not the one"));
}

TEST_CASE("A campaign built in code stores no simulator object and still validates",
          "[calibration][compare][validate]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const SimulatorRegistry registry;
  const CampaignFile f = parse_campaign(seed_campaign(2.0, 0), "cfg.json", registry);
  Options o = f.options;
  o.simulator_source = nullptr;
  const Campaign campaign(*f.simulator, o);
  db::Store store(path);
  const Summary s = campaign.run(store);
  const db::CampaignRecord record = *store.campaign(s.campaign);
  CHECK(record.simulator.is_null());
  const auto sim = rebuild_simulator(record, registry);
  CampaignComparison c = compare_campaign(store, s.campaign);
  ValidationOptions v;
  v.points = 2;
  CHECK(validate(*sim, c.space, store, c, v).computed == 2);
}

TEST_CASE("A store of schema version 1 is migrated and its campaign gets its simulator object",
          "[calibration][compare][db]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const json cfg = seed_campaign(2.0, 0);
  const Summary s = run_campaign(path, cfg);
  // Back to version 1: the columns of migration 2 dropped, its record removed.
  raw_exec(path, "ALTER TABLE campaigns DROP COLUMN simulator; "
                 "ALTER TABLE campaign_runs DROP COLUMN role; "
                 "DELETE FROM schema_migrations WHERE version = 2; PRAGMA user_version = 1;");
  // A command that only reads refuses it; one that writes migrates it.
  REQUIRE_THROWS_AS(db::Store(path, db::OpenMode::read_only), InputError);
  {
    db::Store store(path);
    CHECK(store.schema_version() == 2);
    const db::CampaignRecord record = *store.campaign(s.campaign);
    CHECK(record.simulator.is_null());
    CHECK(record.name == s.name);
    CHECK(store.run_roles(s.campaign).empty());
  }
  // Rerunning the campaign computes nothing and stores its simulator object.
  const Summary again = run_campaign(path, cfg);
  CHECK(again.campaign == s.campaign);
  CHECK(again.computed == 0);
  const db::Store store(path, db::OpenMode::read_only);
  CHECK(store.campaign(s.campaign)->simulator == cfg.at("simulator"));
}
