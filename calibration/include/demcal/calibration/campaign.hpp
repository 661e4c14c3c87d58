#pragma once
// The calibration campaign, Ceres-style: Options in, Summary out (docs/calibration.md).
//
//   plan      the design (doe) over the factor space, every point once per seed;
//   evaluate  every point through the Simulator, on Options::executor (default: Options::jobs
//             worker threads in this process; an MPI job's ranks: cluster/); this thread
//             is the only writer of the store and commits each result as it arrives; runs whose
//             configuration is already stored are served from the store, not recomputed;
//   fit       one response surface per target response (refused before anything runs when the
//             design cannot support the model);
//   optimise  optimizer::solve on the surfaces against the measured targets;
//   verify    one new simulation (per seed) at the reported optimum; its relative error to the
//             measurements is the verified error;
//   refine    while the verified error exceeds the tolerance, for at most refine.rounds rounds:
//             a scaled-down design around the best optimum so far, refit, optimise, verify.
//
// Everything is stored: the campaign (its resolved configuration, whose hash names it), every
// run, every surrogate and every calibration with its verification. Rerun with the same options,
// a campaign resumes: the same campaign row, finished runs reused, runs left `running` by a killed
// process re-run in the same row; surrogates and calibrations already stored are found again, not
// duplicated. The loop is deterministic (fixed seeds, results in plan order), so a resumed
// campaign ends exactly as an uninterrupted one.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "demcal/calibration/simulator.hpp"
#include "demcal/db/records.hpp"
#include "demcal/doe/design.hpp"
#include "demcal/doe/factor.hpp"
#include "demcal/optimizer/problem.hpp"
#include "demcal/optimizer/solver.hpp"
#include "demcal/surrogate/basis.hpp"

namespace demcal::db {
class Store;
} // namespace demcal::db

namespace demcal::calibration {

class Executor;

/// A design as a campaign file names it.
struct DesignSpec {
  /// "pb12", "pb20", "pb24", "bbd", "ccd", "ff" or "lhs:N" (doe::parse_design_request).
  std::string name = "pb12";
  /// Central composite only; rotatable by default.
  std::optional<doe::CcdType> ccd;
  /// Centre points per replicate; nullopt: the design's own default (doe::DesignRequest).
  std::optional<std::size_t> center_points;

