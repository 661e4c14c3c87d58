// Several connections on one store file (two Store objects, or a Store and another program): WAL
// readers never wait, writers queue on the busy timeout, and "database is locked" never surfaces.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <exception>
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
