#pragma once
// Evaluation of batches of runs: worker threads simulate, the calling thread is the only writer
// of the store (internal to demcal::calibration).
#include <Eigen/Core>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <exception>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "demcal/calibration/campaign.hpp"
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

/// Fixed pool of worker threads running Simulator::run. Tasks go in, results come out in the
/// order they finish; the pool never touches the store.
class WorkerPool {
public:
  WorkerPool(const Simulator& simulator, int threads);
  /// Lets the tasks in flight finish (a simulation cannot be cancelled), then joins.
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  struct Done {
    std::size_t task = 0;
    SimulationResult result;
    std::exception_ptr error; ///< what Simulator::run threw, if it threw
  };

  void submit(std::size_t task, Parameters parameters, std::int64_t seed);
  /// Blocks until a submitted task is finished.
  Done wait();

private:
  struct Task {
    std::size_t task;
    Parameters parameters;
    std::int64_t seed;
  };
  void work();

  const Simulator& simulator_;
  std::mutex mutex_;
  std::condition_variable has_task_, has_done_;
  std::deque<Task> tasks_;
  std::deque<Done> done_;
  bool closing_ = false;
  std::vector<std::thread> threads_;
};

/// Counters over a whole campaign call.
struct Tally {
  std::size_t computed = 0, reused = 0, failed = 0;
};

class Evaluator {
public:
  Evaluator(const Simulator& simulator, db::Store& store, db::CampaignId campaign, int jobs,
            const ProgressCallback& progress, Tally& tally);

  /// Evaluates `runs`: records them as planned (pending rows), then claims each in order; stored
  /// results are served, claimed runs go to the workers, and each result is committed here as it
  /// arrives (done with its responses, or failed with its reason) before the next one is
  /// written. With stop_on_failure nothing new is started after the first failure. Returns one
  /// observation per run, in the order of `runs`. If Simulator::run throws, the runs in flight
  /// are committed, the failing one is marked interrupted, and the exception is rethrown.
  std::vector<Observation> evaluate(const std::vector<PlannedRun>& runs, Progress::Stage stage,
                                    int round, bool stop_on_failure);

private:
  const Simulator& simulator_;
  db::Store& store_;
  db::CampaignId campaign_;
  int jobs_;
  const ProgressCallback& progress_;
  Tally& tally_;
  WorkerPool pool_;
};

} // namespace demcal::calibration::detail
