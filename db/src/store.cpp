#include "demcal/db/store.hpp"

#include <chrono>
#include <cmath>
#include <set>
#include <unordered_map>
#include <utility>

#include "claims.hpp"
#include "clock.hpp"
#include "demcal/db/hash.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "schema.hpp"
#include "sqlite.hpp"

namespace demcal::db {

using detail::Connection;
using detail::Query;
using detail::Snapshot;
using detail::Transaction;
using detail::utc_now;
using json = nlohmann::json;

int latest_schema_version() {
  return detail::latest_version();
}

struct Store::Impl {
  Impl(const std::string& path, OpenMode mode, StoreOptions options)
      : conn(path, mode == OpenMode::read_only, options.busy_timeout),
        version(detail::prepare(conn)) {
    // After prepare(): a file refused as foreign, corrupt or too new gets no lock file beside it.
    if (mode == OpenMode::read_write) locks = std::make_unique<detail::ClaimLocks>(path);
  }
  ~Impl() {
    // Runs still claimed here are abandoned with this connection (their locks go with it): they
    // are no longer this process's to mark interrupted when it is stopped.
    for (const auto& [id, start] : claims)
      detail::unregister_claim(conn.path(), id);
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  Connection conn;
  int version;
  // Start of each run claimed through this connection, on the monotonic clock, so that wall times
  // do not jump with clock adjustments. A run finished by another connection than the one that
  // claimed it falls back to the difference of the stored timestamps.
  std::unordered_map<std::int64_t, std::chrono::steady_clock::time_point> claims;
  // The live-connection locks of the runs claimed and the campaigns held here (claims.hpp); null
  // for a read-only connection, which never claims.
  std::unique_ptr<detail::ClaimLocks> locks;
  std::set<std::int64_t> campaigns_held;

  /// After the transaction that ended a run (done, failed, interrupted) committed: the run is no
  /// longer this connection's. Harmless for a run it never claimed.
  void end_claim(RunId id) {
    claims.erase(id.value);
    if (locks) locks->unlock_run(id.value);
    detail::unregister_claim(conn.path(), id.value);
  }

  std::optional<double> measured_wall_time(RunId id) const {
    auto it = claims.find(id.value);
    if (it == claims.end()) return std::nullopt;
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - it->second).count();
  }
};

namespace {

json parse_column(const Connection& c, const std::string& text, const char* column) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    // The CHECK (json_valid(...)) constraints make this unreachable through demcal; a row edited
    // by hand with the constraint bypassed (or a damaged page) can still get here.
    throw StoreError("store " + c.path() + ": column " + column + " holds invalid JSON (" +
                     e.what() + ")");
  }
}

template <class E>
E parse_status_column(const Connection& c, const std::string& word, std::optional<E> parsed,
                      const char* table) {
  if (!parsed)
    throw StoreError("store " + c.path() + ": unknown status \"" + word + "\" in table " + table);
  return *parsed;
}

void require_finite_json(const json& j, const std::string& what) {
  if (j.is_number_float() && !std::isfinite(j.get<double>()))
    throw InvariantError(what + " contains a non-finite number");
  if (j.is_structured())
    for (const auto& e : j)
      require_finite_json(e, what);
}

void check_spec(const RunSpec& spec) {
  DEMCAL_ASSERT(spec.parameters.is_object(), "RunSpec::parameters must be a JSON object");
  DEMCAL_ASSERT(!spec.experiment_kind.empty(), "RunSpec::experiment_kind is empty");
  DEMCAL_ASSERT(!spec.material.empty(), "RunSpec::material is empty");
  DEMCAL_ASSERT(!spec.fidelity.empty(), "RunSpec::fidelity is empty");
}

void require_campaign(Connection& c, CampaignId id) {
  Query q(c, "SELECT 1 FROM campaigns WHERE id = ?1", "looking up a campaign");
  q.bind(1, id.value);
  if (!q.step())
    throw InvariantError("no campaign with id " + std::to_string(id.value) + " in store " +
                         c.path());
}

void link_run(Connection& c, CampaignId campaign, RunId run) {
  require_campaign(c, campaign);
  Query q(c, "INSERT OR IGNORE INTO campaign_runs (campaign_id, run_id) VALUES (?1, ?2)",
          "linking a run to its campaign");
  q.bind(1, campaign.value).bind(2, run.value);
  q.run();
}

// ---- runs ---------------------------------------------------------------------------------------

constexpr const char* kRunColumns =
    "SELECT r.id, r.campaign_id, c.name, r.config_hash, r.config, r.parameters, r.experiment, "
    "r.material, r.fidelity, r.seed, r.status, r.reason, r.attempts, r.demcal_version, "
    "r.git_revision, r.created_at, r.started_at, r.ended_at, r.wall_time_s "
    "FROM runs r LEFT JOIN campaigns c ON c.id = r.campaign_id ";

