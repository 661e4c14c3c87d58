// The campaign loop end to end on the analytic simulator, through the same code path the FT4
// experiment will take: plan, evaluate into a real store, fit, optimise, verify, refine; resume,
// reuse, failures, worker threads and progress.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <future>
#include <set>
#include <stdexcept>
#include <thread>

#include "calibration/support.hpp"
#include "demcal/db/hash.hpp"
#include "demcal/db/store.hpp"

using namespace demcal::calibration;
using demcal::InputError;
using demcal::JsonNode;
using demcal::testing::counts;
using demcal::testing::Counts;
using demcal::testing::seed_campaign;
using demcal::testing::seed_truth;
using demcal::testing::TempDir;
namespace db = demcal::db;
using json = nlohmann::json;

namespace {

CampaignFile parse(const json& j) {
  return parse_campaign(j, "cfg.json", SimulatorRegistry());
}

Summary run_in(const std::string& path, const json& cfg, int jobs = 1,
               ProgressCallback progress = {}) {
  const CampaignFile f = parse(cfg);
  const Campaign c = make_campaign(f, jobs, std::move(progress));
  db::Store store(path);
  return c.run(store);
}

/// Configuration hash -> responses, of every done run in a store.
std::map<std::string, std::vector<db::Response>> results(const std::string& path) {
  const db::Store s(path, db::OpenMode::read_only);
  std::map<std::string, std::vector<db::Response>> out;
  for (const auto& r : s.runs({.status = db::RunStatus::done}))
    out[r.config_hash] = r.responses;
  return out;
}

bool same_responses(const std::vector<db::Response>& a, const std::vector<db::Response>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].name != b[i].name || a[i].value != b[i].value || a[i].curve != b[i].curve)
      return false;
  return true;
}

/// Two factors, two targets, one exact answer: y1 = 5 + 2 u_a + u_b and
/// y2 = 3 - u_a + 2 u_b + 0.3 u_a^2 with u the coded values (a in [0, 2], b in [10, 20]); the
/// targets are their values at a = 1.3, b = 12.5.
json two_factor_campaign() {
  json sim = json::parse(R"({"kind": "analytic",
    "offsets": {"a": 1, "b": 15}, "scales": {"a": 1, "b": 5},
    "responses": {
      "y1": {"constant": 5, "terms": [{"of": ["a"], "coefficient": 2},
                                      {"of": ["b"], "coefficient": 1}]},
      "y2": {"constant": 3, "terms": [{"of": ["a"], "coefficient": -1},
                                      {"of": ["b"], "coefficient": 2},
                                      {"of": ["a", "a"], "coefficient": 0.3}]}}})");
  const double ua = 0.3, ub = -0.5;
  json c;
  c["simulator"] = sim;
  c["factors"] = json::parse(R"([{"name": "a", "low": 0, "high": 2},
                                 {"name": "b", "low": 10, "high": 20}])");
  c["design"] = "ff";
  c["optimizer"] = {{"algorithm", "slsqp"}, {"multistart", 1}};
  c["targets"] = {{{"response", "y1"}, {"measured", 5 + 2 * ua + ub}},
                  {{"response", "y2"}, {"measured", 3 - ua + 2 * ub + 0.3 * ua * ua}}};
  c["tolerance"] = 0.2;
  c["refine"] = 5;
  return c;
}

/// The store's view of design run `row` of a campaign: what the loop submits for it (the
/// physical parameters by name, the simulator's configuration, the seed).
db::RunSpec plan_spec(const CampaignFile& f, const Campaign& c, Eigen::Index row,
                      std::int64_t seed = 1) {
  const Eigen::VectorXd x = f.options.space.decode(c.plan().row(row).transpose());
  const std::vector<std::string> names = f.options.space.physical_names();
  const std::vector<double> values = f.options.space.physical(x);
  json parameters = json::object();
  for (std::size_t i = 0; i < names.size(); ++i)
    parameters[names[i]] = values[i];
  db::RunSpec run;
  run.parameters = parameters;
  run.experiment = f.simulator->configuration();
  run.experiment_kind = f.simulator->kind();
  run.material = f.simulator->material();
  run.fidelity = f.simulator->fidelity();
  run.seed = seed;
  return run;
}

