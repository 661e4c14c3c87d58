// Faults a long campaign meets, with the demcal executable in child processes as a user runs it
// (docs/reliability.md): Ctrl-C, two processes on one store (the same campaign and two campaigns
// sharing runs), a process killed and restarted while another computes runs it shares, a full
// disk (a file size limit, which any user can set), a read-only store, and runs that fail
// numerically in the middle of a campaign. After each: the store passes PRAGMA integrity_check,
// no run is lost or duplicated, and the campaign ends as it would have without the fault.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "calibration/process.hpp"
#include "demcal/db/store.hpp"

using demcal::testing::counts;
using demcal::testing::Counts;
using demcal::testing::lines_of;
using demcal::testing::read_text;
using demcal::testing::run_demcal;
using demcal::testing::seed_campaign;
using demcal::testing::spawn_demcal;
using demcal::testing::spawn_program;
using demcal::testing::TempDir;
using demcal::testing::wait_status;
using demcal::testing::write_text;
namespace db = demcal::db;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

std::vector<std::string> run_args(const std::string& cfg, const std::string& store,
                                  const std::string& jobs = "2") {
  return {"campaigns", "run", "--config", cfg, "--db", store, "--jobs", jobs};
}

/// A campaign of the analytic simulator whose runs take `sleep_s` each; trace_file counts the
/// simulator's invocations (neither is part of the campaign's identity).
json slow_campaign(double sleep_s, const std::string& trace, const std::string& name = "") {
  json c = seed_campaign(2.0, 1);
  c["simulator"]["sleep_s"] = sleep_s;
  if (!trace.empty()) c["simulator"]["trace_file"] = trace;
  if (!name.empty()) c["name"] = name;
  return c;
}

/// Writes a.json and b.json to `dir`: two slow campaigns with the same factors, design and seed
/// (so the same 12 design runs) and other targets (other optima), tracing into `trace`.
void write_sharing_campaigns(const TempDir& dir, double sleep_s, const std::string& trace) {
  json a = slow_campaign(sleep_s, trace, "campaign-a");
  json b = slow_campaign(sleep_s, trace, "campaign-b");
  b["targets"][0]["measured"] = b["targets"][0]["measured"].get<double>() * 0.98;
  write_text(dir.file("a.json"), a.dump());
  write_text(dir.file("b.json"), b.dump());
}

/// PRAGMA integrity_check through a connection of its own, read-only.
std::string integrity(const std::string& path) {
  sqlite3* raw = nullptr;
  std::string result = "cannot open";
  if (sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(raw, "PRAGMA integrity_check", -1, &s, nullptr) == SQLITE_OK &&
        sqlite3_step(s) == SQLITE_ROW)
      result = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
    sqlite3_finalize(s);
  }
  sqlite3_close_v2(raw);
  return result;
}

/// Waits until the store holds at least `n` done runs (true), or 30 s passed (false).
bool wait_for_done(const std::string& store, std::size_t n) {
  const auto deadline = Clock::now() + std::chrono::seconds(30);
  while (Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(15));
    try {
      const db::Store s(store, db::OpenMode::read_only);
      if (s.runs({.status = db::RunStatus::done}, false).size() >= n) return true;
    } catch (const std::exception&) {
      // The child has not created the store yet; the deadline ends a wait that never succeeds.
    }
  }
  return false;
}

/// config hash -> (status, responses): what two stores must agree on, ids and times aside.
std::map<std::string, std::pair<db::RunStatus, std::vector<std::pair<std::string, double>>>>
results(const std::string& store) {
  const db::Store s(store, db::OpenMode::read_only);
  std::map<std::string, std::pair<db::RunStatus, std::vector<std::pair<std::string, double>>>> out;
  for (const db::RunRecord& r : s.runs({})) {
    auto& e = out[r.config_hash];
    e.first = r.status;
    for (const db::Response& x : r.responses)
      e.second.emplace_back(x.name, x.value);
  }
  return out;
}

std::size_t trace_lines(const std::string& trace) {
  return lines_of(read_text(trace)).size();
}

std::size_t attempts(const std::string& store) {
  const db::Store s(store, db::OpenMode::read_only);
  std::size_t n = 0;
  for (const db::RunRecord& r : s.runs({}, false))
    n += static_cast<std::size_t>(r.attempts);
  return n;
}