RunRecord read_run(const Connection& c, const Query& q) {
  RunRecord r;
  r.id = RunId{q.int64(0)};
  if (auto cid = q.opt_int64(1)) r.campaign = CampaignId{*cid};
  r.campaign_name = q.text(2);
  r.config_hash = q.text(3);
  r.config = parse_column(c, q.text(4), "runs.config");
  r.parameters = parse_column(c, q.text(5), "runs.parameters");
  r.experiment_kind = q.text(6);
  r.material = q.text(7);
  r.fidelity = q.text(8);
  r.seed = q.int64(9);
  const std::string status = q.text(10);
  r.status = parse_status_column(c, status, parse_run_status(status), "runs");
  r.reason = q.text(11);
  r.attempts = static_cast<int>(q.int64(12));
  r.demcal_version = q.text(13);
  r.git_revision = q.text(14);
  r.created_at = q.text(15);
  r.started_at = q.text(16);
  r.ended_at = q.text(17);
  r.wall_time_s = q.opt_real(18);
  return r;
}

std::vector<Response> load_responses(Connection& c, RunId id) {
  Query q(c, "SELECT name, value, curve FROM responses WHERE run_id = ?1 ORDER BY name",
          "reading responses");
  q.bind(1, id.value);
  std::vector<Response> out;
  while (q.step()) {
    if (q.is_null(2))
      out.push_back(Response::scalar(q.text(0), q.real(1)));
    else
      out.push_back(Response::curve_of(q.text(0), parse_column(c, q.text(2), "responses.curve")));
  }
  return out;
}

struct ExistingRun {
  RunId id;
  RunStatus status;
  int attempts;
};

std::optional<ExistingRun> find_by_hash(Connection& c, const std::string& hash,
                                        const std::string& canonical) {
  Query q(c, "SELECT id, status, attempts, config FROM runs WHERE config_hash = ?1",
          "looking up a run by configuration hash");
  q.bind(1, hash);
  if (!q.step()) return std::nullopt;
  // The stored configuration is the canonical text that was hashed, so equality is exact. A
  // mismatch means a SHA-256 collision or a hand-edited row; serving that row would hand one
  // configuration the result of another.
  if (q.text(3) != canonical)
    throw InvariantError("store " + c.path() + ": run " + std::to_string(q.int64(0)) +
                         " has configuration hash " + hash +
                         " but a different stored configuration");
  const std::string status = q.text(1);
  return ExistingRun{RunId{q.int64(0)},
                     parse_status_column(c, status, parse_run_status(status), "runs"),
                     static_cast<int>(q.int64(2))};
}

RunId insert_run(Connection& c, const RunSpec& spec, std::optional<CampaignId> campaign,
                 const std::string& hash, const std::string& canonical, RunStatus status,
                 const std::string& now) {
  const bool started = status == RunStatus::running;
  Query q(c,
          "INSERT INTO runs (campaign_id, config_hash, config, parameters, experiment, material, "
          "fidelity, seed, status, attempts, demcal_version, git_revision, created_at, started_at) "
          "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14)",
          "inserting a run");
  if (campaign)
    q.bind(1, campaign->value);
  else
    q.bind_null(1);
  q.bind(2, hash).bind(3, canonical).bind(4, canonical_json(spec.parameters));
  q.bind(5, spec.experiment_kind).bind(6, spec.material).bind(7, spec.fidelity);
  q.bind(8, spec.seed).bind(9, to_string(status)).bind(10, std::int64_t{started ? 1 : 0});
  q.bind(11, version()).bind(12, git_revision()).bind(13, now);
  if (started)
    q.bind(14, now);
  else
    q.bind_null(14);
  q.run();
  return RunId{sqlite3_last_insert_rowid(c.handle())};
}

RunStatus current_status(Connection& c, RunId id) {
  Query q(c, "SELECT status FROM runs WHERE id = ?1", "reading a run's status");
  q.bind(1, id.value);
  if (!q.step())
    throw InvariantError("no run with id " + std::to_string(id.value) + " in store " + c.path());
  const std::string status = q.text(0);
  return parse_status_column(c, status, parse_run_status(status), "runs");
}

// A run ends (done or failed) only from running, or from interrupted when the process that was
// thought dead delivers its result after all: the work is valid either way.
void require_ending(Connection& c, RunId id, const char* verb) {
  const RunStatus s = current_status(c, id);
  if (s != RunStatus::running && s != RunStatus::interrupted)
    throw InvariantError(std::string("cannot ") + verb + " run " + std::to_string(id.value) +
                         " in store " + c.path() + ": it is " + to_string(s) + ", not running");
}

// Sets the end of a run. The fallback wall time uses the stored start, clamped at zero in case
// the wall clock stepped back between the two timestamps.
constexpr const char* kEndRunSql =
    "UPDATE runs SET status = ?2, reason = ?3, ended_at = ?4, "
    "wall_time_s = coalesce(?5, max(0.0, (julianday(?4) - julianday(started_at)) * 86400.0)) "
    "WHERE id = ?1";

// ---- campaigns ----------------------------------------------------------------------------------

constexpr const char* kCampaignColumns =
    "SELECT id, name, design, factors, fidelity, seeds, config, config_hash, status, created_at, "
    "updated_at, simulator FROM campaigns ";