/// Claims `run` for another campaign ("other") in `store`, as a second process sharing the
/// store would; returns the run's id.
db::RunId claim_in_other_campaign(db::Store& store, const CampaignFile& f, const db::RunSpec& run) {
  const db::CampaignSpec spec{.name = "other",
                              .design = "ff",
                              .factors = f.options.space.to_json(),
                              .fidelity = "exact",
                              .config = {{"purpose", "shares a run"}}};
  return store.begin_run(run, store.open_campaign(spec)).id;
}

/// A simulator that behaves as the analytic one (same configuration, so the same stored runs)
/// but throws from its n-th run, like a simulator whose input files vanish mid-campaign.
class ThrowingSimulator final : public Simulator {
public:
  ThrowingSimulator(const Simulator& inner, int throw_at) : inner_(inner), throw_at_(throw_at) {}
  std::string kind() const override { return inner_.kind(); }
  std::string fidelity() const override { return inner_.fidelity(); }
  std::string material() const override { return inner_.material(); }
  json configuration() const override { return inner_.configuration(); }
  std::vector<std::string> responses() const override { return inner_.responses(); }
  void validate(const Parameters& p) const override { inner_.validate(p); }
  SimulationResult run(const Parameters& p, std::int64_t seed) const override {
    if (++calls_ == throw_at_) throw std::runtime_error("scratch directory vanished");
    return inner_.run(p, seed);
  }

private:
  const Simulator& inner_;
  int throw_at_;
  mutable std::atomic<int> calls_{0};
};

} // namespace

TEST_CASE("The seed workflow calibrates E_T and bulk density within tolerance",
          "[calibration][campaign]") {
  TempDir dir;
  const std::string path = dir.file("store.sqlite");
  const json cfg = seed_campaign(1.0, 3);
  const CampaignFile f = parse(cfg);
  const Campaign c = make_campaign(f);
  Summary s;
  {
    db::Store store(path);
    s = c.run(store);
  }
  INFO(s.report(f.options.targets));
  REQUIRE(s.status == Summary::Status::converged);
  REQUIRE(s.verified_error());
  CHECK(*s.verified_error() <= 0.01);
  CHECK(s.within_tolerance());
  // The linear PB-12 surface over the whole box misses by several percent (the log-scale
  // surface energy and the curvature): refinement is what gets the campaign there.
  REQUIRE(s.rounds.size() >= 2);
  CHECK_FALSE(s.rounds.front().within_tolerance);
  CHECK(*s.rounds.front().verified_error > 0.02);
  const Round& best = *s.best_round();
  CHECK(best.round == s.rounds.back().round);

  // The verified values are the simulator's at the optimum, noise included; without the noise
  // the optimum still meets the targets (noise sd 0.2 % and 0.16 % of the targets).
  const auto& sim = dynamic_cast<const AnalyticSimulator&>(*f.simulator);
  for (const TargetSpec& t : f.options.targets) {
    CHECK(best.verified.at(t.response) ==
          Approx(sim.exact(t.response, best.optimum)).epsilon(0.01));
    CHECK(std::abs(sim.exact(t.response, best.optimum) - t.measured) / t.measured < 0.015);
  }
  // The optimum respects the derived quantities and the factor box.
  CHECK(best.optimum.at("mu_pg") == Approx(best.optimum.at("chi") * best.optimum.at("mu_pp")));
  for (const demcal::doe::Factor& fa : f.options.space.factors()) {
    CHECK(best.optimum.at(fa.name) >= fa.low);
    CHECK(best.optimum.at(fa.name) <= fa.high);
    const auto& iv = best.intervals.at(fa.name);
    CHECK(iv.first <= best.optimum.at(fa.name) + 1e-12);
    CHECK(iv.second >= best.optimum.at(fa.name) - 1e-12);
  }
  // Trust regions: inside the box, shrinking.
  for (std::size_t r = 1; r < s.rounds.size(); ++r) {
    CHECK(s.rounds[r].lower.minCoeff() >= -1.0);
    CHECK(s.rounds[r].upper.maxCoeff() <= 1.0);
    CHECK((s.rounds[r].upper - s.rounds[r].lower).maxCoeff() <= 2.0 * 0.5 + 1e-12);
  }

  // Everything is in the store: 12 design runs, a verification per round, 12 runs per
  // refinement round (no two points coincide here).
  const std::size_t rounds = s.rounds.size();
  CHECK(s.runs == 12 + rounds + 12 * (rounds - 1));
  CHECK(s.computed == s.runs);
  CHECK(s.reused == 0);
  const db::Store store(path, db::OpenMode::read_only);
  const auto campaign = store.find_campaign(c.name());
  REQUIRE(campaign);
  CHECK(campaign->status == db::CampaignStatus::done);
  CHECK(campaign->config == c.config());
  CHECK(campaign->design == "pb12");
  CHECK(campaign->fidelity == "exact");
  CHECK(campaign->seeds == std::vector<std::int64_t>{1});
  CHECK(store.run_counts(campaign->id).done == static_cast<std::int64_t>(s.runs));
  CHECK(store.runs({}, false).size() == s.runs);
  const auto surrogates = store.surrogates(campaign->id);
  CHECK(surrogates.size() == 2 * rounds);
  CHECK(surrogates.front().type == "linear");
  CHECK(surrogates.front().diagnostics.at("response") == "E_T");
  CHECK(surrogates.front().coefficients.at("terms").size() == 8);
  const auto calibrations = store.calibrations(campaign->id);
  REQUIRE(calibrations.size() == rounds);
  CHECK(calibrations.front().status == db::CalibrationStatus::rejected);
  CHECK(calibrations.back().status == db::CalibrationStatus::verified);
  CHECK(calibrations.back().optimiser == "nlopt:slsqp");
  REQUIRE(calibrations.back().error);
  CHECK(*calibrations.back().error == *s.verified_error());
  CHECK(calibrations.back().verification_run == best.verification_runs.front());
  CHECK(calibrations.back().optimum.at("rho_s").get<double>() == best.optimum.at("rho_s"));
  CHECK(calibrations.back().intervals.at("e").size() == 2);
  CHECK(calibrations.back().predicted.at("E_T").get<double>() == best.predicted.at("E_T"));
  CHECK(calibrations.back().verified.at("bulk_density").get<double>() ==
        best.verified.at("bulk_density"));
}