/// The reference: the campaign without any fault, in a store of its own.
struct Reference {
  std::string store;
  demcal::testing::Process p;
};
Reference reference(const TempDir& dir, json cfg) {
  cfg["simulator"]["sleep_s"] = 0.0;
  cfg["simulator"].erase("trace_file");
  const std::string file = dir.file("reference.json");
  write_text(file, cfg.dump());
  Reference r{dir.file("reference.sqlite"), {}};
  r.p = run_demcal(run_args(file, r.store));
  REQUIRE(r.p.rc <= 1);
  return r;
}

std::string last_line(const std::string& out) {
  const auto lines = lines_of(out);
  return lines.empty() ? std::string() : lines.back();
}

} // namespace

TEST_CASE("Ctrl-C marks the runs in flight interrupted, says how to resume, and the rerun "
          "resumes",
          "[faults][sigint]") {
  TempDir dir;
  const std::string store = dir.file("s.sqlite"), cfg = dir.file("c.json");
  const json c = slow_campaign(0.25, dir.file("trace.txt"));
  write_text(cfg, c.dump());
  const pid_t pid = spawn_demcal(run_args(cfg, store), dir.file("o"), dir.file("e"));
  const bool started = wait_for_done(store, 3);
  REQUIRE(::kill(pid, SIGINT) == 0);
  const int rc = wait_status(pid);
  REQUIRE(started);
  const std::string err = read_text(dir.file("e"));
  INFO(err);
  CHECK(rc == 130);
  CHECK_THAT(err, Catch::Contains("demcal campaigns run: stopped by SIGINT (Ctrl-C): "));
  CHECK_THAT(err, Catch::Contains("every finished run is kept in the store"));
  CHECK_THAT(err, Catch::Contains("to resume, run the same command again: " +
                                  std::string(DEMCAL_EXE) + " campaigns run --config " + cfg));
  CHECK(integrity(store) == "ok");
  std::size_t interrupted = 0;
  {
    const db::Store s(store, db::OpenMode::read_only);
    // Nothing is left looking like work in progress: the runs in flight say why they stopped.
    CHECK(s.runs({.status = db::RunStatus::running}, false).empty());
    for (const db::RunRecord& r : s.runs({.status = db::RunStatus::interrupted}, false)) {
      ++interrupted;
      CHECK(r.reason == "interrupted by SIGINT (Ctrl-C); re-run when the campaign is resumed");
    }
  }
  // Two runs at a time, each 0.25 s: the signal almost always finds one in flight.
  if (interrupted == 0) WARN("no run was in flight at the SIGINT");
  if (interrupted > 0)
    CHECK_THAT(err,
               Catch::Contains(std::to_string(interrupted) + (interrupted == 1 ? " run" : " runs") +
                               " in flight marked interrupted in store " + store));

  const auto resumed = run_demcal(run_args(cfg, store));
  INFO(resumed.out << resumed.err);
  REQUIRE(resumed.rc == 0);
  const Reference ref = reference(dir, c);
  CHECK(last_line(resumed.out) == last_line(ref.p.out));
  CHECK(results(store) == results(ref.store));
  CHECK(counts(store) == counts(ref.store));
  CHECK(trace_lines(dir.file("trace.txt")) == attempts(store));
}

TEST_CASE("A second process on the same campaign waits for the first, then finds it done",
          "[faults][concurrency]") {
  TempDir dir;
  const std::string store = dir.file("s.sqlite"), cfg = dir.file("c.json");
  const std::string trace = dir.file("trace.txt");
  const json c = slow_campaign(0.1, trace);
  write_text(cfg, c.dump());
  const pid_t first = spawn_demcal(run_args(cfg, store), dir.file("o1"), dir.file("e1"));
  REQUIRE(wait_for_done(store, 1));
  const auto second = run_demcal(run_args(cfg, store));
  const int first_rc = wait_status(first);
  const std::string err1 = read_text(dir.file("e1"));
  INFO(err1 << second.err);
  CHECK(first_rc == 0);
  CHECK(second.rc == 0);
  CHECK_THAT(second.err, Catch::Contains("is being run by another process on store " + store +
                                         "; waiting for it to finish"));
  for (const std::string& e : {err1, second.err})
    CHECK_THAT(e, !Catch::Contains("locked") && !Catch::Contains(": error: ") &&
                      !Catch::Contains("internal error"));
  // The second computed nothing: every run was the first's, computed once.
  CHECK_THAT(second.out, Catch::Contains("(0 computed, "));
  CHECK(trace_lines(trace) == attempts(store));
  const Reference ref = reference(dir, c);
  CHECK(trace_lines(trace) == counts(ref.store).runs);
  CHECK(last_line(second.out) == last_line(ref.p.out));
  CHECK(last_line(read_text(dir.file("o1"))) == last_line(ref.p.out));
  CHECK(results(store) == results(ref.store));
  CHECK(counts(store) == counts(ref.store));
  CHECK(integrity(store) == "ok");
}

