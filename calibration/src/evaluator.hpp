#pragma once
// Evaluation of batches of runs: an Executor simulates (worker threads, or the ranks of an MPI
// job), the calling thread is the only writer of the store (internal to demcal::calibration).
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "demcal/calibration/campaign.hpp"
#include "demcal/calibration/executor.hpp"
#include "demcal/calibration/simulator.hpp"
#include "demcal/db/records.hpp"
#include "demcal/db/store.hpp"

namespace demcal::calibration::detail {

/// A run the campaign needs: where it is (coded, for the fits) and what the store sees.
struct PlannedRun {
  Eigen::VectorXd coded;
  Parameters parameters;
  std::int64_t seed = 0;
  db::RunSpec spec;
  /// The run's own simulator (a batch of several simulators' runs); null: the Evaluator's.
  const SimulatorSource* simulator = nullptr;
};

/// What became of a planned run.
struct Observation {
  PlannedRun run;
  db::RunId id;
  /// pending: never started (the batch stopped first); otherwise done or failed.
  db::RunStatus status = db::RunStatus::pending;
  std::string reason;
  std::map<std::string, double> scalars;
  bool reused = false;
};

/// Counters over a whole campaign call, of distinct runs: a run that several batches share (a
/// refinement design whose centre is the optimum an earlier round verified) counts once, so that
/// computed + reused is the number of runs the call used.
struct Tally {
  std::size_t computed = 0, reused = 0, failed = 0;
  std::set<std::int64_t> counted; // ids of the runs already in the counts
};

class Evaluator {
public:
  /// Runs go to `executor`; nullptr: a LocalExecutor with `jobs` threads owned by the Evaluator.
  /// `simulator` may be null when every run names its own.
  Evaluator(const Simulator* simulator, db::Store& store, db::CampaignId campaign, int jobs,
            const ProgressCallback& progress, Tally& tally, Executor* executor = nullptr);

  /// Evaluates `runs`: records them as planned (pending rows), then claims each in order; stored
  /// results are served, claimed runs go to the workers, and each result is committed here as it
  /// arrives (done with its responses, or failed with its reason) before the next one is
  /// written. With stop_on_failure nothing new is started after the first failure. Returns one
  /// observation per run, in the order of `runs`. If Simulator::run throws, the runs in flight
  /// are committed, the failing one is marked interrupted, and the exception is rethrown.
  std::vector<Observation> evaluate(const std::vector<PlannedRun>& runs, Progress::Stage stage,
                                    int round, bool stop_on_failure);

private:
  const Simulator* simulator_;
  db::Store& store_;
  db::CampaignId campaign_;
  const ProgressCallback& progress_;
  Tally& tally_;
  std::unique_ptr<LocalExecutor> own_;
  Executor& executor_;
};

} // namespace demcal::calibration::detail
