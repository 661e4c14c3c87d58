#pragma once
// The values the run store reads and writes: identifiers, statuses, what a caller submits (*Spec)
// and what it gets back (*Record). Plain data; all behaviour lives in Store (store.hpp).
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace demcal::db {

/// An SQLite failure that is not the user's to fix (an I/O error, a constraint a caller violated,
/// a lock held past the busy timeout). Problems the user can fix (a path that cannot be opened, a
/// file that is not a demcal store, a store from a newer demcal, a read-only file) are
/// demcal::InputError instead. Every message names the store file.
class StoreError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

/// Row identifiers, one distinct type per table so that a run id cannot be passed as a campaign id.
template <class Tag> struct Id {
  std::int64_t value = 0;
  friend bool operator==(Id, Id) = default;
  friend auto operator<=>(Id, Id) = default;
};
using RunId = Id<struct RunTag>;
using CampaignId = Id<struct CampaignTag>;
using SurrogateId = Id<struct SurrogateTag>;
using CalibrationId = Id<struct CalibrationTag>;
using DatasetId = Id<struct DatasetTag>;

/// Life cycle of a run row:
///   pending -> running -> done | failed
///   running -> interrupted (its process died or was stopped) -> running (same row, next attempt)
/// failed and interrupted rows carry a reason.
enum class RunStatus { pending, running, done, failed, interrupted };
enum class CampaignStatus { running, done, failed };
/// optimised: an optimum was found on the surrogate; verified / rejected: a verification run
/// confirmed / contradicted the prediction; failed: the optimiser gave no usable optimum.
enum class CalibrationStatus { optimised, verified, rejected, failed };

const char* to_string(RunStatus s);
const char* to_string(CampaignStatus s);
const char* to_string(CalibrationStatus s);
/// Inverse of to_string; std::nullopt for an unknown word.
std::optional<RunStatus> parse_run_status(std::string_view s);
std::optional<CampaignStatus> parse_campaign_status(std::string_view s);
std::optional<CalibrationStatus> parse_calibration_status(std::string_view s);
/// "pending, running, done, failed, interrupted": for messages listing the allowed words.
std::string run_status_words();

/// One response of a run: a scalar (e.g. angle of repose in degrees) or a curve (a JSON array,
/// e.g. [[strain, stress], ...]).
struct Response {
  std::string name;
  double value = 0.0;   // the scalar; meaningful when !is_curve()
  nlohmann::json curve; // a JSON array for a curve, null for a scalar

  static Response scalar(std::string name, double value);
  static Response curve_of(std::string name, nlohmann::json points);
  bool is_curve() const { return !curve.is_null(); }
};

/// Everything that determines the result of one simulation. Two specs with equal config_hash()
/// are the same computation.
struct RunSpec {
  nlohmann::json parameters = nlohmann::json::object(); // calibrated parameters, name -> value
  /// The fully resolved experiment configuration: geometry, material properties and the settings
  /// the fidelity level implies (particle count, time step...). Everything besides the parameters
  /// and the seed that changes the result must be in here, or two different runs would share a
  /// hash and the second would be served the first's result.
  nlohmann::json experiment = nlohmann::json::object();
  std::string experiment_kind = {}; // e.g. "angle_of_repose", "shear_cell"
  std::string material = {};        // material name, for filtering
  std::string fidelity = {};        // fidelity level name, e.g. "coarse"
  std::int64_t seed = 0;

  /// The configuration that is hashed and stored:
  /// {"experiment", "experiment_kind", "fidelity", "material", "parameters", "seed"}.
  nlohmann::json config() const;
  /// Hex SHA-256 of canonical_json(config()) (hash.hpp).
  std::string config_hash() const;
};

struct RunRecord {
  RunId id;
  std::optional<CampaignId> campaign; // the campaign that first asked for this run
  std::string campaign_name;          // its name; empty when campaign is empty
  std::string config_hash;
  nlohmann::json config; // RunSpec::config(), as stored
  nlohmann::json parameters;
  std::string experiment_kind;
  std::string material;
  std::string fidelity;
  std::int64_t seed = 0;
  RunStatus status = RunStatus::pending;
  std::string reason;         // why it failed or was interrupted; empty otherwise
  int attempts = 0;           // how many times it was started
  std::string demcal_version; // of the process that last started it
  std::string git_revision;
  std::string created_at;            // ISO-8601 UTC, e.g. 2024-05-01T12:00:00.000Z
  std::string started_at;            // empty until started
  std::string ended_at;              // empty until done or failed
  std::optional<double> wall_time_s; // seconds from start to done/failed
  std::vector<Response> responses;   // filled when requested (and only for done runs)
};

struct CampaignSpec {
  std::string name = {};       // unique in a store
  std::string design = {};     // design of experiments, e.g. "lhs", "full_factorial"
  nlohmann::json factors = {}; // the varied parameters and their ranges, as the design sees them
  std::string fidelity = {};
  std::vector<std::int64_t> seeds = {};
  nlohmann::json config = {}; // the full resolved campaign configuration
  /// What the simulator was built from (a campaign file's "simulator" object), so that it can be
  /// built again later (`demcal compare --validate`); null when unknown. Not part of the identity:
  /// two objects that build the same simulator (a different thread count, a trace file) are the
  /// same campaign.
  nlohmann::json simulator = nullptr;
};

struct CampaignRecord {
  CampaignId id;
  std::string name;
  std::string design;
  nlohmann::json factors;
  std::string fidelity;
  std::vector<std::int64_t> seeds;
  nlohmann::json config;
  nlohmann::json simulator; // CampaignSpec::simulator as first stored; null when unknown
  std::string config_hash;  // canonical hash of the spec without its name and simulator
  CampaignStatus status = CampaignStatus::running;
  std::string created_at;
  std::string updated_at;
};

/// How many of a campaign's runs are in each status.
struct RunCounts {
  std::int64_t pending = 0, running = 0, done = 0, failed = 0, interrupted = 0;
  std::int64_t total() const { return pending + running + done + failed + interrupted; }
};

struct SurrogateSpec {
  CampaignId campaign = {};
  std::string type = {};            // e.g. "quadratic", "gaussian_process"
  nlohmann::json coefficients = {}; // whatever the surrogate needs to be evaluated again
  nlohmann::json diagnostics = nlohmann::json::object(); // R^2, cross-validation errors...
};

struct SurrogateRecord {
  SurrogateId id;
  CampaignId campaign;
  std::string type;
  nlohmann::json coefficients;
  nlohmann::json diagnostics;
  std::string created_at;
};

struct DatasetSpec {
  std::string name = {}; // unique in a store
  std::string material = {};
  std::string source = {};     // provenance: lab, file, reference
  nlohmann::json content = {}; // the measured values
};

struct DatasetRecord {
  DatasetId id;
  std::string name;
  std::string material;
  std::string source;
  nlohmann::json content;
  std::string created_at;
};

struct CalibrationSpec {
  CampaignId campaign = {};
  std::optional<SurrogateId> surrogate = {};
  std::optional<DatasetId> dataset = {};               // the measurements calibrated against
  std::string optimiser = {};                          // e.g. "ipopt", "nlopt:cobyla"
  nlohmann::json optimum = nlohmann::json::object();   // parameter -> value
  nlohmann::json intervals = nlohmann::json::object(); // parameter -> [lo, hi]
  nlohmann::json predicted = nlohmann::json::object(); // response -> surrogate prediction
  CalibrationStatus status = CalibrationStatus::optimised;
  std::string reason = {}; // why it failed; empty otherwise
};

struct CalibrationRecord {
  CalibrationId id;
  CampaignId campaign;
  std::optional<SurrogateId> surrogate;
  std::optional<DatasetId> dataset;
  std::string optimiser;
  nlohmann::json optimum;
  nlohmann::json intervals;
  nlohmann::json predicted;
  nlohmann::json verified; // response -> value of the verification run; null before
  std::optional<RunId> verification_run;
  std::optional<double> error; // misfit of the verified responses; empty before
  CalibrationStatus status = CalibrationStatus::optimised;
  std::string reason;
  std::string created_at;
  std::string updated_at;
};

// JSON forms of the records (nlohmann::json j = record;), as printed by the CLI's --json output and
// described in docs/store.md. Empty optional values and empty texts (a reason that does not apply,
// a run not yet started) are null. Responses are an object: name -> number, or name -> array for
// a curve.
template <class Tag> void to_json(nlohmann::json& j, Id<Tag> id) {
  j = id.value;
}
void to_json(nlohmann::json& j, const RunRecord& r);
void to_json(nlohmann::json& j, const CampaignRecord& r);
void to_json(nlohmann::json& j, const RunCounts& n);
void to_json(nlohmann::json& j, const SurrogateRecord& r);
void to_json(nlohmann::json& j, const DatasetRecord& r);
void to_json(nlohmann::json& j, const CalibrationRecord& r);
/// name -> value (or array) of each response.
nlohmann::json responses_json(const std::vector<Response>& responses, bool with_curves = true);

} // namespace demcal::db