  nlohmann::json to_json() const;
};

/// One measured quantity to match.
struct TargetSpec {
  std::string response; ///< a scalar response of the simulator, e.g. "E_T"
  double measured = 0.0;
  double weight = 1.0;
};

enum class OnFailure {
  continue_campaign, ///< failed runs are dropped from the fits and reported
  stop,              ///< the first failed run stops the campaign (status failed)
  /// The design is completed: a failed design or refinement run is replaced by a run with the
  /// same seed at the point halfway to the centre of its region (the box centre in round 0, the
  /// trust region's centre later), where a blow-up at an extreme corner of the parameter space
  /// is less likely, up to kMaxReplacements times per point. The fits use the replacements; the
  /// failed runs stay stored and reported. Verification runs are not replaced.
  replace,
};
/// How often one design point is moved towards the centre before it is given up.
constexpr int kMaxReplacements = 2;
const char* to_string(OnFailure f);

/// Which runs a refinement round fits.
enum class RefineFit {
  local, ///< the done runs inside the round's trust region (default): a low-order model is
         ///< accurate locally even where it is biased over the whole box
  all,   ///< every done run of the campaign
};
const char* to_string(RefineFit f);

struct RefineOptions {
  /// Refinement rounds after the first verification (0: verify once and stop).
  int rounds = 3;
  /// The design of each round, scaled into the trust region; nullopt: the campaign's design.
  std::optional<DesignSpec> design;
  /// Half-width of the first trust region, as a fraction of the coded box half-width (0, 1].
  double scale = 0.5;
  /// Each later round multiplies the half-width by this (0, 1], except after a round whose
  /// optimum lay on its trust region's boundary (inside the box): the answer is further out, so
  /// the region moves without shrinking.
  double shrink = 0.5;
  RefineFit fit = RefineFit::local;
};

/// A report from the loop to whoever watches it (the CLI's progress bar). Always called on the
/// thread that called Campaign::run, never concurrently.
struct Progress {
  enum class Stage { plan, evaluate, fit, optimise, verify, refine, done };
  Stage stage = Stage::plan;
  int round = 0;               ///< 0: the initial design; 1..: refinement rounds
  std::size_t total = 0;       ///< runs in the current batch
  std::size_t done = 0;        ///< of which finished (computed, reused or failed)
  std::size_t reused = 0;      ///< served from the store
  std::size_t failed = 0;      ///< failed (computed now or stored as failed)
  double elapsed_s = 0.0;      ///< since the batch started
  std::optional<double> eta_s; ///< estimated time to the end of the batch, once a run finished
  std::string message;         ///< one line: what happened
};
const char* to_string(Progress::Stage s);
using ProgressCallback = std::function<void(const Progress&)>;

struct Options {
  /// Campaign name in the store; empty: "campaign-" + the first 12 hex digits of the hash of the
  /// resolved configuration.
  std::string name;
  doe::FactorSpace space;
  DesignSpec design;
  surrogate::ModelKind surrogate = surrogate::ModelKind::linear;
  /// optimizer::Options::algorithm.
  std::string algorithm = "cobyla";
  optimizer::ObjectiveKind objective = optimizer::ObjectiveKind::squared_relative;
  int multistart = 4;
  std::vector<TargetSpec> targets;
  /// The verified error the campaign must reach, a fraction (0.03 is 3 %).
  double tolerance = 0.03;
  /// The error the optimiser aims at on the surrogates, a fraction <= tolerance; nullopt: a
  /// quarter of the tolerance. optimizer::solve reports the in-aim point nearest the design
  /// centre, which lies on the aim's boundary: aiming at the tolerance itself would leave no room
  /// for the surrogate's own error, and half the verifications would fail by construction.
  std::optional<double> aim;
  RefineOptions refine;
  /// Seeds the Latin hypercube, the optimiser's multistart and the simulation seeds.
  std::int64_t seed = 1;
  /// Simulations per point, with seeds seed, seed + 1, ...; the fit uses each as an observation
  /// (pure error for the lack-of-fit test), the verification their mean. A design that lists a
  /// point more than once (the centre points of Box-Behnken and central composite designs)
  /// replicates it: its q-th repeat (q = 0, 1, ...) runs at seeds seed + q replicates, ...,
  /// because the same point at the same seed is the same stored run, which would leave the
  /// repeats without the seed-to-seed scatter they stand for (and the centre with leverage 1).
  int replicates = 1;
  /// Simulations per verification point, at seeds seed .. seed + n - 1; nullopt: `replicates`.
  /// Where the seed-to-seed scatter of a response is comparable to the tolerance (the micro
  /// preset's E_T scatters by about 5 % against the default 3 %, docs/calibrate.md), a verified
  /// mean of one seed cannot tell a calibrated set from a lucky one; n seeds narrow it by
  /// sqrt(n) at the cost of the verification runs alone. Every verification run joins the next
  /// round's fit like any other observation.
  std::optional<int> verify_replicates;
  OnFailure on_failure = OnFailure::continue_campaign;

  /// The JSON the simulator was built from (a campaign file's "simulator" object; null for a
  /// simulator built in code). Stored with the campaign, outside its hashed configuration, so that
  /// `demcal compare --validate` can build the simulator again; not part of the identity (a
  /// different thread count or trace file builds the same simulator).
  nlohmann::json simulator_source = nullptr;
  /// The measurements the targets were taken from, with their provenance (a campaign file's
  /// "data" object): stored in the store's datasets table and linked to every calibration of the
  /// campaign, so that `demcal compare` can say where its targets came from. Outside the hashed
  /// configuration: the targets' values are in it already, and rewording a source must not make
  /// the campaign a different one.
  std::optional<db::DatasetSpec> dataset;

