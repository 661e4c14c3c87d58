#include "execution.hpp"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <thread>
#include <utility>

#include "demcal/db/store.hpp"
#include "demcal/util/error.hpp"
#ifdef DEMCAL_HAVE_CLUSTER
#include "demcal/cluster/mpi_executor.hpp"
#endif
#ifdef DEMCAL_HAVE_EXPERIMENTS
#include "demcal/experiments/ft4_simulator.hpp"
#endif

namespace demcal::cli {

#ifdef DEMCAL_HAVE_CLUSTER
struct Execution::Mpi {
  // Declared in this order so that the executor and the pool (which stop the workers) go first.
  cluster::MpiSession session;
  std::unique_ptr<cluster::MpiPool> pool; // diagnose, synth
  std::unique_ptr<cluster::MpiExecutor> executor;
};
#else
struct Execution::Mpi {};
#endif

namespace {

/// `arg` as a POSIX shell reads it back: as it is when it has no special character, else quoted.
std::string shell_word(const std::string& arg) {
  const char* plain = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_./=:,+@%";
  if (!arg.empty() && arg.find_first_not_of(plain) == std::string::npos) return arg;
  std::string q = "'";
  for (char ch : arg)
    q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

/// This process's command line, as typed again it resumes the campaign. Read from the kernel, so
/// that it is the one the user gave, argv[0] included.
std::string command_line() {
  std::ifstream f("/proc/self/cmdline", std::ios::binary);
  const std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::string line, arg;
  for (char ch : all) {
    if (ch != '\0') {
      arg += ch;
      continue;
    }
    if (!line.empty()) line += ' ';
    line += shell_word(arg);
    arg.clear();
  }
  return line;
}

const char* signal_name(int sig) {
  switch (sig) {
  case SIGINT:
    return "SIGINT (Ctrl-C)";
  case SIGTERM:
    return "SIGTERM";
  case SIGHUP:
    return "SIGHUP";
  }
  return "a signal";
}

sigset_t stop_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  return set;
}

/// The signals are blocked in every thread and received by one thread of their own (sigwait),
/// which may then use the store like any thread: a signal handler could not (SQLite, malloc and
/// stdio are not async-signal-safe).
void block_stop_signals() {
  const sigset_t set = stop_signals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

void watch_stop_signals(std::string who, bool report) {
  std::thread([who = std::move(who), report] {
    const sigset_t set = stop_signals();
    int sig = 0;
    while (sigwait(&set, &sig) != 0) {
    }
    const std::string name = signal_name(sig);
    const auto marked = db::interrupt_claimed_runs("interrupted by " + name +
                                                   "; re-run when the campaign is resumed");
    if (report) {
      std::size_t n = 0;
      std::string where;
      for (const auto& [path, count] : marked) {
        n += count;
        where += where.empty() ? " in store " : ", ";
        where += path;
      }
      const std::string runs = n == 0 ? std::string("no run was in flight")
                                      : std::to_string(n) + (n == 1 ? " run" : " runs") +
                                            " in flight marked interrupted" + where;
      // A progress bar may be open on a terminal: start on a line of its own.
      std::fprintf(stderr,
                   "%s%s: stopped by %s: %s; every finished run is kept in the store.\n"
                   "%s: to resume, run the same command again: %s\n",
                   ::isatty(STDERR_FILENO) == 1 ? "\n" : "", who.c_str(), name.c_str(),
                   runs.c_str(), who.c_str(), command_line().c_str());
    }
    // At once, without unwinding: the worker threads are inside simulations that cannot be
    // cancelled, and every committed result is already durable (synchronous=FULL).
    std::_Exit(128 + sig);
  }).detach();
}

} // namespace

ExecutionArgs read_execution_args(Args& args) {
  ExecutionArgs e;
  e.executor = args.value("--executor", e.executor);
  if (e.executor != "local" && e.executor != "mpi")
    throw InputError("--executor \"" + e.executor + "\" is not an executor (allowed: local, mpi)");
  if (const auto jobs = args.value("--jobs")) {
    // Through Args again for its range check and message.
    Args one({"--jobs", *jobs});
    e.jobs = static_cast<int>(one.integer("--jobs", 1, 1, 256));
  }
  return e;
}

calibration::RunShape run_shape(const calibration::Simulator& simulator, std::size_t runs) {
  calibration::RunShape s;
  s.runs = runs;
#ifdef DEMCAL_HAVE_EXPERIMENTS
  if (const auto* ft4 = dynamic_cast<const experiments::Ft4Simulator*>(&simulator)) {
    const experiments::Ft4Options& o = ft4->options();
    const long pairs = o.fill_pairs > 0 ? o.fill_pairs : experiments::ft4_preset(o.preset).pairs;
    s.threads_within_run = true;
    s.spheres = static_cast<std::size_t>(pairs) * (o.shape == "pair" ? 2 : 1);
  }
#else
  (void)simulator;
#endif
  return s;
}

PreparedCampaign prepare_campaign(nlohmann::json doc, const std::string& file,
                                  const calibration::SimulatorRegistry& registry,
                                  std::optional<int> jobs, calibration::ProgressCallback progress) {
  PreparedCampaign p;
  p.file =
      std::make_unique<calibration::CampaignFile>(calibration::parse_campaign(doc, file, registry));
  const std::size_t runs = calibration::make_campaign(*p.file, 1, progress).initial_runs();
  const calibration::RunShape shape = run_shape(*p.file->simulator, runs);
  // The document parsed, so "simulator" is an object; a "threads" it gives is the user's choice.
  const nlohmann::json& sim = doc.at("simulator");
  const bool fixed = sim.contains("threads");
  std::optional<int> threads;
  if (fixed) {
    const int t = sim.at("threads").get<int>();
    threads = t > 0 ? t : static_cast<int>(calibration::usable_cores()); // 0: all cores
  }
  p.choice = calibration::choose_parallelism(calibration::usable_cores(), shape, jobs, threads);
  if (shape.threads_within_run && !fixed) {
    doc["simulator"]["threads"] = p.choice.threads_per_run;
    p.file = std::make_unique<calibration::CampaignFile>(
        calibration::parse_campaign(doc, file, registry));
  }
  p.campaign = std::make_unique<calibration::Campaign>(
      calibration::make_campaign(*p.file, p.choice.jobs, std::move(progress)));
  return p;
}

Execution::Execution(ExecutionArgs args, std::string who) : args_(std::move(args)) {
  // Before MPI starts its own threads, so that they inherit the mask too.
  block_stop_signals();
  if (args_.executor != "mpi") {
    watch_stop_signals(std::move(who), true);
    return;
  }
#ifdef DEMCAL_HAVE_CLUSTER
  mpi_ = std::make_unique<Mpi>();
  // Worker ranks hold no store and print nothing: they only stop.
  watch_stop_signals(std::move(who), mpi_->session.primary());
  if (mpi_->session.size() < 2)
    throw InputError("--executor mpi needs at least 2 MPI ranks (rank 0 owns the store, the "
                     "others run simulations), this job has 1: start it with mpirun -np K or "
                     "srun -n K, K >= 2");
#else
  throw InputError("--executor mpi: this demcal was built without MPI (install Open MPI, e.g. "
                   "apt-get install openmpi-bin libopenmpi-dev, and configure again); use "
                   "--executor local");
#endif
}

Execution::~Execution() = default;

bool Execution::primary() const {
#ifdef DEMCAL_HAVE_CLUSTER
  return !mpi_ || mpi_->session.primary();
#else
  return true;
#endif
}

int Execution::serve(const std::function<PreparedCampaign()>& prepare) {
#ifdef DEMCAL_HAVE_CLUSTER
  DEMCAL_ASSERT(mpi_ && !mpi_->session.primary(), "serve() is for the worker ranks");
  PreparedCampaign p;
  try {
    p = prepare();
  } catch (const InputError& e) {
    // Rank 0 reports it (it has most likely failed the same way): one message, not one per rank.
    // This rank then exits 0 on purpose: mpirun aborts the job at the first non-zero exit, which
    // could kill rank 0 before it prints; rank 0's status (2 or 3) is the job's.
    cluster::decline(mpi_->session, true, e.what());
    return 0;
  } catch (const std::exception& e) {
    cluster::decline(mpi_->session, false, e.what());
    return 0;
  }
  cluster::serve_runs(mpi_->session, *p.file->simulator, p.choice);
  return 0;
#else
  (void)prepare;
  DEMCAL_ASSERT(false, "serve() without MPI");
#endif
}

PreparedCampaign Execution::finish(PreparedCampaign prepared,
                                   calibration::ProgressCallback progress) {
#ifdef DEMCAL_HAVE_CLUSTER
  if (!mpi_) return prepared;
  mpi_->executor = std::make_unique<cluster::MpiExecutor>(mpi_->session, *prepared.file->simulator);
  prepared.file->options.executor = mpi_->executor.get();
  prepared.campaign = std::make_unique<calibration::Campaign>(
      calibration::make_campaign(*prepared.file, 1, std::move(progress)));
#else
  (void)progress;
#endif
  return prepared;
}

int Execution::serve_described(const calibration::SimulatorRegistry& registry,
                               const calibration::ParallelChoice& choice) {
#ifdef DEMCAL_HAVE_CLUSTER
  DEMCAL_ASSERT(mpi_ && !mpi_->session.primary(), "serve_described() is for the worker ranks");
  cluster::serve_described_runs(mpi_->session, registry, choice);
  return 0;
#else
  (void)registry;
  (void)choice;
  DEMCAL_ASSERT(false, "serve_described() without MPI");
#endif
}

calibration::ExecutorFactory Execution::executors() {
#ifdef DEMCAL_HAVE_CLUSTER
  if (!mpi_) return {};
  DEMCAL_ASSERT(mpi_->session.primary(), "executors() is for rank 0");
  if (!mpi_->pool) mpi_->pool = std::make_unique<cluster::MpiPool>(mpi_->session, "");
  cluster::MpiPool* pool = mpi_->pool.get();
  return [pool](const calibration::SimulatorSource* own) -> std::unique_ptr<calibration::Executor> {
    return std::make_unique<cluster::MpiExecutor>(*pool, own);
  };
#else
  return {};
#endif
}

std::string Execution::describe_executors(const std::string& local) const {
#ifdef DEMCAL_HAVE_CLUSTER
  if (mpi_ && mpi_->pool) return "executor: mpi, " + mpi_->pool->describe();
#endif
  return "executor: local, " + local;
}

std::string Execution::describe(const PreparedCampaign& prepared) const {
#ifdef DEMCAL_HAVE_CLUSTER
  if (mpi_ && mpi_->executor) return "executor: mpi, " + mpi_->executor->describe();
#endif
  return "executor: local, " + prepared.choice.describe();
}

} // namespace demcal::cli