CampaignRecord read_campaign(const Connection& c, const Query& q) {
  CampaignRecord r;
  r.id = CampaignId{q.int64(0)};
  r.name = q.text(1);
  r.design = q.text(2);
  r.factors = parse_column(c, q.text(3), "campaigns.factors");
  r.fidelity = q.text(4);
  const json seeds = parse_column(c, q.text(5), "campaigns.seeds");
  for (const auto& s : seeds) {
    if (!s.is_number_integer())
      throw StoreError("store " + c.path() + ": campaigns.seeds holds a non-integer seed");
    r.seeds.push_back(s.get<std::int64_t>());
  }
  r.config = parse_column(c, q.text(6), "campaigns.config");
  r.config_hash = q.text(7);
  const std::string status = q.text(8);
  r.status = parse_status_column(c, status, parse_campaign_status(status), "campaigns");
  r.created_at = q.text(9);
  r.updated_at = q.text(10);
  if (!q.is_null(11)) r.simulator = parse_column(c, q.text(11), "campaigns.simulator");
  return r;
}

json campaign_identity(const CampaignSpec& spec) {
  return json{{"design", spec.design},
              {"factors", spec.factors},
              {"fidelity", spec.fidelity},
              {"seeds", spec.seeds},
              {"config", spec.config}};
}

// ---- surrogates, datasets, calibrations ---------------------------------------------------------

// Results (surrogate coefficients, diagnostics, calibration values) are stored with dump(): JSON
// has no NaN, so a non-finite diagnostic such as an undefined R^2 is stored as null rather than
// aborting the calibration. Identity-bearing JSON (configurations, datasets) uses canonical_json,
// which refuses non-finite numbers.
std::string dump_result(const json& j) {
  return j.dump();
}

constexpr const char* kSurrogateColumns =
    "SELECT id, campaign_id, type, coefficients, diagnostics, created_at FROM surrogates ";

SurrogateRecord read_surrogate(const Connection& c, const Query& q) {
  SurrogateRecord r;
  r.id = SurrogateId{q.int64(0)};
  r.campaign = CampaignId{q.int64(1)};
  r.type = q.text(2);
  r.coefficients = parse_column(c, q.text(3), "surrogates.coefficients");
  r.diagnostics = parse_column(c, q.text(4), "surrogates.diagnostics");
  r.created_at = q.text(5);
  return r;
}

constexpr const char* kDatasetColumns =
    "SELECT id, name, material, source, content, created_at FROM datasets ";

DatasetRecord read_dataset(const Connection& c, const Query& q) {
  DatasetRecord r;
  r.id = DatasetId{q.int64(0)};
  r.name = q.text(1);
  r.material = q.text(2);
  r.source = q.text(3);
  r.content = parse_column(c, q.text(4), "datasets.content");
  r.created_at = q.text(5);
  return r;
}

constexpr const char* kCalibrationColumns =
    "SELECT id, campaign_id, surrogate_id, dataset_id, optimiser, optimum, intervals, predicted, "
    "verified, verification_run_id, error, status, reason, created_at, updated_at "
    "FROM calibrations ";

CalibrationRecord read_calibration(const Connection& c, const Query& q) {
  CalibrationRecord r;
  r.id = CalibrationId{q.int64(0)};
  r.campaign = CampaignId{q.int64(1)};
  if (auto v = q.opt_int64(2)) r.surrogate = SurrogateId{*v};
  if (auto v = q.opt_int64(3)) r.dataset = DatasetId{*v};
  r.optimiser = q.text(4);
  r.optimum = parse_column(c, q.text(5), "calibrations.optimum");
  r.intervals = parse_column(c, q.text(6), "calibrations.intervals");
  r.predicted = parse_column(c, q.text(7), "calibrations.predicted");
  if (!q.is_null(8)) r.verified = parse_column(c, q.text(8), "calibrations.verified");
  if (auto v = q.opt_int64(9)) r.verification_run = RunId{*v};
  r.error = q.opt_real(10);
  const std::string status = q.text(11);
  r.status = parse_status_column(c, status, parse_calibration_status(status), "calibrations");
  r.reason = q.text(12);
  r.created_at = q.text(13);
  r.updated_at = q.text(14);
  return r;
}

// The statement text for a reader that appends a WHERE clause to a column list. Built once per
// call site (function-local static) so that the statement cache sees one stable string.
std::string sql(const char* columns, const char* rest) {
  return std::string(columns) + rest;
}

} // namespace

// ---- life cycle ---------------------------------------------------------------------------------

Store::Store(const std::string& path, OpenMode mode, StoreOptions options)
    : impl_(std::make_unique<Impl>(path, mode, options)) {}
Store::~Store() = default;
Store::Store(Store&&) noexcept = default;
Store& Store::operator=(Store&&) noexcept = default;

Store::Impl& Store::impl() const {
  DEMCAL_ASSERT(impl_ != nullptr, "use of a moved-from Store");
  return *impl_;
}

const std::string& Store::path() const {
  return impl().conn.path();
}
int Store::schema_version() const {
  return impl().version;
}

// ---- campaigns ----------------------------------------------------------------------------------

