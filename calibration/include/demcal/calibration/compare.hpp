#pragma once
// The surrogate against the simulations (docs/calibration.md, "Comparing the surrogate with
// simulations"): the parity data behind `demcal compare` and the calibration report (the seed
// paper's Fig. 8, Pantaleev et al. 2017).
//
// A stored campaign is read back as the loop left it (campaign.cpp): one surrogate per target and
// round (SurrogateRecord::coefficients holds ResponseSurface::to_json(); its diagnostics name the
// round, the response and the ids of the runs it was fitted to, in fit order), one calibration per
// round (linked to the round's first surrogate; its optimum is where the verification runs ran).
// Every done run of the campaign gets a role from that record, by the first event that needed it:
//   design        fitted in round 0;
//   verification  of round r: run at round r's optimum;
//   refinement    of round r >= 1: fitted in round r and needed by no earlier event; a done run no
//                 surrogate was fitted to (the fit of its round failed, or the process stopped
//                 before it) is a refinement run of the round after the last fitted one;
//   validation    added by validate() (campaign_runs.role), never by the loop.
// The surrogates of one round are compared with every such run: the prediction, and for the runs
// the surrogate was fitted to the leave-one-out (LOO) prediction y_i - e_i / (1 - h_ii), which is
// exactly the prediction of the model refitted without run i (no refit needed).
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "demcal/calibration/campaign.hpp"
#include "demcal/calibration/simulator.hpp"
#include "demcal/db/records.hpp"
#include "demcal/doe/factor.hpp"
#include "demcal/surrogate/response_surface.hpp"

namespace demcal::db {
class Store;
} // namespace demcal::db

namespace demcal::calibration {

namespace detail {
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
} // namespace detail

/// One run of the campaign against the surrogate of one response.
struct ParityPoint {
  db::RunId run;
  std::string role; ///< "design", "refinement", "verification" or "validation"
  int round = 0;    ///< the round whose event needed the run (validation: the compared round)
  std::int64_t seed = 0;
  Parameters parameters;
  double simulated = detail::kNaN; ///< the stored response
  double predicted = detail::kNaN; ///< the surrogate at the run's parameters
  /// Leave-one-out prediction y_i - e_i / (1 - h_ii) for a run the surrogate was fitted to; NaN
  /// for the others and where the leverage is 1 (the model cannot predict the run without it).
  double loo = detail::kNaN;
  std::optional<std::size_t> fitted_index; ///< row of the run in the surrogate's fit, if fitted

