#pragma once
// Campaigns across the ranks of an MPI job (docs/cluster.md): `mpirun -np K demcal calibrate ...
// --executor mpi`. Rank 0 runs the campaign loop as it always does and alone owns the run store;
// its Executor is an MpiExecutor, which hands plan points to ranks 1..K-1 and receives their
// results. Every other rank builds the same simulator from the same command line and serves runs
// (serve_runs) until rank 0 stops it. Only rank 0 writes, so the store's guarantees are those of a
// local campaign: each result is committed as it arrives, and a job that Open MPI aborted because
// a rank died leaves only the runs in flight `running`, which the same command run again marks
// interrupted and computes once more.
//
// This header names no MPI type: the CLI and the tests include it without the MPI headers; only
// cluster/src sees <mpi.h>. Messages carry the doubles as their bytes, so a result computed on a
// worker is the result the local executor would have stored, bit for bit (all ranks run the same
// demcal binary on the same architecture).
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "demcal/calibration/executor.hpp"
#include "demcal/calibration/parallelism.hpp"
#include "demcal/calibration/simulator.hpp"

namespace demcal::cluster {

/// MPI for the lifetime of a command (MPI_Init_thread with MPI_THREAD_FUNNELED: only the main
/// thread calls MPI, the worker threads of a rank only simulate). One per process.
///
/// On destruction rank 0 releases the workers an MpiExecutor did not (a command that failed
/// before it got one): it receives their hellos and tells them to stop, so that no rank waits for
/// ever. A worker rank destroyed during an exception while rank 0 may still be waiting for it
/// calls MPI_Abort: the job ends instead of hanging.
class MpiSession {
public:
  MpiSession();
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool primary() const { return rank_ == 0; }
  /// This process's host name, for messages.
  const std::string& host() const { return host_; }

  /// Rank 0: receives the hello of every worker not yet released and sends it the stop message.
  /// Never throws (it runs in destructors).
  void release_workers() noexcept;
  /// Rank 0: the workers got their hellos received and the stop message by other means (an
  /// MpiExecutor).
  void mark_released() { released_ = true; }
  /// Worker ranks: set once this rank has answered rank 0's stop (serve_runs or decline
  /// returned), so that destruction needs no abort.
  void mark_finished() { finished_ = true; }

private:
  int rank_ = 0, size_ = 1;
  std::string host_;
  bool released_ = false, finished_ = false;
};

/// What a worker rank told rank 0 when it joined.
struct WorkerInfo {
  int rank = 0;
  std::string host;
  int slots = 1;           ///< runs it computes at a time
  int threads_per_run = 1; ///< threads inside each run
  unsigned cores = 1;      ///< the cores it may use
};

/// Rank 0's side of the worker ranks: their hellos, the runs in flight on each, and the
/// simulators each has been told of. The constructor collects every worker's hello and throws
/// InputError when a worker could not set up (its message, with its rank and host) or, for
/// workers that built their own simulator from the command line (serve_runs), built one whose
/// identity (kind, fidelity, material, configuration) differs from `own_identity`: the input files
/// differ between hosts, and its results would be stored as another computation's. An empty
/// `own_identity`: the workers serve described simulators only (serve_described_runs), which
/// rank 0 sends them, as each is first needed, as the "simulator" object they are built from.
/// Destruction waits for the runs in flight (a simulation cannot be cancelled) and stops the
/// workers.
class MpiPool {
public:
  MpiPool(MpiSession& session, const std::string& own_identity);
  ~MpiPool();
  MpiPool(const MpiPool&) = delete;
  MpiPool& operator=(const MpiPool&) = delete;