TEST_CASE("A campaign with as many targets as factors finds the one known answer",
          "[calibration][campaign]") {
  TempDir dir;
  const Summary s = run_in(dir.file("s.sqlite"), two_factor_campaign());
  REQUIRE(s.status == Summary::Status::converged);
  const Round& best = *s.best_round();
  // Within 0.2 % on both targets the parameters are pinned to about 1e-2 of their ranges.
  CHECK(best.optimum.at("a") == Approx(1.3).margin(0.02));
  CHECK(best.optimum.at("b") == Approx(12.5).margin(0.1));
  CHECK(*s.verified_error() <= 0.002);
}

TEST_CASE("Rerunning a completed campaign adds no row and gives the same result",
          "[calibration][campaign][resume]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const json cfg = seed_campaign(1.0, 3);
  const Summary first = run_in(path, cfg);
  REQUIRE(first.status == Summary::Status::converged);
  const Counts before = counts(path);
  const Summary again = run_in(path, cfg, 2);
  CHECK(counts(path) == before);
  CHECK(again.resumed);
  CHECK_FALSE(first.resumed);
  CHECK(again.campaign == first.campaign);
  CHECK(again.computed == 0);
  CHECK(again.reused == first.runs);
  CHECK(again.runs == first.runs);
  CHECK(again.interrupted == 0);
  REQUIRE(again.rounds.size() == first.rounds.size());
  CHECK(*again.verified_error() == *first.verified_error());
  CHECK(again.best_round()->optimum == first.best_round()->optimum);
  for (std::size_t r = 0; r < first.rounds.size(); ++r) {
    CHECK(again.rounds[r].surrogates == first.rounds[r].surrogates);
    CHECK(again.rounds[r].calibration == first.rounds[r].calibration);
  }
}

TEST_CASE("Worker threads do not change a result", "[calibration][campaign]") {
  TempDir dir;
  const json cfg = seed_campaign(1.0, 2);
  const Summary one = run_in(dir.file("one.sqlite"), cfg, 1);
  const Summary three = run_in(dir.file("three.sqlite"), cfg, 3);
  CHECK(three.runs == one.runs);
  CHECK(three.best_round()->optimum == one.best_round()->optimum);
  CHECK(*three.verified_error() == *one.verified_error());
  const auto a = results(dir.file("one.sqlite")), b = results(dir.file("three.sqlite"));
  REQUIRE(a.size() == b.size());
  for (const auto& [hash, responses] : a) {
    INFO(hash);
    REQUIRE(b.count(hash) == 1);
    CHECK(same_responses(responses, b.at(hash)));
  }
}

