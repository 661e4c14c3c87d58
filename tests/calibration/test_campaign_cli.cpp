// `demcal campaigns run` in a child process: the report and its last line, exit statuses, a
// SIGKILL in the middle of a campaign and the resume, a completed rerun, and bad input that
// leaves no row behind.
#include <catch2/catch.hpp>

#include <signal.h>

#include <chrono>
#include <map>
#include <regex>
#include <thread>

#include "calibration/process.hpp"
#include "demcal/db/hash.hpp"
#include "demcal/db/store.hpp"

using demcal::testing::counts;
using demcal::testing::Counts;
using demcal::testing::lines_of;
using demcal::testing::read_text;
using demcal::testing::run_demcal;
using demcal::testing::seed_campaign;
using demcal::testing::TempDir;
using demcal::testing::write_text;
namespace db = demcal::db;
using json = nlohmann::json;

namespace {

std::vector<std::string> run_args(const std::string& cfg, const std::string& store,
                                  const std::string& jobs = "1") {
  return {"campaigns", "run", "--config", cfg, "--db", store, "--jobs", jobs};
}

/// The value X of the last stdout line "verified error: X.XX %".
double last_line_error(const std::string& out) {
  const auto lines = lines_of(out);
  REQUIRE_FALSE(lines.empty());
  std::smatch m;
  const std::regex re(R"(verified error: ([0-9]+\.[0-9]{2}) %)");
  REQUIRE(std::regex_match(lines.back(), m, re));
  return std::stod(m[1].str());
}

/// A small campaign that converges in a few milliseconds.
json quick_campaign() {
  json c = seed_campaign(2.0, 2);
  return c;
}

/// hash -> number of trace lines (simulator invocations).
std::map<std::string, int> trace_counts(const std::string& file) {
  std::map<std::string, int> n;
  for (const std::string& l : lines_of(read_text(file)))
    ++n[l];
  return n;
}

std::string trace_key(const db::RunRecord& r) {
  return db::canonical_hash({{"parameters", r.parameters}, {"seed", r.seed}}).substr(0, 16);
}

} // namespace

TEST_CASE("campaigns run reports the campaign and ends with the verified error",
          "[calibration][cli]") {
  TempDir dir;
  const std::string cfg = dir.file("c.json"), store = dir.file("s.sqlite");
  write_text(cfg, quick_campaign().dump(2));
  const auto p = run_demcal(run_args(cfg, store, "2"));
  INFO(p.out << p.err);
  REQUIRE(p.rc == 0);
  CHECK(last_line_error(p.out) <= 2.0);
  CHECK_THAT(p.out, Catch::Contains("round 0: pb12") && Catch::Contains("status: converged"));
  CHECK_THAT(p.out, Catch::Contains("optimum (round") && Catch::Contains("targets:"));
  // Not a terminal: progress as plain lines on stderr, stdout is the report alone.
  CHECK_THAT(p.err, Catch::Contains("demcal campaigns run: round 0 evaluate: run 12/12"));
  CHECK_THAT(p.out, !Catch::Contains("demcal campaigns run:"));
  // The other campaigns commands read what run wrote.
  const auto shown = run_demcal({"campaigns", "show", "1", "--db", store, "--json"});
  REQUIRE(shown.rc == 0);
  const json j = json::parse(shown.out);
  CHECK(j.at("status") == "done");
  CHECK(j.at("calibrations").back().at("status") == "verified");
}

TEST_CASE("campaigns run exits 1 when the verified error stays above the tolerance",
          "[calibration][cli]") {
  TempDir dir;
  const std::string cfg = dir.file("c.json"), store = dir.file("s.sqlite");
  write_text(cfg, seed_campaign(0.01, 0).dump());
  const auto p = run_demcal(run_args(cfg, store));
  INFO(p.out << p.err);
  CHECK(p.rc == 1);
  CHECK(last_line_error(p.out) > 0.01);
  CHECK_THAT(p.out, Catch::Contains("status: not_converged"));
}

TEST_CASE("campaigns run --json prints one JSON document", "[calibration][cli]") {
  TempDir dir;
  const std::string cfg = dir.file("c.json"), store = dir.file("s.sqlite");
  write_text(cfg, quick_campaign().dump());
  auto args = run_args(cfg, store);
  args.push_back("--json");
  const auto p = run_demcal(args);
  REQUIRE(p.rc == 0);
  const json j = json::parse(p.out); // throws unless stdout is exactly one document
  CHECK(j.at("status") == "converged");
  CHECK(j.at("verified_error").get<double>() <= 0.02);
  CHECK(j.at("within_tolerance") == true);
  CHECK(j.at("rounds").size() >= 1);
  CHECK(j.at("tolerance").get<double>() == Approx(0.02));
}

