#pragma once
// Where the runs of a campaign are computed (docs/cluster.md): the Executor is the part of the
// evaluation loop that turns (parameters, seed) into a SimulationResult somewhere, while the loop
// itself (evaluator.cpp) stays the only writer of the store, in the calling thread.
//
//   LocalExecutor  worker threads in this process (`--jobs N`, the default executor);
//   MpiExecutor    the other ranks of an MPI job (cluster/, `--executor mpi`); it lives in its own
//                  library so that this one never needs MPI headers.
//
// An executor never touches the store and never decides anything about a result: it only moves
// work and results. So every executor gives the same stored results, as long as it runs the same
// simulator (same configuration()) and returns the result's doubles bit for bit.
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "demcal/calibration/simulator.hpp"

namespace demcal::calibration {

/// A simulator together with the "simulator" object a registry builds it from (SimulatorRegistry::
/// make): what an executor computing runs in other processes sends them, so that each builds the
/// same simulator (an MPI worker rank checks that its rebuild has the same identity).
struct SimulatorSource {
  const Simulator* simulator = nullptr;
  nlohmann::json source;
};

/// One run handed to an executor; `task` is the caller's handle and comes back with the result.
struct RunTask {
  std::size_t task = 0;
  Parameters parameters;
  std::int64_t seed = 0;
  /// The simulator of this run, for executors that compute the runs of several simulators (the
  /// truth generator's beds and mixers); null: the executor's own. Must outlive the run.
  const SimulatorSource* simulator = nullptr;
};

/// A finished run: the simulator's result, or what Simulator::run threw (then `result` is empty).
struct RunCompletion {
  std::size_t task = 0;
  SimulationResult result;
  std::exception_ptr error;
};

class Executor {
public:
  Executor() = default;
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;
  virtual ~Executor();

  /// "local", "mpi": for reports.
  virtual std::string name() const = 0;
  /// One line saying where runs go, e.g. "2 worker threads" or "3 ranks on 2 hosts, 6 slots".
  virtual std::string describe() const = 0;
  /// Runs that may be in flight at once (>= 1); the loop never submits more.
  virtual int slots() const = 0;
  /// Starts a run. Never blocks on the run itself.
  virtual void submit(RunTask task) = 0;
  /// Blocks until a submitted run is finished; runs come back in the order they finish. Must not
  /// be called with nothing in flight.
  virtual RunCompletion wait() = 0;
};

/// Makes the executor for the runs of commands that compute several simulators' runs (diagnose,
/// synth): `own` is the simulator whose runs it computes when a task names none (null: every task
/// names its own). A factory that returns null leaves the caller's local default in place.
using ExecutorFactory = std::function<std::unique_ptr<Executor>(const SimulatorSource* own)>;

/// Computes `tasks` on `executor`, at most its slots at a time, and returns their completions in
/// the order of `tasks` (not of finishing); `done` is told of each as it finishes. An exception
/// of Simulator::run is left in its completion, for the caller to handle; the tasks' `task`
/// handles must be distinct.
std::vector<RunCompletion> run_tasks(Executor& executor, const std::vector<RunTask>& tasks,
                                     const std::function<void(const RunCompletion&)>& done = {});

/// A fixed pool of threads in this process calling Simulator::run (which must be thread-safe).
/// Destroying it lets the runs in flight finish (a simulation cannot be cancelled) and drops the
/// submitted runs that have not started: nobody would commit them.
class LocalExecutor final : public Executor {
public:
  LocalExecutor(const Simulator& simulator, int threads);
  /// Without a simulator of its own: every task names its simulator.
  explicit LocalExecutor(int threads);
  ~LocalExecutor() override;

  std::string name() const override { return "local"; }
  std::string describe() const override;
  int slots() const override { return static_cast<int>(threads_.size()); }
  void submit(RunTask task) override;
  RunCompletion wait() override;
  /// A finished run if there is one, without blocking: for loops that also wait on something
  /// else (an MPI worker rank also listens to rank 0).
  std::optional<RunCompletion> try_wait();

private:
  void work();

  const Simulator* simulator_ = nullptr;
  std::mutex mutex_;
  std::condition_variable has_task_, has_done_;
  std::deque<RunTask> tasks_;
  std::deque<RunCompletion> done_;
  bool closing_ = false;
  std::vector<std::thread> threads_;
};

} // namespace demcal::calibration