TEST_CASE("Failed runs are recorded with their reason and the campaign continues",
          "[calibration][campaign][failure]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  json cfg = seed_campaign(1.0, 2);
  // A corner of the box where the (analytic) packing blows up: high restitution, friction and
  // density (one PB-12 run, which leaves the other 11 able to support the linear model).
  cfg["simulator"]["fail"] = json::parse(R"([{"where": {"e": [0.55, 0.6], "mu_pp": [0.85, 0.9],
    "rho_s": [1900, 2000]}, "reason": "particles escaped: kinetic energy grew 1e6-fold"}])");
  const CampaignFile f = parse(cfg);
  const Campaign c = make_campaign(f);
  std::size_t in_region = 0;
  for (Eigen::Index r = 0; r < c.plan().rows(); ++r) {
    const Eigen::VectorXd v = f.options.space.decode(c.plan().row(r).transpose());
    in_region += v(0) >= 0.55 && v(1) >= 0.85 && v(6) >= 1900;
  }
  REQUIRE(in_region >= 1); // otherwise this test would test nothing
  Summary s;
  {
    db::Store store(path);
    s = c.run(store);
  }
  INFO(s.report(f.options.targets));
  CHECK(s.status != Summary::Status::failed);
  REQUIRE(s.failures.size() >= in_region);
  CHECK(s.failed == s.failures.size());
  for (const RunOutcome& o : s.failures) {
    CHECK(o.reason == "particles escaped: kinetic energy grew 1e6-fold");
    CHECK(o.parameters.at("e") >= 0.55);
  }
  // Dropped from the first fit, which went on with the rest.
  REQUIRE_FALSE(s.rounds.empty());
  CHECK(s.rounds.front().fitted == 12 - in_region);
  const db::Store store(path, db::OpenMode::read_only);
  const auto failed = store.runs({.status = db::RunStatus::failed});
  CHECK(failed.size() == s.failures.size());
  for (const auto& r : failed) {
    CHECK(r.reason == "particles escaped: kinetic energy grew 1e6-fold");
    CHECK(r.responses.empty());
    CHECK(r.ended_at.size() > 0);
  }
  CHECK(store.find_campaign(c.name())->status == db::CampaignStatus::done);
}

TEST_CASE("Failures that leave too few runs for the surrogate fail the campaign, saying so",
          "[calibration][campaign][failure]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  json cfg = seed_campaign(1.0, 2);
  // Three of the twelve PB-12 runs have e and mu_pp both high; without them e is aliased.
  cfg["simulator"]["fail"] = json::parse(R"([{"where": {"e": [0.55, 0.6], "mu_pp": [0.85, 0.9]},
    "reason": "particles escaped"}])");
  const Summary s = run_in(path, cfg);
  CHECK(s.status == Summary::Status::failed);
  CHECK(s.failures.size() == 3);
  CHECK_THAT(s.message, Catch::Contains("the 9 done runs (3 failed runs dropped) cannot support "
                                        "the surrogate") &&
                            Catch::Contains("aliased: e"));
  CHECK(s.rounds.empty());
  const db::Store store(path, db::OpenMode::read_only);
  CHECK(store.find_campaign(s.name)->status == db::CampaignStatus::failed);
  CHECK(store.surrogates(s.campaign).empty());
}

TEST_CASE("With on_failure stop the first failed run stops the campaign",
          "[calibration][campaign][failure]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  json cfg = seed_campaign(1.0, 2);
  cfg["simulator"]["fail"] = json::parse(R"([{"where": {"e": [0.55, 0.6], "mu_pp": [0.85, 0.9]},
    "reason": "particles escaped"}])");
  cfg["on_failure"] = "stop";
  const Summary s = run_in(path, cfg);
  CHECK(s.status == Summary::Status::failed);
  CHECK_THAT(s.message, Catch::Contains("failed (particles escaped) and on_failure is stop"));
  CHECK(s.rounds.empty());
  CHECK_FALSE(s.verified_error());
  const Counts n = counts(path);
  CHECK(n.surrogates == 0);
  CHECK(n.calibrations == 0);
  {
    const db::Store store(path, db::OpenMode::read_only);
    CHECK(store.find_campaign(s.name)->status == db::CampaignStatus::failed);
    CHECK(store.runs({.status = db::RunStatus::failed}).size() >= 1);
    // Nothing is left running: the runs in flight were committed before the stop.
    CHECK(store.runs({.status = db::RunStatus::running}).empty());
  }
  // A failure is a result: the rerun is served the same failure and stops the same way.
  const Summary again = run_in(path, cfg);
  CHECK(again.status == Summary::Status::failed);
  CHECK(again.computed == 0);
  CHECK(counts(path) == n);
}