TEST_CASE("A campaign killed with SIGKILL resumes without losing or repeating a run",
          "[calibration][cli][resume]") {
  TempDir dir;
  const std::string store = dir.file("s.sqlite"), trace = dir.file("trace.txt");
  const std::string cfg = dir.file("slow.json"), reference_cfg = dir.file("fast.json");
  json slow = quick_campaign();
  write_text(reference_cfg, slow.dump());
  slow["simulator"]["sleep_s"] = 0.12;
  slow["simulator"]["trace_file"] = trace;
  write_text(cfg, slow.dump());

  // Kill the first process once some runs are committed and others are in flight.
  const pid_t pid =
      demcal::testing::spawn_demcal(run_args(cfg, store, "2"), dir.file("o1"), dir.file("e1"));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  for (;;) {
    REQUIRE(std::chrono::steady_clock::now() < deadline);
    std::this_thread::sleep_for(std::chrono::milliseconds(15));
    try {
      const db::Store s(store, db::OpenMode::read_only);
      if (s.runs({.status = db::RunStatus::done}, false).size() >= 4) break;
    } catch (const std::exception&) {
      // The child has not created the store yet, or is creating it right now; the deadline
      // above turns a store that never becomes readable into a failure.
    }
  }
  REQUIRE(::kill(pid, SIGKILL) == 0);
  REQUIRE(demcal::testing::wait_status(pid) == 128 + SIGKILL);

  std::map<std::int64_t, db::RunRecord> done_at_kill;
  std::size_t running_at_kill = 0;
  {
    const db::Store s(store, db::OpenMode::read_only);
    for (const auto& r : s.runs({}, false)) {
      if (r.status == db::RunStatus::done) done_at_kill.emplace(r.id.value, r);
      running_at_kill += r.status == db::RunStatus::running;
    }
  }
  // Two workers sleep 0.12 s per run and a claim follows each commit at once, so a kill almost
  // always finds a run in flight; the in-process suite covers the orphaned row for certain.
  if (running_at_kill == 0) WARN("no run was in flight at the kill");
  const std::size_t lines_at_kill = lines_of(read_text(trace)).size();

  // Resume: the same command.
  const auto resumed = run_demcal(run_args(cfg, store, "2"));
  INFO(resumed.out << resumed.err);
  REQUIRE(resumed.rc == 0);
  CHECK_THAT(resumed.out, Catch::Contains(", resumed: "));
  if (running_at_kill > 0)
    CHECK_THAT(resumed.out, Catch::Contains(std::to_string(running_at_kill) +
                                            " interrupted runs re-run in place"));

  // The uninterrupted campaign in its own store.
  const std::string reference = dir.file("reference.sqlite");
  const auto ref = run_demcal(run_args(reference_cfg, reference));
  REQUIRE(ref.rc == 0);
  CHECK(last_line_error(resumed.out) == last_line_error(ref.out));

  const db::Store s(store, db::OpenMode::read_only);
  const db::Store r(reference, db::OpenMode::read_only);
  const auto runs = s.runs({});
  const auto ref_runs = r.runs({});
  // Exactly the planned runs: 12 design runs, 12 for the refinement round, one verification per
  // round; none lost, none duplicated.
  const std::size_t rounds = r.calibrations(r.campaigns().at(0).id).size();
  CHECK(ref_runs.size() == 12 + 12 * (rounds - 1) + rounds);
  REQUIRE(runs.size() == ref_runs.size());
  std::map<std::string, const db::RunRecord*> by_hash;
  for (const auto& x : ref_runs)
    by_hash[x.config_hash] = &x;
  for (const auto& x : runs) {
    INFO("run " << x.id.value);
    CHECK(x.status == db::RunStatus::done);
    REQUIRE(by_hash.count(x.config_hash) == 1);
    const db::RunRecord& y = *by_hash.at(x.config_hash);
    REQUIRE(x.responses.size() == y.responses.size());
    for (std::size_t i = 0; i < x.responses.size(); ++i)
      CHECK(x.responses[i].value == y.responses[i].value); // bit for bit
  }

  // No done run was recomputed: its row is untouched and the simulator saw it once; the resume
  // ran every other run exactly once.
  const auto traced = trace_counts(trace);
  for (const auto& x : runs) {
    const auto it = done_at_kill.find(x.id.value);
    if (it == done_at_kill.end()) {
      CHECK(traced.at(trace_key(x)) >= 1);
      continue;
    }
    CHECK(x.attempts == 1);
    CHECK(x.ended_at == it->second.ended_at);
    CHECK(traced.at(trace_key(x)) == 1);
  }
  CHECK(lines_of(read_text(trace)).size() - lines_at_kill == runs.size() - done_at_kill.size());

  // The calibrations are the reference's.
  const auto cal = s.calibrations(s.campaigns().at(0).id);
  const auto ref_cal = r.calibrations(r.campaigns().at(0).id);
  REQUIRE(cal.size() == ref_cal.size());
  for (std::size_t i = 0; i < cal.size(); ++i) {
    CHECK(cal[i].optimum == ref_cal[i].optimum);
    CHECK(cal[i].error == ref_cal[i].error);
    CHECK(cal[i].status == ref_cal[i].status);
  }
  CHECK(s.campaigns().size() == 1);
}

