#pragma once
// The run store: one SQLite file holding every simulation run of every calibration campaign, with
// its responses, plus the campaigns, surrogates, calibrations and lab datasets built on them.
//
// Guarantees (docs/store.md describes the schema):
//  - A run configuration is computed at most once: runs.config_hash is UNIQUE, and begin_run()
//    hands back a finished run instead of claiming a new one. Rerunning a completed campaign adds
//    no row to `runs`.
//  - A run becomes `done` together with all its responses in one transaction, or not at all.
//  - A run left `running` by a killed process is found again by mark_interrupted() and re-run in
//    the same row by begin_run(), never duplicated.
//  - Several processes may share a store: the file is in WAL mode (readers never block the
//    writer), writes take the single write lock up front (BEGIN IMMEDIATE) and wait for it up to
//    StoreOptions::busy_timeout.
//  - A run that a live connection computes is never taken for abandoned: a read-write connection
//    holds a kernel lock per claimed run (and per campaign it runs) in `<store>-lock` beside the
//    file, which the kernel drops when the connection closes or its process dies. So resuming one
//    campaign while another process computes runs it shares leaves those runs alone.
//
// A Store is one SQLite connection. It is movable, not copyable, and not thread-safe: use one
// Store per thread (any number of them may be open on the same file).
#include <chrono>
#include <cstddef>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "demcal/db/records.hpp"

namespace demcal::db {

/// The default store of every CLI command (--db FILE).
inline constexpr const char* kDefaultStorePath = "./demcal.sqlite";

/// The schema version this build writes (PRAGMA user_version). Stores at an older version are
/// migrated on opening read-write; stores at a newer version are refused.
int latest_schema_version();

enum class OpenMode {
  read_write, // creates the file when missing and migrates it to latest_schema_version()
  read_only,  // the file must exist and be at latest_schema_version(); nothing is ever written
};

struct StoreOptions {
  /// How long a write waits for another connection's write transaction to end. Transactions are
  /// one run long (milliseconds), so this only expires when something holds the lock abnormally.
  std::chrono::milliseconds busy_timeout{60000};
};

/// What begin_run() decided.
enum class ClaimOutcome {
  claimed, // the caller must compute the run, then call finish_run() or fail_run()
  stored,  // the result is already in the store (status done, or failed without retry_failed)
  busy,    // another live process is computing it right now (status running), or has just
           // ended it and not yet let go of it (for an instant); not claimed: ask again later
};

struct RunClaim {
  RunId id;
  ClaimOutcome outcome = ClaimOutcome::claimed;
  RunStatus status = RunStatus::running; // status of the row after the call
  int attempt = 0;                       // attempts of the row after the call
};

struct BeginOptions {
  /// Claim a `failed` run again instead of serving the failure. Off by default: a failure is a
  /// result too (a deterministic blow-up fails again with the same code and seed).
  bool retry_failed = false;
};

/// Selection of runs; empty members match everything. Designated initializers read well here:
/// store.runs({.campaign = id, .status = RunStatus::done}).
struct RunFilter {
  std::optional<std::string> material = std::nullopt;
  std::optional<CampaignId> campaign = std::nullopt; // runs of the campaign, computed or reused
  std::optional<RunStatus> status = std::nullopt;
};

class Store {
public:
  /// Opens (read_write: creates) the store at `path`. Throws InputError naming the file when it
  /// cannot be opened or created, is not an SQLite database or not a demcal store, is read-only
  /// while read_write was asked for, or has a schema newer than this demcal.
  explicit Store(const std::string& path, OpenMode mode = OpenMode::read_write,
                 StoreOptions options = {});
  ~Store();
  Store(Store&&) noexcept;
  Store& operator=(Store&&) noexcept;
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  const std::string& path() const;
  /// PRAGMA user_version of the file (latest_schema_version() once opened).
  int schema_version() const;

  // --- campaigns -------------------------------------------------------------------------------
  /// Returns the campaign named spec.name, creating it (status running) when absent. Reopening a
  /// campaign with the same configuration returns the same id and writes nothing; a different
  /// configuration under an existing name is an InputError (the name would become ambiguous).
  CampaignId open_campaign(const CampaignSpec& spec);
  void set_campaign_status(CampaignId id, CampaignStatus status);
  std::optional<CampaignRecord> campaign(CampaignId id) const;
  std::optional<CampaignRecord> find_campaign(std::string_view name) const;
  std::vector<CampaignRecord> campaigns() const; // by id
  RunCounts run_counts(CampaignId id) const;