TEST_CASE("Two campaigns sharing runs on one store compute each shared run once",
          "[faults][concurrency]") {
  TempDir dir;
  const std::string store = dir.file("s.sqlite");
  const std::string trace = dir.file("trace.txt");
  write_sharing_campaigns(dir, 0.1, trace);
  const pid_t pa =
      spawn_demcal(run_args(dir.file("a.json"), store), dir.file("oa"), dir.file("ea"));
  REQUIRE(wait_for_done(store, 1));
  const pid_t pb =
      spawn_demcal(run_args(dir.file("b.json"), store), dir.file("ob"), dir.file("eb"));
  const int ra = wait_status(pa), rb = wait_status(pb);
  const std::string ea = read_text(dir.file("ea")), eb = read_text(dir.file("eb"));
  INFO(ea << eb);
  CHECK(ra <= 1);
  CHECK(rb <= 1);
  for (const std::string& e : {ea, eb})
    CHECK_THAT(e, !Catch::Contains("locked") && !Catch::Contains(": error: ") &&
                      !Catch::Contains("internal error"));
  // One simulation per row: nothing computed twice, although both campaigns needed the design.
  CHECK(trace_lines(trace) == attempts(store));
  const db::Store s(store, db::OpenMode::read_only);
  CHECK(s.runs({}, false).size() == trace_lines(trace));
  for (const db::RunRecord& r : s.runs({}, false)) {
    CHECK(r.status == db::RunStatus::done);
    CHECK(r.attempts == 1);
  }
  REQUIRE(s.campaigns().size() == 2);
  CHECK(s.run_counts(s.campaigns()[0].id).done >= 13);
  CHECK(s.run_counts(s.campaigns()[1].id).done >= 13);
  CHECK(integrity(store) == "ok");
}

TEST_CASE("A campaign killed and restarted while another computes runs they share leaves those "
          "runs alone",
          "[faults][concurrency][resume]") {
  TempDir dir;
  const std::string store = dir.file("s.sqlite");
  const std::string trace = dir.file("trace.txt");
  write_sharing_campaigns(dir, 0.2, trace);
  const pid_t pa =
      spawn_demcal(run_args(dir.file("a.json"), store, "1"), dir.file("oa"), dir.file("ea"));
  REQUIRE(wait_for_done(store, 1));
  // B plans the shared design, so every shared row is linked to it, then dies.
  const pid_t pb =
      spawn_demcal(run_args(dir.file("b.json"), store, "1"), dir.file("ob1"), dir.file("eb1"));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  REQUIRE(::kill(pb, SIGKILL) == 0);
  REQUIRE(wait_status(pb) == 128 + SIGKILL);
  // B's resume must not take A's run in flight for one B's killed process left.
  const auto rb = run_demcal(run_args(dir.file("b.json"), store, "1"));
  const int ra = wait_status(pa);
  const std::string ea = read_text(dir.file("ea"));
  INFO(ea << rb.err);
  CHECK(ra <= 1);
  CHECK(rb.rc <= 1);
  for (const std::string& e : {ea, rb.err})
    CHECK_THAT(e, !Catch::Contains(": error: ") && !Catch::Contains("internal error"));
  // A was never interrupted; the one run B's killed process had in flight (one at a time) is
  // the only one computed twice.
  CHECK_THAT(read_text(dir.file("oa")), !Catch::Contains("interrupted"));
  CHECK(trace_lines(trace) == attempts(store));
  const db::Store s(store, db::OpenMode::read_only);
  const auto runs = s.runs({}, false);
  CHECK(attempts(store) <= runs.size() + 1);
  for (const db::RunRecord& r : runs)
    CHECK(r.status == db::RunStatus::done);
  CHECK(integrity(store) == "ok");
}