TEST_CASE("Rerunning a completed campaign from the CLI adds no row and runs nothing",
          "[calibration][cli][resume]") {
  TempDir dir;
  const std::string cfg = dir.file("c.json"), store = dir.file("s.sqlite");
  const std::string trace = dir.file("trace.txt");
  json c = quick_campaign();
  c["simulator"]["trace_file"] = trace;
  write_text(cfg, c.dump());
  const auto first = run_demcal(run_args(cfg, store));
  REQUIRE(first.rc == 0);
  const Counts before = counts(store);
  const std::string traced = read_text(trace);
  const auto again = run_demcal(run_args(cfg, store, "3"));
  REQUIRE(again.rc == 0);
  CHECK(counts(store) == before);
  CHECK(read_text(trace) == traced); // the simulator was not called
  CHECK_THAT(again.out, Catch::Contains("0 computed, " + std::to_string(before.runs) + " reused"));
  CHECK(last_line_error(again.out) == last_line_error(first.out));
}

TEST_CASE("Bad input exits 2 with a clear message and leaves no row", "[calibration][cli][input]") {
  TempDir dir;
  // A store that already holds a completed campaign: bad input must not add to it.
  const std::string store = dir.file("s.sqlite");
  const std::string good = dir.file("good.json");
  write_text(good, quick_campaign().dump());
  REQUIRE(run_demcal(run_args(good, store)).rc == 0);
  const Counts before = counts(store);
  const std::string fresh = dir.file("fresh.sqlite");

  auto refused = [&](const json& cfg, const std::string& what) {
    INFO(what);
    const std::string file = dir.file("bad.json");
    write_text(file, cfg.dump());
    for (const std::string& db : {store, fresh}) {
      const auto p = run_demcal(run_args(file, db));
      CHECK(p.rc == 2);
      CHECK_THAT(p.err, Catch::Contains("bad.json") && Catch::Contains(what));
      CHECK(p.out.empty());
    }
    CHECK(counts(store) == before);
    CHECK_FALSE(std::filesystem::exists(fresh)); // validated before the store was opened
  };
  json j = quick_campaign();
  j["factors"][0]["low"] = 0.7; // above high = 0.6
  refused(j, "/factors/0/high: value 0.6 out of range; allowed: > 0.7");
  j = quick_campaign();
  j["surrogate"] = "quadratic";
  refused(j, "design \"pb12\" cannot support the quadratic surrogate");
  refused(j, "such as bbd or ccd");
  j = quick_campaign();
  j["desing"] = "pb12";
  refused(j, "/desing: unknown key");
  j = quick_campaign();
  j["targets"][0]["response"] = "flow_energy";
  refused(j, "/targets/0/response: \"flow_energy\" is not a response");
  j = quick_campaign();
  j["factors"].erase(6); // rho_s, which the simulator needs
  refused(j, "parameter \"rho_s\"");
}

TEST_CASE("An unusable store exits 2 and is left as it was", "[calibration][cli][input]") {
  TempDir dir;
  const std::string cfg = dir.file("c.json");
  write_text(cfg, quick_campaign().dump());
  SECTION("corrupt") {
    const std::string store = dir.file("corrupt.sqlite");
    const std::string bytes = "this is not a database, just forty-odd bytes of text\n";
    write_text(store, bytes);
    const auto p = run_demcal(run_args(cfg, store));
    CHECK(p.rc == 2);
    CHECK_THAT(p.err, Catch::Contains(store) && Catch::Contains("corrupt or not an SQLite"));
    CHECK(read_text(store) == bytes);
  }
  SECTION("unwritable") {
    for (const std::string& store :
         {std::string("/proc/demcal-test.sqlite"), dir.file("missing-dir/sub/s.sqlite")}) {
      const auto p = run_demcal(run_args(cfg, store));
      CHECK(p.rc == 2);
      CHECK_THAT(p.err, Catch::Contains("cannot open store " + store));
      CHECK_FALSE(std::filesystem::exists(store));
    }
  }
}

TEST_CASE("campaigns run refuses bad arguments with exit 2", "[calibration][cli][input]") {
  TempDir dir;
  const std::string cfg = dir.file("c.json");
  write_text(cfg, quick_campaign().dump());
  const std::string store = dir.file("s.sqlite");
  auto check = [&](const std::vector<std::string>& args, const std::string& what) {
    const auto p = run_demcal(args);
    INFO(p.err);
    CHECK(p.rc == 2);
    CHECK_THAT(p.err, Catch::Contains(what));
    CHECK_FALSE(std::filesystem::exists(store));
  };
  check({"campaigns", "run", "--db", store}, "campaigns run needs --config");
  check({"campaigns", "run", "--config", cfg, "--db", store, "--jobs", "0"},
        "--jobs: 0 out of range");
  check({"campaigns", "run", "--config", cfg, "--db", store, "--job", "2"},
        "unknown or unexpected argument \"--job\"");
  check({"campaigns", "run", "extra", "--config", cfg, "--db", store},
        "unexpected argument \"extra\"");
  check({"campaigns", "run", "--config", dir.file("none.json"), "--db", store},
        "none.json: cannot open file");
  // The read-only actions are unchanged by the new one.
  const auto list = run_demcal({"campaigns", "list", "--db", store});
  CHECK(list.rc == 2);
  CHECK_THAT(list.err, Catch::Contains("does not exist"));
}