TEST_CASE("A simulator exception aborts the campaign and the rerun redoes that run in place",
          "[calibration][campaign][resume]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const json cfg = seed_campaign(1.0, 1);
  const CampaignFile f = parse(cfg);
  const ThrowingSimulator throwing(*f.simulator, 5);
  {
    Options o = f.options;
    o.jobs = 2;
    const Campaign c(throwing, o);
    db::Store store(path);
    REQUIRE_THROWS_WITH(c.run(store), "scratch directory vanished");
  }
  std::set<std::int64_t> done_before;
  std::int64_t aborted = 0;
  {
    const db::Store store(path, db::OpenMode::read_only);
    const auto campaign = store.campaigns().at(0);
    CHECK(campaign.status == db::CampaignStatus::failed);
    const auto interrupted = store.runs({.status = db::RunStatus::interrupted});
    REQUIRE(interrupted.size() == 1);
    aborted = interrupted[0].id.value;
    CHECK_THAT(interrupted[0].reason, Catch::Contains("scratch directory vanished"));
    for (const auto& r : store.runs({.status = db::RunStatus::done}, false))
      done_before.insert(r.id.value);
    // Runs in flight were committed; none is left running, the rest still pending.
    CHECK(done_before.size() >= 4);
    CHECK(store.runs({.status = db::RunStatus::running}).empty());
    CHECK(store.runs({}, false).size() == 12);
  }
  // The reference: the same campaign, never interrupted, in its own store.
  const Summary reference = run_in(dir.file("reference.sqlite"), cfg);
  const Summary resumed = run_in(path, cfg);
  CHECK(resumed.resumed);
  CHECK(resumed.reused == done_before.size());
  CHECK(resumed.runs == reference.runs);
  CHECK(counts(path).runs == counts(dir.file("reference.sqlite")).runs);
  CHECK(*resumed.verified_error() == *reference.verified_error());
  CHECK(resumed.best_round()->optimum == reference.best_round()->optimum);
  const db::Store store(path, db::OpenMode::read_only);
  const auto redone = store.run(db::RunId{aborted});
  CHECK(redone->status == db::RunStatus::done);
  CHECK(redone->attempts == 2);
  for (std::int64_t id : done_before)
    CHECK(store.run(db::RunId{id})->attempts == 1); // served, never recomputed
}

TEST_CASE("A run left running by a killed process is re-run in the same row",
          "[calibration][campaign][resume]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const json cfg = seed_campaign(1.0, 0);
  const CampaignFile f = parse(cfg);
  const Campaign c = make_campaign(f);
  db::RunId orphan;
  {
    // What a SIGKILL leaves: the campaign row and one claimed run of its plan, `running`.
    db::Store store(path);
    db::CampaignSpec spec;
    spec.name = c.name();
    spec.design = "pb12";
    spec.factors = f.options.space.to_json();
    spec.fidelity = f.simulator->fidelity();
    spec.seeds = {1};
    spec.config = c.config();
    const db::CampaignId id = store.open_campaign(spec);
    orphan = store.begin_run(plan_spec(f, c, 3), id).id;
  }
  Summary s;
  {
    db::Store store(path);
    s = c.run(store);
  }
  CHECK(s.resumed);
  CHECK(s.interrupted == 1);
  const db::Store store(path, db::OpenMode::read_only);
  CHECK(store.runs({}, false).size() == 13); // 12 design runs and 1 verification, no duplicate
  CHECK(store.run(orphan)->status == db::RunStatus::done);
  CHECK(store.run(orphan)->attempts == 2);
}

