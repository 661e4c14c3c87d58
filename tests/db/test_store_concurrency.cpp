// Several connections on one store file (two Store objects, or a Store and another program): WAL
// readers never wait, writers queue on the busy timeout, and "database is locked" never surfaces;
// a run or campaign a live connection works on is never taken for abandoned, one that a closed
// connection or a killed process left is.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <exception>
#include <filesystem>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "db_support.hpp"
#include "demcal/db/store.hpp"
#include "demcal/util/error.hpp"

using namespace demcal::db;
using demcal::testing::RawDb;
using demcal::testing::spec_for;
using demcal::testing::TempDir;
using Clock = std::chrono::steady_clock;

namespace {

// Runs `body` in a thread; rethrows in the caller whatever it threw, so a failure inside a
// worker fails the test instead of terminating the process.
class Worker {
public:
  template <class F>
  explicit Worker(F body)
      : thread_([this, body] {
          try {
            body();
          } catch (...) {
            error_ = std::current_exception();
          }
        }) {}
  ~Worker() {
    if (thread_.joinable()) thread_.join(); // when an earlier join() threw
  }
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;
  void join() {
    thread_.join();
    if (error_) std::rethrow_exception(error_);
  }

private:
  std::exception_ptr error_;
  std::thread thread_;
};

} // namespace

TEST_CASE("a second connection sees each commit at once", "[db][concurrency]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  Store a(path);
  Store b(path);
  const RunId id = a.begin_run(spec_for(0.3)).id;
  CHECK(b.run(id)->status == RunStatus::running);
  // b serves the run as in progress rather than claiming it a second time.
  CHECK(b.begin_run(spec_for(0.3)).outcome == ClaimOutcome::busy);
  a.finish_run(id, {Response::scalar("repose_angle", 30.0)});
  CHECK(b.begin_run(spec_for(0.3)).outcome == ClaimOutcome::stored);
  CHECK(b.find_done_run(spec_for(0.3).config_hash())->responses.size() == 1);
}

TEST_CASE("two writers and a reader share a new store without lock errors", "[db][concurrency]") {
  TempDir dir;
  const std::string path = dir.file("shared.sqlite");
  // Writer 1 is asked for configurations [0, 120), writer 2 for [40, 160): 80 are asked of both.
  constexpr int kConfigs = 160;
  std::atomic<int> computed{0};
  std::atomic<bool> writing{true};
  // Catch2 assertions are not thread-safe: the reader counts what it sees, the test checks after.
  std::atomic<int> shrinking_reads{0}, partial_results{0};
  std::mutex m;
  std::set<std::string> seen_hashes;

  // Each writer opens its own connection at the same moment on a file that does not exist yet,
  // so creation and migration race too.
  auto writer = [&](int first, int end) {
    Store s(path);
    for (int k = first; k < end; ++k) {
      const RunSpec spec = spec_for(0.001 * k);
      for (;;) {
        const RunClaim claim = s.begin_run(spec);
        if (claim.outcome == ClaimOutcome::claimed) {
          ++computed;
          s.finish_run(claim.id, {Response::scalar("repose_angle", 0.1 * k),
                                  Response::curve_of("profile", {{0, 0}, {1, k}})});
          break;
        }
        if (claim.outcome == ClaimOutcome::stored) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(1)); // busy: the other writer has it
      }
      std::lock_guard<std::mutex> lock(m);
      seen_hashes.insert(spec.config_hash());
    }
  };
  Worker w1([&] { writer(0, 120); });
  Worker w2([&] { writer(40, kConfigs); });
  Worker reader([&] {
    // Opens once the file exists; reads while both writers commit.
    std::optional<Store> s;
    while (!s) {
      try {
        s.emplace(path, OpenMode::read_only);
      } catch (const demcal::InputError&) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2)); // not created or migrated yet
      }
    }
    std::size_t last = 0;
    do { // at least once, even if the writers were quicker than this thread
      const auto runs = s->runs({.status = RunStatus::done});
      if (runs.size() < last) ++shrinking_reads; // commits only ever add done runs
      for (const auto& r : runs)
        if (r.responses.size() != 2) ++partial_results; // never half a result
      last = runs.size();
    } while (writing);
  });
  std::exception_ptr failure; // the reader must be stopped before any writer error propagates
  for (Worker* w : {&w1, &w2}) {
    try {
      w->join();
    } catch (...) {
      if (!failure) failure = std::current_exception();
    }
  }
  writing = false;
  reader.join();
  if (failure) std::rethrow_exception(failure);

  CHECK(shrinking_reads == 0);
  CHECK(partial_results == 0);
  RawDb raw(path);
  const auto distinct = static_cast<long long>(seen_hashes.size());
  CHECK(distinct == kConfigs);
  CHECK(raw.integer("SELECT count(*) FROM runs") == distinct);
  CHECK(raw.integer("SELECT count(*) FROM runs WHERE status = 'done'") == distinct);
  CHECK(raw.integer("SELECT count(*) FROM responses") == 2 * distinct);
  CHECK(computed == distinct); // every configuration computed exactly once
}

