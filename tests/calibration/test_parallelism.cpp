// The runner's choice between runs in parallel and threads within a run (parallelism.hpp), and
// the local executor behind the Executor interface (executor.hpp): a campaign given an explicit
// executor stores what the default one does.
#include <catch2/catch.hpp>

#include <set>

#include "calibration/support.hpp"

using namespace demcal;
using calibration::choose_parallelism;
using calibration::RunShape;

TEST_CASE("Cores fill with whole runs first", "[calibration][parallelism]") {
  // The analytic simulator cannot thread a run: one thread each, as many runs as cores.
  auto c = choose_parallelism(8, {12, false, 0});
  CHECK(c.jobs == 8);
  CHECK(c.threads_per_run == 1);
  CHECK_THAT(c.describe(), Catch::StartsWith("8 runs at a time x 1 thread each on 8 cores"));
  // Fewer runs than cores: never more jobs than runs.
  c = choose_parallelism(16, {3, false, 0});
  CHECK(c.jobs == 3);
  CHECK(c.threads_per_run == 1);
}

TEST_CASE("Cores beyond the batch go into each run when the run is big enough",
          "[calibration][parallelism]") {
  // 12 runs of 60000 spheres on 64 cores: 12 runs, 5 threads each (64 / 12).
  auto c = choose_parallelism(64, {12, true, 60000});
  CHECK(c.jobs == 12);
  CHECK(c.threads_per_run == 5);
  // A micro FT4 run (500 spheres) is below two threads' worth: the cores stay idle instead.
  c = choose_parallelism(64, {12, true, 500});
  CHECK(c.jobs == 12);
  CHECK(c.threads_per_run == 1);
  CHECK_THAT(c.reason, Catch::Contains("too few to share between threads"));
  // One run of 4400 spheres on 16 cores: 4 threads (1024 spheres a thread).
  c = choose_parallelism(16, {1, true, 4400});
  CHECK(c.jobs == 1);
  CHECK(c.threads_per_run == 4);
}

TEST_CASE("The jobs flag and a simulator's thread count override their half of the choice",
          "[calibration][parallelism]") {
  auto c = choose_parallelism(16, {12, true, 60000}, 2);
  CHECK(c.jobs == 2);
  CHECK(c.threads_per_run == 8);
  CHECK_THAT(c.reason, Catch::Contains("--jobs 2 given"));
  c = choose_parallelism(16, {12, true, 60000}, std::nullopt, 4);
  CHECK(c.jobs == 4);
  CHECK(c.threads_per_run == 4);
  c = choose_parallelism(2, {12, false, 0}, 6, std::nullopt);
  CHECK(c.jobs == 6); // oversubscribing is the user's call
  CHECK(c.threads_per_run == 1);
  CHECK_THROWS_AS(choose_parallelism(2, {12, false, 0}, 0), InputError);
  CHECK(calibration::usable_cores() >= 1);
}

TEST_CASE("A campaign on an explicit local executor stores what the default one does",
          "[calibration][executor]") {
  testing::TempDir dir;
  const calibration::CampaignFile file = calibration::parse_campaign(
      testing::seed_campaign(2.0, 1), "seed.json", calibration::SimulatorRegistry());
  const std::string a = dir.file("a.sqlite"), b = dir.file("b.sqlite");
  {
    db::Store store(a);
    calibration::make_campaign(file, 1).run(store);
  }
  calibration::LocalExecutor executor(*file.simulator, 3);
  CHECK(executor.slots() == 3);
  CHECK(executor.name() == "local");
  calibration::CampaignFile with = calibration::parse_campaign(
      testing::seed_campaign(2.0, 1), "seed.json", calibration::SimulatorRegistry());
  calibration::LocalExecutor other(*with.simulator, 3);
  with.options.executor = &other;
  {
    db::Store store(b);
    const calibration::Summary s = calibration::make_campaign(with).run(store);
    CHECK(s.computed == s.runs);
  }
  const db::Store sa(a, db::OpenMode::read_only), sb(b, db::OpenMode::read_only);
  const auto ra = sa.runs({}), rb = sb.runs({});
  REQUIRE(ra.size() == rb.size());
  for (std::size_t i = 0; i < ra.size(); ++i) {
    CHECK(ra[i].config_hash == rb[i].config_hash);
    REQUIRE(ra[i].responses.size() == rb[i].responses.size());
    for (std::size_t k = 0; k < ra[i].responses.size(); ++k)
      CHECK(ra[i].responses[k].value == rb[i].responses[k].value);
  }
}

TEST_CASE("The local executor returns every run and what a run threw", "[calibration][executor]") {
  const calibration::CampaignFile file = calibration::parse_campaign(
      testing::seed_campaign(2.0, 1), "seed.json", calibration::SimulatorRegistry());
  calibration::LocalExecutor executor(*file.simulator, 2);
  const calibration::Parameters truth = testing::seed_truth();
  for (std::size_t t = 0; t < 5; ++t)
    executor.submit({t, truth, static_cast<std::int64_t>(t)});
  calibration::Parameters missing = truth;
  missing.erase("rho_s");
  executor.submit({5, missing, 1}); // the analytic simulator throws InputError for this
  std::set<std::size_t> seen;
  int errors = 0;
  for (int i = 0; i < 6; ++i) {
    const calibration::RunCompletion c = executor.wait();
    seen.insert(c.task);
    if (c.error) {
      ++errors;
      CHECK(c.task == 5);
      CHECK_THROWS_AS(std::rethrow_exception(c.error), InputError);
    } else {
      CHECK(c.result.status == calibration::SimulationResult::Status::done);
    }
  }
  CHECK(seen.size() == 6);
  CHECK(errors == 1);
  CHECK_FALSE(executor.try_wait().has_value());
}

TEST_CASE("run_tasks returns each run of its own simulator in the order of the tasks",
          "[calibration][executor]") {
  // Two analytic simulators that differ in their noise: the same point and seed give different
  // values, so a run computed on the wrong simulator shows.
  const calibration::SimulatorRegistry registry;
  const nlohmann::json a_source = testing::seed_simulator(0.3, 1.0);
  const nlohmann::json b_source = testing::seed_simulator(3.0, 10.0);
  const auto a = registry.make(JsonNode(a_source, "a"));
  const auto b = registry.make(JsonNode(b_source, "b"));
  const calibration::SimulatorSource sa{a.get(), a_source}, sb{b.get(), b_source};
  const calibration::Parameters truth = testing::seed_truth();
  std::vector<calibration::RunTask> tasks;
  for (std::size_t t = 0; t < 7; ++t)
    tasks.push_back({100 - t, truth, static_cast<std::int64_t>(t + 1), t % 2 ? &sb : &sa});
  calibration::LocalExecutor executor(2); // no simulator of its own
  std::vector<std::size_t> finished;
  const auto done = calibration::run_tasks(
      executor, tasks, [&](const calibration::RunCompletion& c) { finished.push_back(c.task); });
  REQUIRE(done.size() == tasks.size());
  CHECK(finished.size() == tasks.size());
  for (std::size_t t = 0; t < tasks.size(); ++t) {
    INFO("task " << t);
    CHECK(done[t].task == tasks[t].task);
    REQUIRE_FALSE(done[t].error);
    const calibration::SimulationResult direct =
        tasks[t].simulator->simulator->run(truth, tasks[t].seed);
    CHECK(done[t].result.scalars == direct.scalars); // bit for bit
  }
  CHECK(done[0].result.scalars.at("E_T") != done[1].result.scalars.at("E_T"));
}