TEST_CASE("A full disk stops the campaign with a clear error and loses nothing", "[faults][disk]") {
  TempDir dir;
  const std::string store = dir.file("s.sqlite"), cfg = dir.file("c.json");
  json c = slow_campaign(0.0, "");
  // Curves make each result a few kilobytes, so the limit falls on a run's commit.
  c["simulator"]["curves"] =
      json::array({{{"name", "profile"}, {"response", "E_T"}, {"points", 200}}});
  write_text(cfg, c.dump());
  // A file size limit is a full disk any user can arrange: writes past it fail (SIGXFSZ is
  // ignored, as a process that checks its writes does).
  std::vector<std::string> argv = {"/bin/bash", "-c",
                                   "trap '' XFSZ; ulimit -f 600; exec \"$0\" \"$@\"", DEMCAL_EXE};
  for (const std::string& a : run_args(cfg, store, "1"))
    argv.push_back(a);
  const int rc = wait_status(spawn_program(argv, dir.file("o"), dir.file("e")));
  const std::string err = read_text(dir.file("e"));
  INFO(err);
  CHECK(rc == 2);
  CHECK_THAT(err, Catch::Contains("cannot write store " + store + ": ") &&
                      (Catch::Contains("file size limit") || Catch::Contains("disk or quota")));
  CHECK_THAT(err, !Catch::Contains("internal error"));
  CHECK(integrity(store) == "ok");
  // Still readable, by demcal too.
  const auto list = run_demcal({"runs", "list", "--db", store});
  CHECK(list.rc == 0);
  // With space again the same command finishes the campaign, as it would have without the fault.
  const auto resumed = run_demcal(run_args(cfg, store, "1"));
  INFO(resumed.err);
  REQUIRE(resumed.rc == 0);
  const Reference ref = reference(dir, c);
  CHECK(last_line(resumed.out) == last_line(ref.p.out));
  CHECK(results(store) == results(ref.store));
  CHECK(counts(store) == counts(ref.store));
}

TEST_CASE("A read-only store is refused for writing with a clear error and stays readable",
          "[faults][readonly]") {
  TempDir dir;
  const std::string cfg = dir.file("c.json");
  const json c = slow_campaign(0.0, "");
  write_text(cfg, c.dump());
  // The store lives in a directory of its own, made read-only: by permissions for a user, by a
  // read-only mount for root (whom permissions do not stop); without either, nothing to test.
  const std::string ro = dir.file("ro"), store = dir.file("ro/s.sqlite");
  std::filesystem::create_directories(ro);
  REQUIRE(run_demcal(run_args(cfg, store)).rc == 0);
  const Counts before = counts(store);
  bool mounted = false;
  if (::geteuid() == 0) {
    // A read-only bind mount of the directory over itself; undone at the end of the test.
    const std::string bind = "mount --bind '" + ro + "' '" + ro + "' 2>/dev/null && mount -o " +
                             "remount,ro,bind '" + ro + "' '" + ro + "' 2>/dev/null";
    mounted = std::system(bind.c_str()) == 0;
    if (!mounted) {
      (void)std::system(("umount '" + ro + "' 2>/dev/null").c_str());
      WARN("root without a read-only mount: skipped");
      return;
    }
  } else {
    std::filesystem::permissions(store, std::filesystem::perms::owner_write,
                                 std::filesystem::perm_options::remove);
    std::filesystem::permissions(ro, std::filesystem::perms::owner_write,
                                 std::filesystem::perm_options::remove);
  }
  struct Undo {
    std::string dir;
    bool mounted;
    ~Undo() {
      if (mounted) (void)std::system(("umount '" + dir + "'").c_str());
      std::error_code ec; // a destructor must not throw; TempDir removes what is left
      std::filesystem::permissions(dir, std::filesystem::perms::owner_all,
                                   std::filesystem::perm_options::add, ec);
    }
  } undo{ro, mounted};

  const auto p = run_demcal(run_args(cfg, store));
  INFO(p.err);
  CHECK(p.rc == 2);
  CHECK_THAT(p.err, Catch::Contains("store " + store + " is not writable"));
  CHECK_THAT(p.err, !Catch::Contains("internal error"));
  // The commands that read still read it, from a read-only directory without -wal or -shm.
  const auto list = run_demcal({"runs", "list", "--db", store});
  INFO(list.err);
  CHECK(list.rc == 0);
  CHECK(lines_of(list.out).size() == before.runs + 1); // a header and one line per run
  const auto shown = run_demcal({"campaigns", "show", "1", "--db", store, "--json"});
  CHECK(shown.rc == 0);
  CHECK(counts(store) == before);
  CHECK(integrity(store) == "ok");
}