  bool fitted() const { return fitted_index.has_value(); }
};

/// How well predictions match simulations on a set of points.
struct PredictionScore {
  std::size_t n = 0;
  double rmse = detail::kNaN; ///< sqrt(mean (simulated - predicted)^2); NaN without points
  double r2 = detail::kNaN;   ///< 1 - SSE / SST about the points' mean; NaN for n < 2 or SST 0
  double max_abs_error = detail::kNaN;       ///< max |simulated - predicted|
  double mean_relative_error = detail::kNaN; ///< mean |simulated - predicted| / |simulated|
};
/// The score of the points' predictions (`loo`: their LOO predictions instead).
PredictionScore score(const std::vector<const ParityPoint*>& points, bool loo = false);

/// The surrogate of one target response against the campaign's runs.
struct ResponseComparison {
  std::string response;
  db::SurrogateId surrogate;
  std::string model; ///< "linear", "interaction", "quadratic"
  int round = 0;     ///< the round the surrogate was fitted in
  /// R^2 and Q^2 computed from the returned points the surrogate was fitted to (predicted and LOO
  /// against simulated); equal to the surrogate's own diagnostics (NaN where undefined).
  double r2 = detail::kNaN;
  double q2 = detail::kNaN;
  std::size_t fitted = 0; ///< runs the surrogate was fitted to
  /// The stored surrogate (ResponseSurface::from_json), with its diagnostics: coefficients with
  /// p-values, adjusted R^2, RMSE, PRESS, lack of fit.
  std::optional<surrogate::ResponseSurface> surface;
  std::vector<ParityPoint> points; ///< by round, role (design, refinement, verification), id
  PredictionScore held_out;        ///< the done runs the surrogate was not fitted to
  PredictionScore validation;      ///< the validation points (validate()); n = 0 before
};

/// A stored campaign's surrogates of one round against its runs.
struct CampaignComparison {
  db::CampaignId campaign;
  std::string name;
  int round = 0;                   ///< the compared round
  bool best = false;               ///< it is the round with the smallest verified error
  std::vector<int> rounds;         ///< every round with stored surrogates
  double tolerance = detail::kNaN; ///< the campaign's tolerance (a fraction)
  std::int64_t seed = 1;           ///< the campaign's first seed
  doe::FactorSpace space;
  std::vector<TargetSpec> targets;
  /// The measurements the targets came from (Options::dataset), linked to the campaign's
  /// calibrations; empty for a campaign stored without one. `provenance` is its content's
  /// "provenance" lines, where every measured number comes from.
  std::optional<db::DatasetRecord> data;
  std::vector<std::string> provenance;
  std::vector<ResponseComparison> responses; ///< one per target, in target order
  std::vector<RunOutcome> failed;            ///< failed runs of the campaign, with their reasons
};

/// Reads campaign `id` from the store and compares the surrogates of `round` (default: the round
/// of the stored calibration with the smallest verified error, else the last fitted round) with
/// every done run of the campaign. InputError when the campaign does not exist, has no surrogate
/// yet, or has no such round.
CampaignComparison compare_campaign(const db::Store& store, db::CampaignId id,
                                    std::optional<int> round = std::nullopt);

/// The factor space of a stored campaign (its configuration's "factors").
doe::FactorSpace campaign_space(const db::CampaignRecord& campaign);

/// Builds the simulator of a stored campaign again: from the simulator object stored with it
/// (CampaignRecord::simulator), or, for a campaign stored without one, from its resolved
/// configuration by kind (which the analytic simulator reads back as it is). The result must
/// describe the same computation as the one the campaign ran: InputError when its kind, fidelity,
/// material or configuration() differs from the stored ones (a parameter file edited since, an
/// FT4 configuration that cannot be read back) or when the registry lacks the kind.
std::unique_ptr<Simulator> rebuild_simulator(const db::CampaignRecord& campaign,
                                             const SimulatorRegistry& registry);

struct ValidationOptions {
  std::size_t points = 0; ///< N >= 1 random points
  std::uint64_t seed = 1; ///< seeds the points and their simulations
  int jobs = 1;           ///< worker threads, as Options::jobs
  ProgressCallback progress;
};

struct ValidationReport {
  std::vector<Parameters> points;   ///< in draw order
  std::vector<db::RunId> runs;      ///< one per point
  std::size_t computed = 0;         ///< simulated by this call
  std::size_t reused = 0;           ///< served from the store
  std::vector<RunOutcome> failures; ///< failed validation runs, with their reasons
};

/// The validation points for `options`: point i is the i-th draw of a std::mt19937_64 seeded with
/// options.seed, uniform in the coded box [-1, 1]^k (demcal's portable uniform mapping), so the
/// first N points of a larger set are the N points of a smaller one.
std::vector<Parameters> validation_points(const doe::FactorSpace& space, std::size_t n,
                                          std::uint64_t seed);

/// Simulates `options.points` fresh random points of the design space and scores the surrogates
/// of `comparison` on them. The runs are stored as runs of the campaign with role "validation",
/// each committed as it finishes; a run already stored (same configuration hash, e.g. a rerun
/// with the same seed) is served from the store and not computed again. Appends one "validation"
/// point per done run to every response and sets its `validation` score. InputError when N < 1,
/// the simulator rejects a point or lacks a target response. A validation run left `running` by a
/// killed process is run again (do not validate one campaign from two processes at once).
ValidationReport validate(const Simulator& simulator, const doe::FactorSpace& space,
                          db::Store& store, CampaignComparison& comparison,
                          const ValidationOptions& options);

/// JSON of a comparison (NaN as null), as `demcal compare --json` prints it.
nlohmann::json to_json(const CampaignComparison& c);

} // namespace demcal::calibration