TEST_CASE("Progress comes on the calling thread and counts every run", "[calibration][campaign]") {
  TempDir dir;
  const auto caller = std::this_thread::get_id();
  std::vector<Progress> seen;
  bool other_thread = false;
  const Summary s = run_in(dir.file("s.sqlite"), seed_campaign(1.0, 1), 3, [&](const Progress& p) {
    other_thread = other_thread || std::this_thread::get_id() != caller;
    seen.push_back(p);
  });
  CHECK_FALSE(other_thread);
  REQUIRE(seen.size() > 10);
  CHECK(seen.front().stage == Progress::Stage::plan);
  CHECK(seen.back().stage == Progress::Stage::done);
  // Within the first batch the done count climbs by one per report to the 12 runs.
  std::size_t last = 0;
  for (const Progress& p : seen) {
    if (p.stage != Progress::Stage::evaluate) continue;
    CHECK(p.total == 12);
    CHECK(p.done >= last);
    CHECK(p.done <= last + 1);
    last = p.done;
    if (p.done > 0 && p.done < p.total) CHECK(p.eta_s.has_value());
  }
  CHECK(last == 12);
  bool fitted = false, verified = false;
  for (const Progress& p : seen) {
    fitted = fitted || p.stage == Progress::Stage::fit;
    verified = verified || p.stage == Progress::Stage::verify;
  }
  CHECK(fitted);
  CHECK(verified);
  CHECK(s.runs > 12);
}

namespace {

/// A noisy two-factor campaign at seed 10 without refinement, for the replicate tests.
json replicated_campaign() {
  json cfg = two_factor_campaign();
  cfg["seed"] = 10;
  cfg["simulator"]["responses"]["y1"]["noise_sd"] = 0.001;
  cfg["refine"] = 0;
  cfg["tolerance"] = 5;
  return cfg;
}

/// The seeds of a round's verification runs and the mean of their y1.
std::pair<std::set<std::int64_t>, double> verification_seeds(const db::Store& store,
                                                             const Round& round) {
  double sum = 0.0;
  std::set<std::int64_t> seeds;
  for (db::RunId id : round.verification_runs) {
    const auto r = store.run(id);
    seeds.insert(r->seed);
    for (const auto& resp : r->responses)
      if (resp.name == "y1") sum += resp.value;
  }
  return {seeds, sum / static_cast<double>(round.verification_runs.size())};
}

} // namespace

TEST_CASE("Replicates run every point once per seed and verify on their mean",
          "[calibration][campaign]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  json cfg = replicated_campaign();
  cfg["replicates"] = 3;
  const Summary s = run_in(path, cfg);
  REQUIRE(s.rounds.size() == 1);
  CHECK(s.rounds[0].fitted == 4 * 3);
  CHECK(s.rounds[0].verification_runs.size() == 3);
  const db::Store store(path, db::OpenMode::read_only);
  CHECK(store.campaigns().at(0).seeds == std::vector<std::int64_t>{10, 11, 12});
  const auto [seeds, mean] = verification_seeds(store, s.rounds[0]);
  CHECK(seeds == std::set<std::int64_t>{10, 11, 12});
  CHECK(s.rounds[0].verified.at("y1") == Approx(mean).epsilon(1e-14));
  // Noise makes the replicates differ: pure error exists.
  const auto model = store.surrogates(s.campaign).at(0);
  CHECK(model.diagnostics.contains("lack_of_fit"));
}

TEST_CASE("Verification replicates verify on more seeds than the design runs",
          "[calibration][campaign]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  json cfg = replicated_campaign();
  // Without the key the campaign is the one stored before the option: the same identity.
  const CampaignFile before = parse(cfg);
  const std::string plain = make_campaign(before).config_hash();
  cfg["verify_replicates"] = 4;
  const CampaignFile f = parse(cfg);
  CHECK(make_campaign(f).config_hash() != plain);
  const Summary s = run_in(path, cfg);
  REQUIRE(s.rounds.size() == 1);
  // The design ran once per point; the optimum was simulated at seeds 10 .. 13.
  CHECK(s.rounds[0].fitted == 4);
  REQUIRE(s.rounds[0].verification_runs.size() == 4);
  const db::Store store(path, db::OpenMode::read_only);
  CHECK(store.campaigns().at(0).seeds == std::vector<std::int64_t>{10, 11, 12, 13});
  const auto [seeds, mean] = verification_seeds(store, s.rounds[0]);
  CHECK(seeds == std::set<std::int64_t>{10, 11, 12, 13});
  CHECK(s.rounds[0].verified.at("y1") == Approx(mean).epsilon(1e-14));
  cfg["verify_replicates"] = 0;
  CHECK_THROWS_WITH(parse(cfg), Catch::Contains("/verify_replicates"));
}