CampaignId Store::open_campaign(const CampaignSpec& spec) {
  auto& c = impl().conn;
  if (spec.name.empty()) throw InputError("a campaign needs a non-empty name");
  const std::string hash = canonical_hash(campaign_identity(spec));
  Transaction tx(c, "opening a campaign");
  std::optional<CampaignId> existing;
  bool has_simulator = false;
  {
    Query q(c, "SELECT id, config_hash, simulator IS NOT NULL FROM campaigns WHERE name = ?1",
            "looking up a campaign");
    q.bind(1, spec.name);
    if (q.step()) {
      if (q.text(1) != hash)
        throw InputError("campaign \"" + spec.name + "\" already exists in store " + c.path() +
                         " with a different configuration; give the new campaign another name");
      existing = CampaignId{q.int64(0)};
      has_simulator = q.int64(2) != 0;
    }
  }
  if (existing) {
    // Nothing else is written: a campaign stored before the simulator column existed gets its
    // simulator object once; a stored one is kept (any object giving this configuration will do).
    if (has_simulator || spec.simulator.is_null()) return *existing; // the transaction rolls back
    Query q(c, "UPDATE campaigns SET simulator = ?2 WHERE id = ?1",
            "storing a campaign's simulator");
    q.bind(1, existing->value).bind(2, canonical_json(spec.simulator));
    q.run();
    tx.commit();
    return *existing;
  }
  const std::string now = utc_now();
  Query q(c,
          "INSERT INTO campaigns (name, design, factors, fidelity, seeds, config, config_hash, "
          "status, created_at, updated_at, simulator) "
          "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, 'running', ?8, ?8, ?9)",
          "inserting a campaign");
  q.bind(1, spec.name).bind(2, spec.design).bind(3, canonical_json(spec.factors));
  q.bind(4, spec.fidelity).bind(5, canonical_json(json(spec.seeds)));
  q.bind(6, canonical_json(spec.config)).bind(7, hash).bind(8, now);
  if (spec.simulator.is_null())
    q.bind_null(9);
  else
    q.bind(9, canonical_json(spec.simulator));
  q.run();
  const CampaignId id{sqlite3_last_insert_rowid(c.handle())};
  tx.commit();
  return id;
}

void Store::set_campaign_status(CampaignId id, CampaignStatus status) {
  auto& c = impl().conn;
  Transaction tx(c, "setting a campaign's status");
  {
    Query q(c, "UPDATE campaigns SET status = ?2, updated_at = ?3 WHERE id = ?1",
            "setting a campaign's status");
    q.bind(1, id.value).bind(2, to_string(status)).bind(3, utc_now());
    q.run();
  }
  if (c.changes() == 0)
    throw InvariantError("no campaign with id " + std::to_string(id.value) + " in store " +
                         c.path());
  tx.commit();
}

std::optional<CampaignRecord> Store::campaign(CampaignId id) const {
  auto& c = impl().conn;
  static const std::string s = sql(kCampaignColumns, "WHERE id = ?1");
  Query q(c, s.c_str(), "reading a campaign");
  q.bind(1, id.value);
  if (!q.step()) return std::nullopt;
  return read_campaign(c, q);
}

std::optional<CampaignRecord> Store::find_campaign(std::string_view name) const {
  auto& c = impl().conn;
  static const std::string s = sql(kCampaignColumns, "WHERE name = ?1");
  Query q(c, s.c_str(), "reading a campaign");
  q.bind(1, name);
  if (!q.step()) return std::nullopt;
  return read_campaign(c, q);
}

std::vector<CampaignRecord> Store::campaigns() const {
  auto& c = impl().conn;
  static const std::string s = sql(kCampaignColumns, "ORDER BY id");
  Query q(c, s.c_str(), "listing campaigns");
  std::vector<CampaignRecord> out;
  while (q.step())
    out.push_back(read_campaign(c, q));
  return out;
}

RunCounts Store::run_counts(CampaignId id) const {
  auto& c = impl().conn;
  Query q(c,
          "SELECT r.status, count(*) FROM runs r JOIN campaign_runs m ON m.run_id = r.id "
          "WHERE m.campaign_id = ?1 GROUP BY r.status",
          "counting a campaign's runs");
  q.bind(1, id.value);
  RunCounts n;
  while (q.step()) {
    const std::string word = q.text(0);
    const std::int64_t k = q.int64(1);
    switch (parse_status_column(c, word, parse_run_status(word), "runs")) {
    case RunStatus::pending:
      n.pending = k;
      break;
    case RunStatus::running:
      n.running = k;
      break;
    case RunStatus::done:
      n.done = k;
      break;
    case RunStatus::failed:
      n.failed = k;
      break;
    case RunStatus::interrupted:
      n.interrupted = k;
      break;
    }
  }
  return n;
}

// ---- runs ---------------------------------------------------------------------------------------

RunId Store::plan_run(const RunSpec& spec, std::optional<CampaignId> campaign) {
  auto& c = impl().conn;
  check_spec(spec);
  const std::string canonical = canonical_json(spec.config());
  const std::string hash = sha256_hex(canonical);
  Transaction tx(c, "planning a run");
  if (campaign) require_campaign(c, *campaign);
  const auto existing = find_by_hash(c, hash, canonical);
  const RunId id =
      existing ? existing->id
               : insert_run(c, spec, campaign, hash, canonical, RunStatus::pending, utc_now());
  if (campaign) link_run(c, *campaign, id);
  tx.commit();
  return id;
}