TEST_CASE("a writer waits for a write lock held by another program", "[db][concurrency]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  Store s(path);
  std::atomic<bool> locked{false};
  Worker holder([&] {
    RawDb raw(path);
    raw.exec("BEGIN IMMEDIATE");
    locked = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    raw.exec("COMMIT");
  });
  while (!locked)
    std::this_thread::yield();
  const auto t0 = Clock::now();
  const RunClaim claim = s.begin_run(spec_for(0.3));
  const double waited = std::chrono::duration<double>(Clock::now() - t0).count();
  holder.join();
  CHECK(claim.outcome == ClaimOutcome::claimed);
  CHECK(waited >= 0.2);
}

TEST_CASE("a lock held past the busy timeout is a StoreError naming the store",
          "[db][concurrency]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  { Store create(path); }
  Store s(path, OpenMode::read_write, {.busy_timeout = std::chrono::milliseconds(100)});
  RawDb raw(path);
  raw.exec("BEGIN IMMEDIATE");
  REQUIRE_THROWS_AS(s.begin_run(spec_for(0.3)), StoreError);
  REQUIRE_THROWS_WITH(s.begin_run(spec_for(0.3)), Catch::Contains(path) &&
                                                      Catch::Contains("100 ms") &&
                                                      !Catch::Contains("database is locked"));
  raw.exec("ROLLBACK");
  CHECK(s.begin_run(spec_for(0.3)).outcome == ClaimOutcome::claimed);
}

TEST_CASE("readers are not blocked by an open write transaction", "[db][concurrency]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  {
    Store s(path);
    s.finish_run(s.begin_run(spec_for(0.3)).id, {Response::scalar("repose_angle", 30.0)});
  }
  RawDb raw(path);
  raw.exec("BEGIN IMMEDIATE");
  raw.exec("UPDATE runs SET material = 'uncommitted'");
  Store s(path, OpenMode::read_write, {.busy_timeout = std::chrono::milliseconds(50)});
  const auto t0 = Clock::now();
  const auto runs = s.runs({});
  CHECK(std::chrono::duration<double>(Clock::now() - t0).count() < 0.05);
  REQUIRE(runs.size() == 1);
  CHECK(runs[0].material == "lactose"); // the last committed state
  raw.exec("ROLLBACK");
}

// ---- live connections: a running run another connection computes is never taken ---------------

TEST_CASE("a run another live connection computes is not taken for abandoned",
          "[db][concurrency][liveness]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  Store b(path);
  const CampaignId c = b.open_campaign(demcal::testing::campaign_spec("shared"));
  RunId id;
  {
    Store a(path);
    id = a.begin_run(spec_for(0.3), c).id;
    // Resuming the campaign elsewhere leaves a's run alone, and so does a look at it alone.
    CHECK(b.mark_interrupted(c, "resume") == 0);
    CHECK_FALSE(b.mark_abandoned(id, "taken over"));
    CHECK(b.run(id)->status == RunStatus::running);
    CHECK(b.begin_run(spec_for(0.3), c).outcome == ClaimOutcome::busy);
  } // a closes without ending the run, as a process that dies
  CHECK(b.run(id)->status == RunStatus::running);
  CHECK(b.mark_abandoned(id, "taken over"));
  CHECK(b.run(id)->status == RunStatus::interrupted);
  CHECK(b.run(id)->reason == "taken over");
  const RunClaim again = b.begin_run(spec_for(0.3), c);
  CHECK(again.outcome == ClaimOutcome::claimed);
  CHECK(again.id == id);
  CHECK(again.attempt == 2);
  // Only a running run can be abandoned.
  b.finish_run(id, {Response::scalar("repose_angle", 31.0)});
  CHECK_FALSE(b.mark_abandoned(id, "late"));
  CHECK_FALSE(b.mark_abandoned(RunId{999}, "no such run"));
}

TEST_CASE("a run whose connection ended it is claimed again at once",
          "[db][concurrency][liveness]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  Store a(path), b(path);
  const RunId id = a.begin_run(spec_for(0.3)).id;
  a.mark_interrupted(id, "stopping");
  // a dropped its lock with the row: b claims the same row, and a no longer can.
  const RunClaim claim = b.begin_run(spec_for(0.3));
  CHECK(claim.outcome == ClaimOutcome::claimed);
  CHECK(claim.id == id);
  CHECK(a.begin_run(spec_for(0.3)).outcome == ClaimOutcome::busy);
  CHECK(a.mark_interrupted(std::nullopt, "resume") == 0);
  b.finish_run(id, {Response::scalar("repose_angle", 31.0)});
  CHECK(a.begin_run(spec_for(0.3)).outcome == ClaimOutcome::stored);
}