  // How to run; not part of the campaign's identity (changing them does not change a result).
  /// Worker threads that run simulations concurrently (>= 1), when `executor` is null.
  int jobs = 1;
  /// Where runs are computed (executor.hpp; not owned, must outlive Campaign::run); null: a
  /// LocalExecutor with `jobs` threads. The stored results do not depend on it.
  Executor* executor = nullptr;
  ProgressCallback progress;
};

/// A run the campaign used, with its outcome.
struct RunOutcome {
  db::RunId id;
  Parameters parameters;
  std::int64_t seed = 0;
  db::RunStatus status = db::RunStatus::pending;
  std::string reason;
  bool reused = false; ///< served from the store rather than computed by this call
};

/// A failed run and the run planned in its place (OnFailure::replace).
struct Replacement {
  db::RunId failed;
  db::RunId replacement;
  int round = 0;
  int attempt = 1;   ///< 1: halfway to the centre; 2: a quarter of the way out, ...
  bool done = false; ///< the replacement succeeded (else it fails in turn, or is given up)
};

/// One fit - optimise - verify cycle.
struct Round {
  int round = 0;
  std::string design;                      ///< the design evaluated for this round
  std::size_t planned = 0;                 ///< runs of that design (times replicates)
  std::size_t fitted = 0;                  ///< done runs the surrogates were fitted to
  Eigen::VectorXd lower, upper;            ///< trust region, coded units ([-1, 1]^k in round 0)
  std::vector<db::SurrogateId> surrogates; ///< one per target, in target order
  std::map<std::string, double> r2;        ///< response -> R^2 of its surrogate (NaN if undefined)
  optimizer::Summary optimisation;         ///< the solve that gave the optimum
  Eigen::VectorXd optimum_coded;
  Parameters optimum; ///< physical values (factors, then derived)
  std::map<std::string, std::pair<double, double>> intervals; ///< factor -> natural [lo, hi]
  std::map<std::string, double> predicted; ///< response -> surrogate prediction at the optimum
  double predicted_error = 0.0;            ///< a fraction
  std::optional<db::CalibrationId> calibration;
  std::vector<db::RunId> verification_runs;
  std::map<std::string, double> verified; ///< response -> verified value (mean over seeds)
  std::optional<double> verified_error;   ///< empty when every verification run failed
  bool within_tolerance = false;
};

struct Summary {
  enum class Status {
    converged,     ///< a verified error within the tolerance
    not_converged, ///< refinement rounds exhausted; the best round is reported
    failed,        ///< stopped: a failed run with on_failure stop, or no usable fit or optimum
  };
  Status status = Status::failed;
  std::string message;
  db::CampaignId campaign;
  std::string name;
  std::string config_hash;
  /// The physical parameter names in the factor space's order (factors, then derived), for
  /// reports: Parameters maps are ordered by name.
  std::vector<std::string> parameter_names;
  bool resumed = false;                 ///< the campaign row existed before this call
  std::optional<db::DatasetId> dataset; ///< Options::dataset as stored; empty without one
  std::size_t interrupted = 0;      ///< runs found `running` from a killed process, re-run in place
  std::size_t runs = 0;             ///< distinct runs the campaign used
  std::size_t computed = 0;         ///< simulated by this call
  std::size_t reused = 0;           ///< served from the store
  std::size_t failed = 0;           ///< failed runs (computed or stored)
  std::vector<RunOutcome> failures; ///< every failed run, with its reason
  std::vector<Replacement> replacements; ///< OnFailure::replace: what replaced each failed run
  std::vector<Round> rounds;
  /// The round whose verified error is smallest (the calibration to use); empty when no
  /// verification succeeded.
  std::optional<std::size_t> best;
  double wall_time_s = 0.0;

  const Round* best_round() const { return best ? &rounds[*best] : nullptr; }
  /// The best verified error (a fraction); empty when none.
  std::optional<double> verified_error() const;
  bool within_tolerance() const { return status == Status::converged; }
  /// Multi-line human-readable report.
  std::string report(const std::vector<TargetSpec>& targets) const;
  nlohmann::json to_json() const;
};
const char* to_string(Summary::Status s);

class Campaign {
public:
  /// Validates everything a campaign needs before anything is written or simulated, throwing
  /// InputError: the design exists for the factor count and stays within the factors' bounds and
  /// ratio limits; the design (and the refinement design) supports the surrogate
  /// (surrogate::check_estimable, naming a design that does); the simulator accepts every
  /// planned point and produces every target response; the targets, tolerances and optimiser
  /// options are valid (optimizer::validate). Touches no store. The simulator must outlive the
  /// Campaign.
  Campaign(const Simulator& simulator, Options options);

  const Options& options() const { return options_; }
  const Simulator& simulator() const { return *simulator_; }
  /// The resolved configuration stored with the campaign; its hash identifies the campaign.
  const nlohmann::json& config() const { return config_; }
  const std::string& config_hash() const { return config_hash_; }
  const std::string& name() const { return name_; }
  /// The initial design in coded units, run order.
  const Eigen::MatrixXd& plan() const { return plan_; }
  /// Runs of the initial design (points times replicates).
  std::size_t initial_runs() const;

  /// Runs or resumes the campaign in `store`. When another live process runs the same campaign
  /// on the store, first waits for it to finish (db::Store::hold_campaign; the progress callback
  /// says so), then resumes what it left. Throws InputError only for what could not be
  /// checked in advance (the store holds another campaign under this name; a refinement point
  /// the simulator rejects); a simulator exception is rethrown after the runs in flight are
  /// committed and the failing one is marked interrupted.
  Summary run(db::Store& store) const;

private:
  const Simulator* simulator_;
  Options options_;
  doe::Design design_;
  doe::Design refine_design_;
  Eigen::MatrixXd plan_;
  nlohmann::json config_;
  std::string config_hash_;
  std::string name_;
};

} // namespace demcal::calibration