TEST_CASE("A campaign name that the store holds for another configuration is refused unwritten",
          "[calibration][campaign]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  json cfg = two_factor_campaign();
  cfg["name"] = "lactose";
  run_in(path, cfg);
  const Counts before = counts(path);
  cfg["tolerance"] = 0.3;
  REQUIRE_THROWS_AS(run_in(path, cfg), InputError);
  REQUIRE_THROWS_WITH(run_in(path, cfg), Catch::Contains("campaign \"lactose\" already exists"));
  CHECK(counts(path) == before);
}

TEST_CASE("A run another live process is computing is waited for, not computed twice",
          "[calibration][campaign][resume]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  json cfg = two_factor_campaign();
  cfg["refine"] = 0;
  cfg["tolerance"] = 5;
  const CampaignFile f = parse(cfg);
  const Campaign c = make_campaign(f);
  // Another campaign, in another connection that stays open while it computes (a live process),
  // has claimed design run 2.
  const db::RunSpec shared = plan_spec(f, c, 1);
  std::promise<db::RunId> claimed;
  std::thread finisher([&] {
    db::Store other(path);
    const db::RunId run = claim_in_other_campaign(other, f, shared);
    claimed.set_value(run);
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    Parameters p;
    for (const auto& [k, v] : shared.parameters.items())
      p[k] = v.get<double>();
    const SimulationResult r = f.simulator->run(p, shared.seed);
    std::vector<db::Response> responses;
    for (const auto& [k, v] : r.scalars)
      responses.push_back(db::Response::scalar(k, v));
    other.finish_run(run, responses);
  });
  const db::RunId id = claimed.get_future().get();
  Summary s;
  {
    db::Store store(path);
    s = c.run(store);
  }
  finisher.join();
  INFO(s.message);
  CHECK(s.status != Summary::Status::failed);
  REQUIRE(s.rounds.size() == 1);
  CHECK(s.rounds[0].fitted == 4); // the waited-for run is in the fit
  CHECK(s.interrupted == 0);      // the other campaign's run is not this campaign's to interrupt
  CHECK(s.reused == 1);
  CHECK(s.computed == s.runs - 1);
  const db::Store store(path, db::OpenMode::read_only);
  CHECK(store.runs({}, false).size() == s.runs);
  CHECK(store.run(id)->attempts == 1);
}

TEST_CASE("A shared run whose process died while the campaign waited for it is computed here",
          "[calibration][campaign][resume]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  json cfg = two_factor_campaign();
  cfg["refine"] = 0;
  cfg["tolerance"] = 5;
  const CampaignFile f = parse(cfg);
  const Campaign c = make_campaign(f);
  // Another campaign claimed design run 2, and its connection closed without a result: what a
  // killed process leaves. The row says `running`; no live connection holds it.
  const db::RunSpec shared = plan_spec(f, c, 1);
  db::RunId id;
  {
    db::Store other(path);
    id = claim_in_other_campaign(other, f, shared);
  }
  Summary s;
  {
    db::Store store(path);
    s = c.run(store);
  }
  INFO(s.message);
  CHECK(s.status != Summary::Status::failed);
  REQUIRE(s.rounds.size() == 1);
  CHECK(s.rounds[0].fitted == 4);
  CHECK(s.interrupted == 0); // not a run of this campaign's own killed process
  CHECK(s.computed == s.runs);
  const db::Store store(path, db::OpenMode::read_only);
  CHECK(store.runs({}, false).size() == s.runs);
  CHECK(store.run(id)->status == db::RunStatus::done);
  CHECK(store.run(id)->attempts == 2); // taken over in the same row
}

namespace {

/// A Box-Behnken campaign with a quadratic surrogate matching y = `measured` over the factors x1,
/// x2, x3 of the analytic simulator `simulator`.
json bbd_campaign(const char* simulator, const char* factors, double measured) {
  json c;
  c["simulator"] = json::parse(simulator);
  c["factors"] = json::parse(factors);
  c["design"] = "bbd";
  c["surrogate"] = "quadratic";
  c["optimizer"] = {{"algorithm", "slsqp"}, {"multistart", 2}};
  c["targets"] = {{{"response", "y"}, {"measured", measured}}};
  return c;
}

} // namespace