TEST_CASE("a run another process computes is left alone until that process dies",
          "[db][concurrency][liveness]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const std::string claimed = dir.file("claimed");
  { Store create(path); }
  // The child claims a run, says so through a file, and waits to be killed.
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    try {
      Store s(path);
      if (s.begin_run(spec_for(0.5)).outcome != ClaimOutcome::claimed) ::_exit(4);
      demcal::testing::write_bytes(claimed, "1");
      for (;;)
        ::pause();
    } catch (...) {
      ::_exit(3);
    }
  }
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  while (!std::filesystem::exists(claimed) && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  Store s(path);
  const bool child_claimed = std::filesystem::exists(claimed);
  if (child_claimed) {
    CHECK(s.mark_interrupted(std::nullopt, "resume") == 0);
    CHECK(s.begin_run(spec_for(0.5)).outcome == ClaimOutcome::busy);
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  REQUIRE(child_claimed);
  REQUIRE(WIFSIGNALED(status));
  // SIGKILL dropped the child's lock with its process: the run is abandoned now.
  CHECK(s.mark_interrupted(std::nullopt, "resume") == 1);
  CHECK(s.begin_run(spec_for(0.5)).outcome == ClaimOutcome::claimed);
}

TEST_CASE("one connection at a time holds a campaign", "[db][concurrency][liveness]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  Store a(path);
  const CampaignId c = a.open_campaign(demcal::testing::campaign_spec("held"));
  const CampaignId other = a.open_campaign(demcal::testing::campaign_spec("other"));
  CHECK(a.hold_campaign(c));
  CHECK(a.hold_campaign(c)); // holding it again is a no-op
  {
    Store b(path);
    CHECK_FALSE(b.hold_campaign(c));
    CHECK(b.hold_campaign(other)); // another campaign is free
    a.release_campaign(c);
    CHECK(b.hold_campaign(c));
    CHECK_FALSE(a.hold_campaign(c));
  } // b closes: its campaigns are free again
  CHECK(a.hold_campaign(c));
  CHECK(a.hold_campaign(other));
  Store reader(path, OpenMode::read_only);
  CHECK_THROWS_AS(reader.hold_campaign(c), demcal::InvariantError);
}

TEST_CASE("interrupt_claimed_runs marks the runs this process has in flight, and no more are "
          "claimed",
          "[db][concurrency][liveness]") {
  TempDir dir;
  const std::string p1 = dir.file("one.sqlite"), p2 = dir.file("two.sqlite");
  RunId in_flight, ended, other, failed;
  {
    Store a(p1), b(p2);
    in_flight = a.begin_run(spec_for(0.1)).id;
    ended = a.begin_run(spec_for(0.2)).id;
    a.finish_run(ended, {Response::scalar("repose_angle", 30.0)});
    other = b.begin_run(spec_for(0.3)).id;
    failed = b.begin_run(spec_for(0.4)).id;
    b.fail_run(failed, "particles escaped");
  }
  // In a child of its own: afterwards the process claims nothing any more, as it is about to
  // exit. The child's exit status says what it saw; the stores tell the rest.
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    int rc = 0;
    try {
      Store a(p1), b(p2);
      // Claims of this process: the two runs left running above are taken over here.
      if (a.mark_interrupted(std::nullopt, "resume") != 1) ::_exit(9);
      if (a.begin_run(spec_for(0.1)).outcome != ClaimOutcome::claimed) ::_exit(10);
      if (b.mark_interrupted(std::nullopt, "resume") != 1) ::_exit(11);
      if (b.begin_run(spec_for(0.3)).outcome != ClaimOutcome::claimed) ::_exit(12);
      const auto marked = interrupt_claimed_runs("interrupted by SIGINT");
      if (marked.size() != 2 || marked.at(p1) != 1 || marked.at(p2) != 1) ::_exit(13);
      if (!interrupt_claimed_runs("again").empty()) ::_exit(14); // nothing is left in flight
      // A claim now would never be computed: begin_run waits for the exit instead, which the
      // watchdog brings. Returning at all is the failure.
      std::thread([] {
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        ::_exit(0);
      }).detach();
      (void)a.begin_run(spec_for(0.9));
      rc = 15;
    } catch (...) {
      rc = 16;
    }
    ::_exit(rc);
  }
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  Store a(p1), b(p2);
  CHECK(a.run(in_flight)->status == RunStatus::interrupted);
  CHECK(a.run(in_flight)->reason == "interrupted by SIGINT");
  CHECK(a.run(ended)->status == RunStatus::done);
  CHECK(b.run(other)->status == RunStatus::interrupted);
  CHECK(b.run(failed)->status == RunStatus::failed);
  CHECK_FALSE(a.find_done_run(spec_for(0.9).config_hash()));
  CHECK(RawDb(p1).integer("SELECT count(*) FROM runs") == 2); // the refused claim left no row
  // The process that was stopping may still deliver: the work is valid.
  a.finish_run(a.begin_run(spec_for(0.1)).id, {Response::scalar("repose_angle", 29.0)});
  CHECK(a.run(in_flight)->status == RunStatus::done);
}
