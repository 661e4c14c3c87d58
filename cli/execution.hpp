#pragma once
// How the campaign commands (`calibrate`, `campaigns run`; later `diagnose` and `synth`) compute
// their runs: the --executor and --jobs flags, the parallelism chosen for this process, and on an
// MPI job the split between rank 0 (the campaign loop, the store, all output) and the worker
// ranks (simulations only). docs/cluster.md.
//
// A command plugs in as cmd_campaign_run.cpp does:
//   Execution exec(read_execution_args(args), "demcal campaigns run");  // before any thread
//                                                       // starts: MPI and Ctrl-C handling here
//   auto prepare = [&] { return prepare_campaign(doc, label, registry, exec.jobs(), progress); };
//   if (!exec.primary()) return exec.serve(prepare);    // worker ranks end here
//   PreparedCampaign c = exec.finish(prepare());        // rank 0 / local: attaches the executor
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "args.hpp"
#include "demcal/calibration/campaign.hpp"
#include "demcal/calibration/config.hpp"
#include "demcal/calibration/executor.hpp"
#include "demcal/calibration/parallelism.hpp"

namespace demcal::cli {

struct ExecutionArgs {
  std::string executor = "local"; ///< "local" or "mpi"
  std::optional<int> jobs;        ///< --jobs: runs at a time (per worker rank under MPI)
};

/// Reads --executor local|mpi and --jobs N (1..256); InputError for another executor.
ExecutionArgs read_execution_args(Args& args);

/// What calibration::choose_parallelism needs to know about a simulator: the FT4 threads each run
/// (its "threads" key), with the preset's (or the "fill") pair count times two spheres.
calibration::RunShape run_shape(const calibration::Simulator& simulator, std::size_t runs);

/// A campaign built for this process: the file (owning the simulator), the Campaign over it and
/// the parallelism chosen for this process's cores.
struct PreparedCampaign {
  std::unique_ptr<calibration::CampaignFile> file;
  std::unique_ptr<calibration::Campaign> campaign;
  calibration::ParallelChoice choice;
};

/// Parses the campaign document, chooses the parallelism for this process's cores, and, when the
/// simulator threads its runs and the document does not fix "threads", writes the chosen thread
/// count into the simulator object (the thread count is outside every hash: it changes no
/// result). `jobs`: --jobs; the campaign is built with choice.jobs local threads.
PreparedCampaign prepare_campaign(nlohmann::json doc, const std::string& file,
                                  const calibration::SimulatorRegistry& registry,
                                  std::optional<int> jobs, calibration::ProgressCallback progress);

class Execution {
public:
  /// Starts MPI for --executor mpi (InputError, exit status 2, when this demcal was built without
  /// MPI, or the job has a single rank), and takes over SIGINT (Ctrl-C), SIGTERM and SIGHUP for
  /// the rest of the process: on the first of them the runs in flight are marked interrupted in
  /// the store (db::interrupt_claimed_runs), `who` says on stderr how to resume (the same command
  /// line), and the process exits at once with 128 + the signal. It does not wait for the runs in
  /// flight: a DEM run cannot be cancelled, and one can take minutes. Must be constructed before
  /// any other thread starts, so that every thread inherits the blocked signals.
  explicit Execution(ExecutionArgs args, std::string who = "demcal");
  ~Execution();
  Execution(const Execution&) = delete;
  Execution& operator=(const Execution&) = delete;

  /// Whether this process runs the campaign loop and prints: always for the local executor, rank
  /// 0 under MPI.
  bool primary() const;
  std::optional<int> jobs() const { return args_.jobs; }
  const std::string& executor_name() const { return args_.executor; }

  /// Worker ranks: builds the campaign as rank 0 does (so that bad input fails alike on every
  /// rank) and serves runs until rank 0 stops; a failure to build is sent to rank 0, which
  /// reports it and exits with the job's status. Returns this rank's exit status (0); prints
  /// nothing.
  int serve(const std::function<PreparedCampaign()>& prepare);
  /// Rank 0 or local: under MPI, collects the workers and rebuilds the campaign with the MPI
  /// executor attached (InputError when a worker failed to set up or built another simulator).
  PreparedCampaign finish(PreparedCampaign prepared, calibration::ProgressCallback progress);
  /// One line for the report: where the runs go and why.
  std::string describe(const PreparedCampaign& prepared) const;

  // Commands that compute the runs of several simulators (diagnose, synth) plug in so:
  //   Execution exec(read_execution_args(args), "demcal diagnose");
  //   ... parse and validate (rank 0 and the workers alike) ...
  //   if (!exec.primary()) return exec.serve_described(registry, choice); // worker ranks
  //   options.executors = exec.executors();  // rank 0 / local; stderr: exec.describe_executors()

  /// Worker ranks: serves the runs of the simulators rank 0 describes, built with `registry`,
  /// `choice.jobs` at a time, until rank 0 stops. Returns this rank's exit status (0); prints
  /// nothing.
  int serve_described(const calibration::SimulatorRegistry& registry,
                      const calibration::ParallelChoice& choice);
  /// Rank 0 or local: under MPI, collects the worker ranks (InputError when one failed to set up)
  /// and returns the factory of executors over them, one pool shared by all; for the local
  /// executor an empty factory (the command's own threads, --jobs).
  calibration::ExecutorFactory executors();
  /// One line: "executor: mpi, <the pool>" or "executor: local, <local>" (the command's words
  /// for its own threads).
  std::string describe_executors(const std::string& local) const;

private:
  // The MPI session and rank 0's executor (execution.cpp): defined only where demcal was built
  // with cluster/, so this header needs neither MPI nor cluster/.
  struct Mpi;
  ExecutionArgs args_;
  std::unique_ptr<Mpi> mpi_;
};

} // namespace demcal::cli