  // --- runs ------------------------------------------------------------------------------------
  /// Records a run the campaign will need (status pending) unless its configuration is already
  /// stored; either way the run is linked to the campaign. Returns the run's id.
  RunId plan_run(const RunSpec& spec, std::optional<CampaignId> campaign = std::nullopt);
  /// Claims the run of `spec`, in one transaction:
  ///  - no row with its hash: inserts one as running (attempt 1) -> claimed;
  ///  - pending, interrupted (or failed with retry_failed): the same row becomes running, its
  ///    attempt count increases -> claimed;
  ///  - done (or failed without retry_failed) -> stored: serve it, do not recompute;
  ///  - running -> busy.
  /// The run is linked to `campaign` in every case.
  RunClaim begin_run(const RunSpec& spec, std::optional<CampaignId> campaign = std::nullopt,
                     BeginOptions options = {});
  /// Marks a running (or interrupted) run done and stores its responses, all in one transaction:
  /// if any response cannot be written (e.g. two with the same name) nothing is, and the run
  /// stays as it was. Response names must be non-empty, scalars finite, curves JSON arrays.
  void finish_run(RunId id, const std::vector<Response>& responses);
  /// Marks a running (or interrupted) run failed with a reason (a numerical failure is a result).
  void fail_run(RunId id, const std::string& reason);
  /// Marks one running run interrupted (its process is stopping without a result).
  void mark_interrupted(RunId id, const std::string& reason);
  /// Resume: marks every `running` run of `campaign` (of the whole store when empty) that no
  /// other live connection is computing interrupted, and returns how many. Runs this connection
  /// claimed count as abandoned: the caller declares that it computes none of them any more.
  std::size_t mark_interrupted(std::optional<CampaignId> campaign, const std::string& reason);
  /// Marks one run interrupted when it is `running` and no other live connection computes it (its
  /// process died while this one waited for the result); true when it did. Then begin_run()
  /// claims it here.
  bool mark_abandoned(RunId id, const std::string& reason);

  /// Makes this connection the runner of a campaign: true when it now holds the campaign, false
  /// when another live connection (of this process or another) does. Held until
  /// release_campaign() or until the connection closes or its process dies. A read-write
  /// connection only (InvariantError otherwise).
  bool hold_campaign(CampaignId id);
  void release_campaign(CampaignId id);

  /// Records the role a run plays in a campaign it is linked to (plan_run or begin_run linked it),
  /// e.g. "validation" for the runs `demcal compare --validate` adds to a finished campaign. The
  /// campaign loop records none: its runs' roles follow from its surrogates and calibrations. A
  /// role already recorded for the pair is kept. InvariantError when the run is not linked.
  void set_run_role(CampaignId campaign, RunId run, const std::string& role);
  /// run -> role, for the runs of `campaign` that have one.
  std::map<RunId, std::string> run_roles(CampaignId campaign) const;

  /// The done run with this configuration hash, with its responses.
  std::optional<RunRecord> find_done_run(std::string_view config_hash) const;
  /// Any run by id, with its responses.
  std::optional<RunRecord> run(RunId id) const;
  /// Runs matching `filter`, by id; responses are loaded when with_responses is set.
  std::vector<RunRecord> runs(const RunFilter& filter, bool with_responses = true) const;
  std::vector<Response> responses(RunId id) const; // by name

  // --- surrogates, datasets, calibrations ------------------------------------------------------
  SurrogateId add_surrogate(const SurrogateSpec& spec);
  std::optional<SurrogateRecord> surrogate(SurrogateId id) const;
  std::vector<SurrogateRecord> surrogates(CampaignId campaign) const;

  /// Stores a lab dataset under a unique name. Storing identical content under the same name again
  /// returns the existing id; different content under an existing name is an InputError (results
  /// calibrated against the old content would silently change meaning).
  DatasetId put_dataset(const DatasetSpec& spec);
  std::optional<DatasetRecord> dataset(DatasetId id) const;
  std::optional<DatasetRecord> find_dataset(std::string_view name) const;
  std::vector<DatasetRecord> datasets() const;

  CalibrationId add_calibration(const CalibrationSpec& spec);
  /// Records the verification of a calibration: the responses of the verification run at the
  /// optimum, their misfit, and the resulting status (verified or rejected).
  void record_verification(CalibrationId id, RunId verification_run, const nlohmann::json& verified,
                           double error, CalibrationStatus status);
  std::optional<CalibrationRecord> calibration(CalibrationId id) const;
  std::vector<CalibrationRecord> calibrations(CampaignId campaign) const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Impl& impl() const;
};

/// Marks interrupted, with `reason`, every run that a Store of this process has claimed and not
/// yet ended, each through a new connection to its store; returns store path -> runs marked. For
/// a process about to exit on SIGINT or SIGTERM (from a thread that waits for the signal, never
/// from a signal handler): the runs it leaves read `interrupted` at once rather than `running`.
/// Never throws; a store that cannot be written keeps its rows running, which the next resume
/// marks interrupted as after a SIGKILL. Afterwards no Store of this process claims a run:
/// begin_run() would leave it running with nobody to compute it, so the thread calling it waits,
/// holding no lock, for the process to exit.
std::map<std::string, std::size_t> interrupt_claimed_runs(const std::string& reason);

} // namespace demcal::db