  int slots() const { return slots_; }
  /// "2 worker ranks on 1 host, 2 runs at a time (rank 1 on h: 1 x 1 thread of 2 cores; ...)".
  std::string describe() const;
  const std::vector<WorkerInfo>& workers() const { return workers_; }
  /// The number under which the workers know this simulator (its identity: two sources of one
  /// computation share it); 0 is the workers' own simulator (serve_runs).
  std::uint32_t index_of(const calibration::SimulatorSource& simulator);
  /// Sends the run to the worker with the most free slots, telling it of the simulator first when
  /// it has not been yet. `task.task` must not be in flight.
  void submit(std::uint32_t simulator, const calibration::RunTask& task);
  /// Blocks until a run in flight is finished.
  calibration::RunCompletion wait();
  bool busy() const { return !task_worker_.empty(); }

private:
  MpiSession& session_;
  std::vector<WorkerInfo> workers_;
  std::vector<int> in_flight_;             // per worker (index rank - 1)
  std::map<std::size_t, int> task_worker_; // task -> rank
  int slots_ = 0;
  std::map<std::string, std::uint32_t> index_; // identity -> simulator number
  std::vector<std::string> identities_;        // simulator number - 1 -> identity
  std::vector<std::string> sources_;           // simulator number - 1 -> its object, as text
  std::vector<std::vector<bool>> told_;        // per worker: simulator number - 1 -> told
};

/// Rank 0's executor: the runs of the campaign go to the worker ranks, at most each worker's
/// slots at a time.
class MpiExecutor final : public calibration::Executor {
public:
  /// For workers that built `simulator` themselves from the same command line (serve_runs): owns
  /// its MpiPool, built with the simulator's identity.
  MpiExecutor(MpiSession& session, const calibration::Simulator& simulator);
  /// On a shared pool of workers that serve described simulators: runs of tasks without a
  /// simulator of their own are runs of `own` (null: every task names its simulator). Both must
  /// outlive the executor. Destruction waits for this executor's runs in flight.
  MpiExecutor(MpiPool& pool, const calibration::SimulatorSource* own);
  ~MpiExecutor() override;

  std::string name() const override { return "mpi"; }
  std::string describe() const override { return pool_->describe(); }
  int slots() const override { return pool_->slots(); }
  void submit(calibration::RunTask task) override;
  calibration::RunCompletion wait() override;

  const std::vector<WorkerInfo>& workers() const { return pool_->workers(); }

private:
  std::unique_ptr<MpiPool> owned_;
  MpiPool* pool_ = nullptr;
  const calibration::SimulatorSource* own_ = nullptr;
  bool workers_own_ = false; // tasks without a simulator run the workers' own (number 0)
  std::size_t in_flight_ = 0;
};

/// Worker ranks (rank >= 1): announces the simulator's identity and `choice` to rank 0, then
/// computes the runs rank 0 sends, `choice.jobs` at a time with a LocalExecutor, and sends each
/// result back as it finishes, until rank 0 says stop. An exception of Simulator::run is a
/// result here too: it travels to rank 0 (its kind and message), which handles it as a local
/// campaign would.
void serve_runs(MpiSession& session, const calibration::Simulator& simulator,
                const calibration::ParallelChoice& choice);

/// Worker ranks of commands that compute the runs of several simulators (diagnose, synth): as
/// serve_runs, with no simulator of its own; each simulator rank 0 describes is built with
/// `registry` and kept for the rest of the job. A description that fails to build here, or builds
/// a simulator of another identity than rank 0's (a file that differs on this host), makes every
/// run of it an InputError that names this rank and host.
void serve_described_runs(MpiSession& session, const calibration::SimulatorRegistry& registry,
                          const calibration::ParallelChoice& choice);

/// Worker ranks whose set-up failed (bad input, a file missing on this host): sends `message`
/// (`input_error`: an InputError, exit status 2) to rank 0 in place of the hello and waits for
/// rank 0 to stop the job; rank 0 reports it.
void decline(MpiSession& session, bool input_error, const std::string& message);

/// The identity of a simulator's runs (what the run store hashes besides parameters and seed),
/// hashed: equal on two ranks exactly when their runs are the same computation.
std::string simulator_identity(const calibration::Simulator& simulator);

} // namespace demcal::cluster
