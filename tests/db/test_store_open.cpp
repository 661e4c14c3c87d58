// Opening a store: creation and migration, and every file that must be refused with a clear
// InputError rather than opened, overwritten or reported as an internal error.
#include <catch2/catch.hpp>

#include <filesystem>
#include <random>
#include <string>

#include "db_support.hpp"
#include "demcal/db/store.hpp"
#include "demcal/util/error.hpp"

using namespace demcal::db;
using demcal::InputError;
using demcal::testing::RawDb;
using demcal::testing::TempDir;

namespace {

std::string random_bytes(std::size_t n, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  std::string s(n, '\0');
  for (auto& c : s)
    c = static_cast<char>(byte(gen));
  return s;
}

} // namespace

TEST_CASE("a new store is created at the latest schema version", "[db][schema]") {
  TempDir dir;
  const std::string path = dir.file("new.sqlite");
  {
    Store s(path);
    CHECK(s.path() == path);
    CHECK(s.schema_version() == latest_schema_version());
  }
  RawDb raw(path);
  CHECK(raw.integer("PRAGMA user_version") == latest_schema_version());
  CHECK(raw.integer("PRAGMA application_id") == 0x44454D43);
  CHECK(raw.text("PRAGMA journal_mode") == "wal");
  CHECK(raw.integer("SELECT count(*) FROM schema_migrations") == latest_schema_version());
  CHECK(raw.integer("SELECT max(version) FROM schema_migrations") == latest_schema_version());
  for (const char* table : {"runs", "responses", "campaigns", "campaign_runs", "surrogates",
                            "calibrations", "datasets"}) {
    INFO(table);
    CHECK(raw.integer(std::string("SELECT count(*) FROM sqlite_master WHERE type = 'table' AND "
                                  "name = '") +
                      table + "'") == 1);
  }
}

TEST_CASE("re-opening a store applies no migration twice and keeps its data", "[db][schema]") {
  TempDir dir;
  const std::string path = dir.file("reopen.sqlite");
  CampaignId id;
  {
    Store s(path);
    id = s.open_campaign(demcal::testing::campaign_spec("c1"));
  }
  for (int i = 0; i < 3; ++i) {
    Store s(path);
    CHECK(s.schema_version() == latest_schema_version());
    REQUIRE(s.campaign(id));
    CHECK(s.campaign(id)->name == "c1");
  }
  RawDb raw(path);
  CHECK(raw.integer("SELECT count(*) FROM schema_migrations") == latest_schema_version());
  CHECK(raw.integer("SELECT count(*) FROM campaigns") == 1);
}

TEST_CASE("a store from a newer demcal is refused and left untouched", "[db][schema]") {
  TempDir dir;
  const std::string path = dir.file("future.sqlite");
  { Store s(path); }
  const int future = latest_schema_version() + 1;
  {
    RawDb raw(path);
    raw.exec("PRAGMA user_version = " + std::to_string(future));
  }
  for (OpenMode mode : {OpenMode::read_write, OpenMode::read_only}) {
    REQUIRE_THROWS_AS(Store(path, mode), InputError);
    REQUIRE_THROWS_WITH(Store(path, mode), Catch::Contains(path) && Catch::Contains("newer") &&
                                               Catch::Contains(std::to_string(future)));
  }
  RawDb raw(path);
  CHECK(raw.integer("PRAGMA user_version") == future);
  CHECK(raw.integer("SELECT count(*) FROM schema_migrations") == latest_schema_version());
}

TEST_CASE("an SQLite file of another application is refused and left untouched", "[db][schema]") {
  TempDir dir;
  const std::string path = dir.file("foreign.sqlite");
  {
    RawDb raw(path);
    raw.exec("CREATE TABLE inventory (item TEXT)");
  }
  REQUIRE_THROWS_AS(Store(path), InputError);
  REQUIRE_THROWS_WITH(Store(path), Catch::Contains(path) && Catch::Contains("not a demcal store"));
  {
    RawDb raw(path);
    raw.exec("PRAGMA application_id = 1234");
  }
  REQUIRE_THROWS_WITH(Store(path, OpenMode::read_only), Catch::Contains("application_id"));
  RawDb raw(path);
  CHECK(raw.integer("SELECT count(*) FROM sqlite_master WHERE name = 'runs'") == 0);
}