RunClaim Store::begin_run(const RunSpec& spec, std::optional<CampaignId> campaign,
                          BeginOptions options) {
  auto& self = impl();
  auto& c = self.conn;
  check_spec(spec);
  const std::string canonical = canonical_json(spec.config());
  const std::string hash = sha256_hex(canonical);
  const std::string now = utc_now();

  Transaction tx(c, "claiming a run");
  if (campaign) require_campaign(c, *campaign);
  RunClaim claim;
  const auto existing = find_by_hash(c, hash, canonical);
  if (!existing) {
    claim = {insert_run(c, spec, campaign, hash, canonical, RunStatus::running, now),
             ClaimOutcome::claimed, RunStatus::running, 1};
  } else if (existing->status == RunStatus::done ||
             (existing->status == RunStatus::failed && !options.retry_failed)) {
    claim = {existing->id, ClaimOutcome::stored, existing->status, existing->attempts};
  } else if (existing->status == RunStatus::running) {
    claim = {existing->id, ClaimOutcome::busy, existing->status, existing->attempts};
  } else {
    // pending, interrupted, or failed with retry: the same row is run again, so a resumed
    // campaign never duplicates a run. It records the code version of this attempt.
    {
      Query q(c,
              "UPDATE runs SET status = 'running', reason = NULL, attempts = attempts + 1, "
              "demcal_version = ?2, git_revision = ?3, started_at = ?4, ended_at = NULL, "
              "wall_time_s = NULL WHERE id = ?1",
              "restarting a run");
      q.bind(1, existing->id.value).bind(2, version()).bind(3, git_revision()).bind(4, now);
      q.run();
    }
    {
      // Only done runs have responses; this keeps a retried failure from mixing attempts even if
      // a row was edited by hand.
      Query q(c, "DELETE FROM responses WHERE run_id = ?1", "clearing a restarted run");
      q.bind(1, existing->id.value);
      q.run();
    }
    claim = {existing->id, ClaimOutcome::claimed, RunStatus::running, existing->attempts + 1};
  }
  // The run's lock is taken before the row commits as running, so that no other connection ever
  // sees it running and unlocked (abandoned) while this one computes it.
  if (claim.outcome == ClaimOutcome::claimed && self.locks &&
      !self.locks->lock_run(claim.id.value)) {
    // The connection that ended this run a moment ago has committed but not yet dropped its
    // lock (claims.hpp). The transaction rolls back; the caller asks again, as for a busy run.
    if (!existing) return {RunId{}, ClaimOutcome::busy, RunStatus::pending, 0};
    return {existing->id, ClaimOutcome::busy, existing->status, existing->attempts};
  }
  if (campaign) link_run(c, *campaign, claim.id);
  const bool claimed = claim.outcome == ClaimOutcome::claimed;
  if (claimed && !detail::register_claim(c.path(), claim.id.value)) {
    // The process is stopping (interrupt_claimed_runs): a run claimed now would be left running
    // with nobody to compute it or to mark it interrupted. Nothing is written, and this thread
    // holds no lock of the store while the process exits.
    if (self.locks) self.locks->unlock_run(claim.id.value);
    tx.rollback();
    detail::wait_for_exit();
  }
  try {
    tx.commit();
  } catch (...) {
    if (claimed) {
      if (self.locks) self.locks->unlock_run(claim.id.value);
      detail::unregister_claim(c.path(), claim.id.value);
    }
    throw;
  }
  if (claimed) self.claims[claim.id.value] = std::chrono::steady_clock::now();
  return claim;
}

void Store::finish_run(RunId id, const std::vector<Response>& responses) {
  auto& self = impl();
  auto& c = self.conn;
  for (const auto& r : responses) {
    DEMCAL_ASSERT(!r.name.empty(), "a response has an empty name");
    if (r.is_curve()) {
      DEMCAL_ASSERT(r.curve.is_array(),
                    "response \"" + r.name + "\": a curve must be a JSON array");
      require_finite_json(r.curve, "curve response \"" + r.name + "\"");
    } else if (!std::isfinite(r.value)) {
      // A NaN result is a numerical failure of the run: fail_run() records it with a reason.
      throw InvariantError("response \"" + r.name + "\" of run " + std::to_string(id.value) +
                           " is not finite; record the run with fail_run() instead");
    }
  }
  const std::optional<double> wall = self.measured_wall_time(id);
  Transaction tx(c, "finishing a run");
  require_ending(c, id, "finish");
  {
    Query q(c, kEndRunSql, "finishing a run");
    q.bind(1, id.value).bind(2, to_string(RunStatus::done)).bind_null(3).bind(4, utc_now());
    q.bind(5, wall);
    q.run();
  }
  {
    Query q(c, "INSERT INTO responses (run_id, name, value, curve) VALUES (?1, ?2, ?3, ?4)",
            "storing a response");
    for (const auto& r : responses) {
      q.bind(1, id.value).bind(2, r.name);
      if (r.is_curve())
        q.bind_null(3).bind(4, r.curve.dump());
      else
        q.bind(3, r.value).bind_null(4);
      q.run();
      q.reset(); // rearm the statement for the next response; every parameter is rebound
    }
  }
  tx.commit();
  self.end_claim(id);
}

void Store::fail_run(RunId id, const std::string& reason) {
  auto& self = impl();
  auto& c = self.conn;
  DEMCAL_ASSERT(!reason.empty(), "a failed run needs a reason");
  const std::optional<double> wall = self.measured_wall_time(id);
  Transaction tx(c, "recording a failed run");
  require_ending(c, id, "fail");
  {
    Query q(c, kEndRunSql, "recording a failed run");
    q.bind(1, id.value).bind(2, to_string(RunStatus::failed)).bind(3, reason).bind(4, utc_now());
    q.bind(5, wall);
    q.run();
  }
  tx.commit();
  self.end_claim(id);
}