TEST_CASE("A quadratic surrogate on a Box-Behnken design calibrates a curved response",
          "[calibration][campaign]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  json c = bbd_campaign(R"({"kind": "analytic",
    "offsets": {"x1": 0.5, "x2": 0.5}, "scales": {"x1": 0.5, "x2": 0.5},
    "responses": {"y": {"constant": 10, "noise_sd": 0.01, "terms": [
      {"of": ["x1"], "coefficient": 3}, {"of": ["x2"], "coefficient": -2},
      {"of": ["x3"], "coefficient": 0.2}, {"of": ["x1", "x1"], "coefficient": 1.5},
      {"of": ["x1", "x2"], "coefficient": 1}, {"of": ["x3", "x3"], "coefficient": -0.01}]}}})",
                        R"([{"name": "x1", "low": 0, "high": 1},
    {"name": "x2", "low": 0, "high": 1}, {"name": "x3", "low": 1, "high": 10, "scale": "log"}])",
                        13.0);
  c["tolerance"] = 0.5;
  c["refine"] = {{"rounds", 2}, {"fit", "all"}};
  const Summary s = run_in(path, c);
  INFO(s.to_json().dump(2));
  REQUIRE(s.status == Summary::Status::converged);
  CHECK(*s.verified_error() <= 0.005);
  const db::Store store(path, db::OpenMode::read_only);
  const auto surrogates = store.surrogates(s.campaign);
  REQUIRE_FALSE(surrogates.empty());
  CHECK(surrogates.front().type == "quadratic");
  CHECK(surrogates.front().coefficients.at("terms").size() == 10);
  // Box-Behnken for 3 factors: 12 runs and BB 1960's 3 centre points, replicates at seeds 1, 2
  // and 3 (the same point at one seed would be one stored run): 15 distinct runs, plus the
  // verification run.
  REQUIRE(s.rounds.size() == 1);
  CHECK(s.rounds.front().planned == 15);
  CHECK(s.rounds.front().fitted == 15);
  CHECK(s.runs == 16);
  const std::vector<db::RunRecord> runs = store.runs({}, false);
  CHECK(runs.size() == s.runs);
  std::set<std::int64_t> centre_seeds;
  for (const db::RunRecord& r : runs)
    if (r.parameters.at("x1").get<double>() == 0.5 && r.parameters.at("x2").get<double>() == 0.5 &&
        std::abs(r.parameters.at("x3").get<double>() - std::sqrt(10.0)) < 1e-9)
      centre_seeds.insert(r.seed);
  CHECK(centre_seeds == std::set<std::int64_t>{1, 2, 3});
  // Three distinct centre runs: no point of the fit has leverage 1, so Q^2 exists.
  CHECK(std::isfinite(surrogates.front().diagnostics.at("q2").get<double>()));
}

TEST_CASE("A run that two rounds share counts once in the summary",
          "[calibration][campaign][resume]") {
  // A cubic response that round 0's quadratic surface cannot verify within the tolerance, so
  // that a refinement round runs; its Box-Behnken design is centred on round 0's optimum, whose
  // verification run it therefore reuses (the P_32 BBD campaign of docs/calibrate.md: 115 runs,
  // which the summary once counted as 116).
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  json c = bbd_campaign(R"({"kind": "analytic",
    "offsets": {"x1": 0.5, "x2": 0.5, "x3": 0.5}, "scales": {"x1": 0.5, "x2": 0.5, "x3": 0.5},
    "responses": {"y": {"constant": 10, "terms": [
      {"of": ["x1"], "coefficient": 3}, {"of": ["x2"], "coefficient": -2},
      {"of": ["x3"], "coefficient": 1}, {"of": ["x1", "x1", "x1"], "coefficient": 4}]}}})",
                        R"([{"name": "x1", "low": 0, "high": 1},
    {"name": "x2", "low": 0, "high": 1}, {"name": "x3", "low": 0, "high": 1}])",
                        13.5);
  c["tolerance"] = 0.01;
  c["refine"] = 2;
  const Summary s = run_in(path, c);
  INFO(s.to_json().dump(2));
  REQUIRE(s.rounds.size() >= 2);
  // 15 distinct runs per Box-Behnken design (its 3 centre points replicated at seeds 1-3) and a
  // verification run per round, less the runs a refinement design shares with what came before
  // (its centre at seed 1 is the verification run of the optimum it is centred on).
  CHECK(s.runs < 16 * s.rounds.size());
  const db::Store store(path, db::OpenMode::read_only);
  CHECK(store.runs({}, false).size() == s.runs);
  CHECK(s.computed == s.runs);
  CHECK(s.reused == 0);
  const Summary again = run_in(path, c);
  CHECK(again.computed == 0);
  CHECK(again.reused == s.runs);
  CHECK(again.runs == s.runs);
}
