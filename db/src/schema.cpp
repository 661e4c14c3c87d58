#include "schema.hpp"

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "clock.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::db::detail {

namespace {

// Append-only: a migration that shipped is never edited, because stores in the field are already
// at its version. A schema change is a new entry with the next version. Each runs inside the
// transaction that also records it in schema_migrations and bumps PRAGMA user_version, so a store
// is always exactly at one version.
struct Migration {
  int version;
  const char* description;
  const char* sql;
};

// Statuses are spelled as in records.cpp. JSON columns are checked with json_valid so that a
// hand-edited row cannot hold text that demcal would fail to parse later. Times are ISO-8601 UTC
// text, which SQLite's date functions (julianday, strftime) read directly.
constexpr Migration kMigrations[] = {
    {1, "initial schema: campaigns, runs, responses, surrogates, datasets, calibrations",
     R"sql(
CREATE TABLE schema_migrations (
  version        INTEGER PRIMARY KEY,
  description    TEXT NOT NULL,
  applied_at     TEXT NOT NULL,
  demcal_version TEXT NOT NULL
);

CREATE TABLE campaigns (
  id          INTEGER PRIMARY KEY,
  name        TEXT NOT NULL UNIQUE CHECK (name <> ''),
  design      TEXT NOT NULL,
  factors     TEXT NOT NULL CHECK (json_valid(factors)),
  fidelity    TEXT NOT NULL,
  seeds       TEXT NOT NULL CHECK (json_valid(seeds) AND json_type(seeds) = 'array'),
  config      TEXT NOT NULL CHECK (json_valid(config)),
  config_hash TEXT NOT NULL,
  status      TEXT NOT NULL CHECK (status IN ('running', 'done', 'failed')),
  created_at  TEXT NOT NULL,
  updated_at  TEXT NOT NULL
);

CREATE TABLE runs (
  id             INTEGER PRIMARY KEY,
  campaign_id    INTEGER REFERENCES campaigns(id) ON DELETE SET NULL,
  config_hash    TEXT NOT NULL UNIQUE CHECK (length(config_hash) = 64),
  config         TEXT NOT NULL CHECK (json_valid(config)),
  parameters     TEXT NOT NULL CHECK (json_valid(parameters) AND json_type(parameters) = 'object'),
  experiment     TEXT NOT NULL,
  material       TEXT NOT NULL,
  fidelity       TEXT NOT NULL,
  seed           INTEGER NOT NULL,
  status         TEXT NOT NULL
                 CHECK (status IN ('pending', 'running', 'done', 'failed', 'interrupted')),
  reason         TEXT,
  attempts       INTEGER NOT NULL DEFAULT 0 CHECK (attempts >= 0),
  demcal_version TEXT NOT NULL,
  git_revision   TEXT NOT NULL,
  created_at     TEXT NOT NULL,
  started_at     TEXT,
  ended_at       TEXT,
  wall_time_s    REAL CHECK (wall_time_s IS NULL OR wall_time_s >= 0),
  CHECK ((status IN ('failed', 'interrupted')) = (reason IS NOT NULL))
);
CREATE INDEX runs_by_campaign ON runs(campaign_id);
CREATE INDEX runs_by_status ON runs(status);
CREATE INDEX runs_by_material ON runs(material);

-- Membership: a campaign may reuse a run another campaign computed, so runs.campaign_id (who
-- computed it) is not enough to list a campaign's runs.
CREATE TABLE campaign_runs (
  campaign_id INTEGER NOT NULL REFERENCES campaigns(id) ON DELETE CASCADE,
  run_id      INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  PRIMARY KEY (campaign_id, run_id)
) WITHOUT ROWID;
CREATE INDEX campaign_runs_by_run ON campaign_runs(run_id);

-- Exactly one of value (a scalar) and curve (a JSON array) is set.
CREATE TABLE responses (
  run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  name   TEXT NOT NULL CHECK (name <> ''),
  value  REAL,
  curve  TEXT CHECK (curve IS NULL OR (json_valid(curve) AND json_type(curve) = 'array')),
  PRIMARY KEY (run_id, name),
  CHECK ((value IS NULL) <> (curve IS NULL))
) WITHOUT ROWID;

CREATE TABLE surrogates (
  id           INTEGER PRIMARY KEY,
  campaign_id  INTEGER NOT NULL REFERENCES campaigns(id) ON DELETE CASCADE,
  type         TEXT NOT NULL CHECK (type <> ''),
  coefficients TEXT NOT NULL CHECK (json_valid(coefficients)),
  diagnostics  TEXT NOT NULL CHECK (json_valid(diagnostics)),
  created_at   TEXT NOT NULL
);
CREATE INDEX surrogates_by_campaign ON surrogates(campaign_id);

CREATE TABLE datasets (
  id         INTEGER PRIMARY KEY,
  name       TEXT NOT NULL UNIQUE CHECK (name <> ''),
  material   TEXT NOT NULL,
  source     TEXT NOT NULL,
  content    TEXT NOT NULL CHECK (json_valid(content)),
  created_at TEXT NOT NULL
);

CREATE TABLE calibrations (
  id                  INTEGER PRIMARY KEY,
  campaign_id         INTEGER NOT NULL REFERENCES campaigns(id) ON DELETE CASCADE,
  surrogate_id        INTEGER REFERENCES surrogates(id) ON DELETE SET NULL,
  dataset_id          INTEGER REFERENCES datasets(id) ON DELETE SET NULL,
  optimiser           TEXT NOT NULL,
  optimum             TEXT NOT NULL CHECK (json_valid(optimum)),
  intervals           TEXT NOT NULL CHECK (json_valid(intervals)),
  predicted           TEXT NOT NULL CHECK (json_valid(predicted)),
  verified            TEXT CHECK (verified IS NULL OR json_valid(verified)),
  verification_run_id INTEGER REFERENCES runs(id) ON DELETE SET NULL,
  error               REAL,
  status              TEXT NOT NULL
                      CHECK (status IN ('optimised', 'verified', 'rejected', 'failed')),
  reason              TEXT,
  created_at          TEXT NOT NULL,
  updated_at          TEXT NOT NULL
);
CREATE INDEX calibrations_by_campaign ON calibrations(campaign_id);
)sql"},
    // Both columns are outside every hash: the simulator object a campaign was built from (to
    // rebuild the simulator later; the campaign's identity is its resolved configuration), and
    // the role of a run a command added to a campaign after its loop (`compare --validate`).
    {2, "campaigns.simulator, campaign_runs.role",
     R"sql(
ALTER TABLE campaigns ADD COLUMN simulator TEXT CHECK (simulator IS NULL OR json_valid(simulator));
ALTER TABLE campaign_runs ADD COLUMN role TEXT CHECK (role IS NULL OR role <> '');
)sql"},
};

struct Header {
  std::int64_t application_id = 0;
  std::int64_t user_version = 0;
  std::int64_t objects = 0; // rows of sqlite_master: tables, indexes, views, triggers
  bool has_migrations_table = false;
};

// Reading the header is the first access to the file's content, so a file that is not an SQLite
// database (random bytes, a text file) fails here with SQLITE_NOTADB -> InputError. One statement,
// hence one snapshot: read piecemeal, a store another process is creating could be seen half
// before and half after its first migration commits.
Header read_header(Connection& c) {
  Query q(c,
          "SELECT (SELECT application_id FROM pragma_application_id), "
          "(SELECT user_version FROM pragma_user_version), "
          "(SELECT count(*) FROM sqlite_master), "
          "(SELECT count(*) FROM sqlite_master WHERE type = 'table' AND "
          "name = 'schema_migrations')",
          "reading the store header");
  Header h;
  if (q.step()) {
    h.application_id = q.int64(0);
    h.user_version = q.int64(1);
    h.objects = q.int64(2);
    h.has_migrations_table = q.int64(3) > 0;
  }
  return h;
}

std::string hex32(std::int64_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08llx", static_cast<unsigned long long>(v) & 0xffffffffULL);
  return buf;
}

// Throws unless the file is an empty database or a demcal store this build can read.
void check_identity(const Connection& c, const Header& h) {
  const bool empty = h.application_id == 0 && h.user_version == 0 && h.objects == 0;
  if (empty) return;
  if (h.application_id != kApplicationId)
    throw InputError("store " + c.path() + " is an SQLite database but not a demcal store" +
                     (h.application_id != 0 ? " (application_id " + hex32(h.application_id) + ")"
                                            : std::string()));
  if (h.user_version > latest_version())
    throw InputError("store " + c.path() + " has schema version " + std::to_string(h.user_version) +
                     ", written by a newer demcal; this demcal (" + version() +
                     ") reads schema versions up to " + std::to_string(latest_version()) +
                     ". Use a newer demcal with this store.");
  if (h.user_version < 1 || !h.has_migrations_table)
    throw InputError("store " + c.path() + " is damaged: its demcal schema is incomplete");
}

void migrate(Connection& c) {
  Transaction tx(c, "migrating the store schema");
  // Re-read inside the write lock: another process may have created or migrated the store
  // between our first look and now, and a migration must never run twice.
  const Header h = read_header(c);
  check_identity(c, h);
  if (h.user_version == latest_version()) return; // the destructor ends the empty transaction
  if (h.user_version == 0)
    c.exec("PRAGMA application_id = " + std::to_string(kApplicationId),
           "marking the file as a demcal store");
  for (const Migration& m : kMigrations) {
    if (m.version <= h.user_version) continue;
    const std::string what = "applying schema migration " + std::to_string(m.version);
    c.exec(m.sql, what);
    {
      Query q(c,
              "INSERT INTO schema_migrations (version, description, applied_at, demcal_version) "
              "VALUES (?1, ?2, ?3, ?4)",
              "recording a schema migration");
      q.bind(1, std::int64_t{m.version})
          .bind(2, m.description)
          .bind(3, utc_now())
          .bind(4, version());
      q.run();
    }
    // PRAGMA takes no bound parameters; the value is an integer from the table above.
    c.exec("PRAGMA user_version = " + std::to_string(m.version), what);
  }
  tx.commit();
}

// Switching to WAL needs an exclusive lock on the file. When two processes open a new store at
// the same moment, SQLite refuses one of them at once with SQLITE_BUSY, without calling the busy
// handler (both had a shared lock; waiting could deadlock). The statement has then released its
// locks, so the refused connection retries, here, until its busy timeout is spent.
std::string switch_to_wal(Connection& c) {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + c.busy_timeout();
  for (;;) {
    sqlite3_stmt* stmt = nullptr;
    int rc = sqlite3_prepare_v2(c.handle(), "PRAGMA journal_mode = WAL", -1, &stmt, nullptr);
    std::string mode;
    if (rc == SQLITE_OK) {
      rc = sqlite3_step(stmt);
      if (rc == SQLITE_ROW) {
        if (const auto* t = sqlite3_column_text(stmt, 0)) mode = reinterpret_cast<const char*>(t);
        rc = SQLITE_OK;
      }
    }
    sqlite3_finalize(stmt);
    if (rc == SQLITE_OK) return mode;
    if ((rc & 0xff) != SQLITE_BUSY || Clock::now() >= deadline) c.fail(rc, "enabling WAL mode");
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

} // namespace

int latest_version() {
  return kMigrations[std::size(kMigrations) - 1].version;
}

int prepare(Connection& c) {
  // Identity first, before anything is written: a newer or foreign file is left untouched.
  const Header h = read_header(c);
  check_identity(c, h);
  if (c.read_only()) {
    if (h.objects == 0) throw InputError("store " + c.path() + " is empty, not a demcal store");
    if (h.user_version < latest_version())
      throw InputError("store " + c.path() + " has schema version " +
                       std::to_string(h.user_version) + "; this demcal needs version " +
                       std::to_string(latest_version()) +
                       ". Open it once with a command that writes to it to migrate it.");
    c.exec("PRAGMA foreign_keys = ON", "configuring the connection");
    return static_cast<int>(h.user_version);
  }
  {
    // WAL lets readers (a `demcal runs list` in another terminal) proceed while a campaign
    // writes. The mode is stored in the file, so it is only switched on the first open: asking
    // again would wait for the write lock behind whoever is committing.
    std::string mode;
    {
      Query current(c, "PRAGMA journal_mode", "reading the journal mode");
      if (current.step()) mode = current.text(0);
    } // reset: an unfinished statement is an open read transaction, which blocks the switch
    if (mode != "wal") {
      const std::string now = switch_to_wal(c);
      if (now != "wal")
        throw InputError("store " + c.path() + " cannot use WAL journaling (journal mode stays \"" +
                         now + "\"); WAL needs a local file system with shared memory support");
    }
  }
  // synchronous=FULL: a commit is on disk before finish_run() returns, even across a power cut.
  // A run costs minutes of simulation; an fsync per run costs nothing by comparison.
  c.exec("PRAGMA synchronous = FULL", "configuring the connection");
  c.exec("PRAGMA foreign_keys = ON", "configuring the connection");
  // Opening an up-to-date store takes no lock, so it never waits behind a running campaign.
  if (h.user_version == latest_version()) return latest_version();
  migrate(c);
  return latest_version();
}

} // namespace demcal::db::detail