void Store::mark_interrupted(RunId id, const std::string& reason) {
  auto& self = impl();
  auto& c = self.conn;
  DEMCAL_ASSERT(!reason.empty(), "an interrupted run needs a reason");
  Transaction tx(c, "marking a run interrupted");
  const RunStatus s = current_status(c, id);
  if (s != RunStatus::running)
    throw InvariantError("cannot mark run " + std::to_string(id.value) + " in store " + c.path() +
                         " interrupted: it is " + to_string(s) + ", not running");
  {
    Query q(c, "UPDATE runs SET status = 'interrupted', reason = ?2 WHERE id = ?1",
            "marking a run interrupted");
    q.bind(1, id.value).bind(2, reason);
    q.run();
  }
  tx.commit();
  self.end_claim(id);
}

namespace {

void set_interrupted(Connection& c, RunId id, const std::string& reason) {
  Query q(c, "UPDATE runs SET status = 'interrupted', reason = ?2 WHERE id = ?1",
          "marking a run interrupted");
  q.bind(1, id.value).bind(2, reason);
  q.run();
}

} // namespace

std::size_t Store::mark_interrupted(std::optional<CampaignId> campaign, const std::string& reason) {
  auto& self = impl();
  auto& c = self.conn;
  DEMCAL_ASSERT(!reason.empty(), "interrupted runs need a reason");
  Transaction tx(c, "marking abandoned runs interrupted");
  std::vector<RunId> running;
  {
    Query q(c,
            "SELECT id FROM runs WHERE status = 'running' AND "
            "(?1 IS NULL OR id IN (SELECT run_id FROM campaign_runs WHERE campaign_id = ?1)) "
            "ORDER BY id",
            "finding abandoned runs");
    if (campaign)
      q.bind(1, campaign->value);
    else
      q.bind_null(1);
    while (q.step())
      running.push_back(RunId{q.int64(0)});
  }
  std::vector<RunId> marked;
  for (const RunId id : running) {
    // Looked at inside the write transaction: no connection can claim or end a run meanwhile.
    if (self.locks && self.locks->run_held_elsewhere(id.value)) continue; // a live process has it
    set_interrupted(c, id, reason);
    marked.push_back(id);
  }
  tx.commit();
  for (const RunId id : marked)
    self.end_claim(id);
  return marked.size();
}

bool Store::mark_abandoned(RunId id, const std::string& reason) {
  auto& self = impl();
  auto& c = self.conn;
  DEMCAL_ASSERT(!reason.empty(), "an interrupted run needs a reason");
  Transaction tx(c, "marking an abandoned run interrupted");
  {
    Query q(c, "SELECT status FROM runs WHERE id = ?1", "reading a run's status");
    q.bind(1, id.value);
    if (!q.step() || q.text(0) != to_string(RunStatus::running)) return false;
  }
  if (self.locks && self.locks->run_held_elsewhere(id.value)) return false;
  set_interrupted(c, id, reason);
  tx.commit();
  self.end_claim(id);
  return true;
}

bool Store::hold_campaign(CampaignId id) {
  auto& self = impl();
  if (!self.locks)
    throw InvariantError("store " + self.conn.path() +
                         " was opened read-only: it cannot hold a campaign");
  if (self.campaigns_held.count(id.value)) return true;
  if (!self.locks->lock_campaign(id.value)) return false;
  self.campaigns_held.insert(id.value);
  return true;
}

void Store::release_campaign(CampaignId id) {
  auto& self = impl();
  if (self.campaigns_held.erase(id.value) && self.locks) self.locks->unlock_campaign(id.value);
}

std::map<std::string, std::size_t> interrupt_claimed_runs(const std::string& reason) {
  std::map<std::string, std::size_t> marked;
  for (const auto& [path, ids] : detail::stop_claims()) {
    try {
      // A connection of its own: the one that claimed the runs belongs to another thread, which
      // may be in the middle of a transaction. A short wait: the process is about to exit.
      Store s(path, OpenMode::read_write, {.busy_timeout = std::chrono::milliseconds(5000)});
      for (const std::int64_t id : ids) {
        try {
          s.mark_interrupted(RunId{id}, reason);
          ++marked[path];
        } catch (const InvariantError&) {
          // It ended (done or failed) between the copy of the registry and now: nothing to mark.
        }
      }
    } catch (const std::exception&) {
      // The store cannot be written right now (locked, disk full): its rows stay `running`, and
      // the next run of the campaign marks them interrupted, as after a SIGKILL.
    }
  }
  return marked;
}

std::optional<RunRecord> Store::find_done_run(std::string_view config_hash) const {
  auto& c = impl().conn;
  static const std::string s = sql(kRunColumns, "WHERE r.config_hash = ?1 AND r.status = 'done'");
  Snapshot snap(c, "looking up a done run");
  std::optional<RunRecord> r;
  {
    Query q(c, s.c_str(), "looking up a done run");
    q.bind(1, config_hash);
    if (!q.step()) return std::nullopt;
    r = read_run(c, q);
  }
  r->responses = load_responses(c, r->id);
  return r;
}