TEST_CASE("a corrupt file is an InputError naming it, and is not overwritten", "[db][schema]") {
  TempDir dir;
  const std::string path = dir.file("corrupt.sqlite");
  SECTION("random bytes") {
    const std::string bytes = random_bytes(8192, 7);
    demcal::testing::write_bytes(path, bytes);
    for (OpenMode mode : {OpenMode::read_write, OpenMode::read_only}) {
      REQUIRE_THROWS_AS(Store(path, mode), InputError);
      REQUIRE_THROWS_WITH(Store(path, mode), Catch::Contains(path));
    }
    CHECK(demcal::testing::read_bytes(path) == bytes);
  }
  SECTION("an SQLite header followed by garbage") {
    const std::string bytes = std::string("SQLite format 3", 16) + random_bytes(8192 - 16, 11);
    demcal::testing::write_bytes(path, bytes);
    REQUIRE_THROWS_AS(Store(path), InputError);
    REQUIRE_THROWS_WITH(Store(path), Catch::Contains(path));
    CHECK(demcal::testing::read_bytes(path) == bytes);
  }
}

TEST_CASE("an unwritable path is an InputError naming it", "[db][schema]") {
  for (const std::string& path : {std::string("/nonexistent-demcal-dir/sub/store.sqlite"),
                                  std::string("/proc/demcal.sqlite")}) {
    INFO(path);
    REQUIRE_THROWS_AS(Store(path), InputError);
    REQUIRE_THROWS_WITH(Store(path), Catch::Contains(path));
    CHECK_FALSE(std::filesystem::exists(path));
  }
  TempDir dir;
  REQUIRE_THROWS_WITH(Store(dir.path().string()), Catch::Contains("is a directory"));
}

TEST_CASE("read-only opening never creates or changes a file", "[db][schema]") {
  TempDir dir;
  SECTION("a missing file") {
    const std::string path = dir.file("missing.sqlite");
    REQUIRE_THROWS_AS(Store(path, OpenMode::read_only), InputError);
    REQUIRE_THROWS_WITH(Store(path, OpenMode::read_only),
                        Catch::Contains(path) && Catch::Contains("does not exist"));
    CHECK_FALSE(std::filesystem::exists(path));
  }
  SECTION("an empty file") {
    const std::string path = dir.file("empty.sqlite");
    demcal::testing::write_bytes(path, "");
    REQUIRE_THROWS_WITH(Store(path, OpenMode::read_only), Catch::Contains("empty"));
    CHECK(std::filesystem::file_size(path) == 0);
  }
  SECTION("a store reads, and refuses writes") {
    const std::string path = dir.file("ro.sqlite");
    RunId id;
    {
      Store s(path);
      id = s.begin_run(demcal::testing::spec_for(0.3)).id;
      s.finish_run(id, {Response::scalar("angle", 31.5)});
    }
    Store ro(path, OpenMode::read_only);
    REQUIRE(ro.run(id));
    CHECK(ro.run(id)->responses.at(0).value == 31.5);
    CHECK(ro.runs({}).size() == 1);
    REQUIRE_THROWS_AS(ro.begin_run(demcal::testing::spec_for(0.4)), InputError);
    REQUIRE_THROWS_WITH(ro.begin_run(demcal::testing::spec_for(0.4)),
                        Catch::Contains("not writable"));
    CHECK(ro.runs({}).size() == 1);
  }
}

TEST_CASE("a Store moves, and a moved-from Store says so", "[db][schema]") {
  TempDir dir;
  const std::string path = dir.file("move.sqlite");
  Store a(path);
  Store b(std::move(a));
  CHECK(b.path() == path);
  CHECK_THROWS_AS(a.path(), demcal::InvariantError); // NOLINT(bugprone-use-after-move)
  Store c(dir.file("other.sqlite"));
  c = std::move(b);
  CHECK(c.path() == path);
}
