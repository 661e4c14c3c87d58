#pragma once
// Evaluation of a list of runs outside a campaign's plan (the diagnosis's predictions, replicas
// and in-tolerance samples): the same store semantics as a campaign's own runs (calibration/
// campaign.hpp): each run is recorded under a campaign row with a role, claimed, computed by the
// executor or served from the store when an identical run (same configuration hash) is stored,
// and committed before the next one is written, so an interrupted batch resumes without
// recomputing or duplicating a run.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "demcal/calibration/campaign.hpp"
#include "demcal/calibration/executor.hpp"
#include "demcal/calibration/simulator.hpp"
#include "demcal/db/records.hpp"
#include "demcal/db/store.hpp"

namespace demcal::calibration {

struct BatchRun {
  Parameters parameters;
  std::int64_t seed = 1;
  std::string role; // stored with the run (db::Store::set_run_role), e.g. "prediction"
  /// The run's simulator in a batch of several simulators' runs; null: the batch's simulator.
  /// Must outlive the call.
  const SimulatorSource* simulator = nullptr;
};

struct BatchOutcome {
  db::RunId id;
  db::RunStatus status = db::RunStatus::pending;
  std::string reason;
  std::map<std::string, double> scalars;
  std::map<std::string, Curve> curves; // read back from the store
  bool reused = false;
  std::optional<double> wall_time_s; // of its computation, as stored
};

/// Evaluates `runs` under campaign `campaign` of `store` with `jobs` worker threads (or
/// `executor`), in order; one outcome per run. InputError when the simulator rejects a run's
/// parameters (before anything is written).
std::vector<BatchOutcome> evaluate_batch(const Simulator& simulator, db::Store& store,
                                         db::CampaignId campaign, const std::vector<BatchRun>& runs,
                                         int jobs, const ProgressCallback& progress = {},
                                         Executor* executor = nullptr);

/// The same for runs of several simulators: every run names its own (BatchRun::simulator), and
/// `executor` (null: `jobs` threads here) computes each with its own, so that runs of different
/// simulators are in flight together (the truth generator's beds and mixers).
std::vector<BatchOutcome> evaluate_batch(db::Store& store, db::CampaignId campaign,
                                         const std::vector<BatchRun>& runs, int jobs,
                                         const ProgressCallback& progress = {},
                                         Executor* executor = nullptr);

} // namespace demcal::calibration