std::optional<RunRecord> Store::run(RunId id) const {
  auto& c = impl().conn;
  static const std::string s = sql(kRunColumns, "WHERE r.id = ?1");
  Snapshot snap(c, "reading a run");
  std::optional<RunRecord> r;
  {
    Query q(c, s.c_str(), "reading a run");
    q.bind(1, id.value);
    if (!q.step()) return std::nullopt;
    r = read_run(c, q);
  }
  r->responses = load_responses(c, r->id);
  return r;
}

void Store::set_run_role(CampaignId campaign, RunId run, const std::string& role) {
  DEMCAL_ASSERT(!role.empty(), "a run role must not be empty");
  auto& c = impl().conn;
  Transaction tx(c, "recording a run's role");
  {
    Query q(c, "SELECT 1 FROM campaign_runs WHERE campaign_id = ?1 AND run_id = ?2",
            "looking up a campaign's run");
    q.bind(1, campaign.value).bind(2, run.value);
    if (!q.step())
      throw InvariantError("run " + std::to_string(run.value) + " is not a run of campaign " +
                           std::to_string(campaign.value) + " in store " + c.path());
  }
  {
    Query q(c,
            "UPDATE campaign_runs SET role = ?3 WHERE campaign_id = ?1 AND run_id = ?2 AND "
            "role IS NULL",
            "recording a run's role");
    q.bind(1, campaign.value).bind(2, run.value).bind(3, role);
    q.run();
  }
  tx.commit();
}

std::map<RunId, std::string> Store::run_roles(CampaignId campaign) const {
  auto& c = impl().conn;
  Query q(c,
          "SELECT run_id, role FROM campaign_runs WHERE campaign_id = ?1 AND role IS NOT NULL "
          "ORDER BY run_id",
          "reading a campaign's run roles");
  q.bind(1, campaign.value);
  std::map<RunId, std::string> out;
  while (q.step())
    out[RunId{q.int64(0)}] = q.text(1);
  return out;
}

std::vector<RunRecord> Store::runs(const RunFilter& filter, bool with_responses) const {
  auto& c = impl().conn;
  static const std::string s =
      sql(kRunColumns,
          "WHERE (?1 IS NULL OR r.material = ?1) AND (?2 IS NULL OR r.status = ?2) AND "
          "(?3 IS NULL OR r.id IN (SELECT run_id FROM campaign_runs WHERE campaign_id = ?3)) "
          "ORDER BY r.id");
  Snapshot snap(c, "listing runs");
  std::vector<RunRecord> out;
  {
    Query q(c, s.c_str(), "listing runs");
    q.bind(1, filter.material);
    if (filter.status)
      q.bind(2, to_string(*filter.status));
    else
      q.bind_null(2);
    if (filter.campaign)
      q.bind(3, filter.campaign->value);
    else
      q.bind_null(3);
    while (q.step())
      out.push_back(read_run(c, q));
  }
  // Responses are read after the listing statement is reset (one statement use at a time), in
  // the same snapshot, so they match the statuses just read.
  if (with_responses)
    for (auto& r : out)
      r.responses = load_responses(c, r.id);
  return out;
}

std::vector<Response> Store::responses(RunId id) const {
  return load_responses(impl().conn, id);
}

// ---- surrogates ---------------------------------------------------------------------------------

SurrogateId Store::add_surrogate(const SurrogateSpec& spec) {
  auto& c = impl().conn;
  DEMCAL_ASSERT(!spec.type.empty(), "a surrogate needs a type");
  Transaction tx(c, "storing a surrogate");
  require_campaign(c, spec.campaign);
  {
    Query q(c,
            "INSERT INTO surrogates (campaign_id, type, coefficients, diagnostics, created_at) "
            "VALUES (?1, ?2, ?3, ?4, ?5)",
            "storing a surrogate");
    q.bind(1, spec.campaign.value).bind(2, spec.type).bind(3, dump_result(spec.coefficients));
    q.bind(4, dump_result(spec.diagnostics)).bind(5, utc_now());
    q.run();
  }
  const SurrogateId id{sqlite3_last_insert_rowid(c.handle())};
  tx.commit();
  return id;
}

std::optional<SurrogateRecord> Store::surrogate(SurrogateId id) const {
  auto& c = impl().conn;
  static const std::string s = sql(kSurrogateColumns, "WHERE id = ?1");
  Query q(c, s.c_str(), "reading a surrogate");
  q.bind(1, id.value);
  if (!q.step()) return std::nullopt;
  return read_surrogate(c, q);
}

std::vector<SurrogateRecord> Store::surrogates(CampaignId campaign) const {
  auto& c = impl().conn;
  static const std::string s = sql(kSurrogateColumns, "WHERE campaign_id = ?1 ORDER BY id");
  Query q(c, s.c_str(), "listing surrogates");
  q.bind(1, campaign.value);
  std::vector<SurrogateRecord> out;
  while (q.step())
    out.push_back(read_surrogate(c, q));
  return out;
}

// ---- datasets -----------------------------------------------------------------------------------