TEST_CASE("Runs that blow up mid-campaign are stored as failed with their reason and dropped "
          "from the fit",
          "[faults][failure]") {
  TempDir dir;
  const std::string store = dir.file("s.sqlite"), cfg = dir.file("c.json");
  json c = seed_campaign(2.0, 1);
  // One of the twelve Plackett-Burman points (run 9: e, mu_pp and rho_s high) fails, as a DEM
  // run fails when particles escape.
  c["simulator"]["fail"] = json::parse(R"([{"where": {"e": [0.55, 0.6], "mu_pp": [0.85, 0.9],
    "rho_s": [1950, 2000]}, "reason": "blow-up: particles escaped the domain"}])");
  write_text(cfg, c.dump());
  const auto p = run_demcal(run_args(cfg, store));
  INFO(p.out << p.err);
  REQUIRE(p.rc <= 1);
  CHECK_THAT(p.out, Catch::Contains("failed runs (dropped from the fits):"));
  CHECK_THAT(p.out, Catch::Contains("blow-up: particles escaped the domain"));
  std::size_t failed = 0;
  {
    const db::Store s(store, db::OpenMode::read_only);
    for (const db::RunRecord& r : s.runs({.status = db::RunStatus::failed}, false)) {
      ++failed;
      CHECK(r.reason == "blow-up: particles escaped the domain");
    }
  }
  REQUIRE(failed >= 1);
  // The fit of round 0 used the done runs only, and says so.
  const std::regex fit_on(R"(round 0: pb12, 12 runs planned, fit on ([0-9]+) )");
  std::smatch m;
  REQUIRE(std::regex_search(p.out, m, fit_on));
  CHECK(m[1].str() == "11");
  const auto listed = run_demcal({"runs", "list", "--db", store, "--status", "failed"});
  CHECK_THAT(listed.out, Catch::Contains("blow-up: particles escaped the domain"));
  // With on_failure stop the first failure ends the campaign, failed, before any fit.
  c["on_failure"] = "stop";
  c["name"] = "stops";
  write_text(cfg, c.dump());
  const auto stopped = run_demcal(run_args(cfg, dir.file("stop.sqlite")));
  CHECK(stopped.rc == 1);
  CHECK_THAT(stopped.out, Catch::Contains("and on_failure is stop"));
  CHECK(counts(dir.file("stop.sqlite")).surrogates == 0);
  // Three failures of twelve (every run with e and mu_pp high) leave too few runs for the linear
  // surrogate: the campaign ends failed and says why, instead of fitting an aliased model.
  c["on_failure"] = "continue";
  c["name"] = "too-few";
  c["simulator"]["fail"][0]["where"].erase("rho_s");
  write_text(cfg, c.dump());
  const auto few = run_demcal(run_args(cfg, dir.file("few.sqlite")));
  CHECK(few.rc == 1);
  CHECK_THAT(few.out, Catch::Contains("the 9 done runs (3 failed runs dropped) cannot support the "
                                      "surrogate"));
  // With on_failure replace the design is completed instead: each failed corner is replaced by a
  // run halfway to the centre (e 0.5, mu_pp 0.75: outside the failing region), the fit uses 12
  // runs, and the output says so. A rerun plans the same replacements and finds
  // them in the store.
  c["on_failure"] = "replace";
  c["name"] = "replaced";
  write_text(cfg, c.dump());
  const std::string replaced_store = dir.file("replace.sqlite");
  const std::vector<std::string> args = run_args(cfg, replaced_store);
  const auto done = run_demcal(args);
  INFO(done.out << done.err);
  REQUIRE(done.rc <= 1);
  CHECK_THAT(done.out, Catch::Contains("design completed (on_failure replace)"));
  CHECK_THAT(done.out, Catch::Contains("(attempt 1, done)"));
  REQUIRE(std::regex_search(done.out, m, fit_on));
  CHECK(m[1].str() == "12");
  const auto before = counts(replaced_store);
  const auto again = run_demcal(args);
  CHECK(again.rc == done.rc);
  CHECK(counts(replaced_store) == before);
  CHECK_THAT(again.out, Catch::Contains("0 computed"));
}