DatasetId Store::put_dataset(const DatasetSpec& spec) {
  auto& c = impl().conn;
  if (spec.name.empty()) throw InputError("a dataset needs a non-empty name");
  const std::string content = canonical_json(spec.content);
  Transaction tx(c, "storing a dataset");
  {
    Query q(c, "SELECT id, material, source, content FROM datasets WHERE name = ?1",
            "looking up a dataset");
    q.bind(1, spec.name);
    if (q.step()) {
      if (q.text(1) != spec.material || q.text(2) != spec.source || q.text(3) != content)
        throw InputError("dataset \"" + spec.name + "\" already exists in store " + c.path() +
                         " with different content; store the new data under another name");
      return DatasetId{q.int64(0)}; // identical: nothing written
    }
  }
  {
    Query q(c,
            "INSERT INTO datasets (name, material, source, content, created_at) "
            "VALUES (?1, ?2, ?3, ?4, ?5)",
            "storing a dataset");
    q.bind(1, spec.name).bind(2, spec.material).bind(3, spec.source).bind(4, content);
    q.bind(5, utc_now());
    q.run();
  }
  const DatasetId id{sqlite3_last_insert_rowid(c.handle())};
  tx.commit();
  return id;
}

std::optional<DatasetRecord> Store::dataset(DatasetId id) const {
  auto& c = impl().conn;
  static const std::string s = sql(kDatasetColumns, "WHERE id = ?1");
  Query q(c, s.c_str(), "reading a dataset");
  q.bind(1, id.value);
  if (!q.step()) return std::nullopt;
  return read_dataset(c, q);
}

std::optional<DatasetRecord> Store::find_dataset(std::string_view name) const {
  auto& c = impl().conn;
  static const std::string s = sql(kDatasetColumns, "WHERE name = ?1");
  Query q(c, s.c_str(), "reading a dataset");
  q.bind(1, name);
  if (!q.step()) return std::nullopt;
  return read_dataset(c, q);
}

std::vector<DatasetRecord> Store::datasets() const {
  auto& c = impl().conn;
  static const std::string s = sql(kDatasetColumns, "ORDER BY id");
  Query q(c, s.c_str(), "listing datasets");
  std::vector<DatasetRecord> out;
  while (q.step())
    out.push_back(read_dataset(c, q));
  return out;
}

// ---- calibrations -------------------------------------------------------------------------------

CalibrationId Store::add_calibration(const CalibrationSpec& spec) {
  auto& c = impl().conn;
  DEMCAL_ASSERT(!spec.optimiser.empty(), "a calibration needs the optimiser's name");
  DEMCAL_ASSERT(spec.status != CalibrationStatus::failed || !spec.reason.empty(),
                "a failed calibration needs a reason");
  Transaction tx(c, "storing a calibration");
  require_campaign(c, spec.campaign);
  {
    Query q(c,
            "INSERT INTO calibrations (campaign_id, surrogate_id, dataset_id, optimiser, optimum, "
            "intervals, predicted, status, reason, created_at, updated_at) "
            "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?10)",
            "storing a calibration");
    q.bind(1, spec.campaign.value);
    if (spec.surrogate)
      q.bind(2, spec.surrogate->value);
    else
      q.bind_null(2);
    if (spec.dataset)
      q.bind(3, spec.dataset->value);
    else
      q.bind_null(3);
    q.bind(4, spec.optimiser).bind(5, dump_result(spec.optimum));
    q.bind(6, dump_result(spec.intervals)).bind(7, dump_result(spec.predicted));
    q.bind(8, to_string(spec.status));
    if (spec.reason.empty())
      q.bind_null(9);
    else
      q.bind(9, spec.reason);
    q.bind(10, utc_now());
    q.run();
  }
  const CalibrationId id{sqlite3_last_insert_rowid(c.handle())};
  tx.commit();
  return id;
}

void Store::record_verification(CalibrationId id, RunId verification_run, const json& verified,
                                double error, CalibrationStatus status) {
  auto& c = impl().conn;
  DEMCAL_ASSERT(status == CalibrationStatus::verified || status == CalibrationStatus::rejected,
                "a verification ends as verified or rejected");
  DEMCAL_ASSERT(std::isfinite(error), "the verification error must be finite");
  Transaction tx(c, "recording a verification");
  {
    Query q(c,
            "UPDATE calibrations SET verified = ?2, verification_run_id = ?3, error = ?4, "
            "status = ?5, updated_at = ?6 WHERE id = ?1",
            "recording a verification");
    q.bind(1, id.value).bind(2, dump_result(verified)).bind(3, verification_run.value);
    q.bind(4, error).bind(5, to_string(status)).bind(6, utc_now());
    q.run();
  }
  if (c.changes() == 0)
    throw InvariantError("no calibration with id " + std::to_string(id.value) + " in store " +
                         c.path());
  tx.commit();
}

std::optional<CalibrationRecord> Store::calibration(CalibrationId id) const {
  auto& c = impl().conn;
  static const std::string s = sql(kCalibrationColumns, "WHERE id = ?1");
  Query q(c, s.c_str(), "reading a calibration");
  q.bind(1, id.value);
  if (!q.step()) return std::nullopt;
  return read_calibration(c, q);
}

std::vector<CalibrationRecord> Store::calibrations(CampaignId campaign) const {
  auto& c = impl().conn;
  static const std::string s = sql(kCalibrationColumns, "WHERE campaign_id = ?1 ORDER BY id");
  Query q(c, s.c_str(), "listing calibrations");
  q.bind(1, campaign.value);
  std::vector<CalibrationRecord> out;
  while (q.step())
    out.push_back(read_calibration(c, q));
  return out;
}

} // namespace demcal::db
