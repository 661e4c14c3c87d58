#include "execution.hpp"

#include <utility>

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
  // Declared in this order so that the executor (which stops the workers) goes first.
  cluster::MpiSession session;
  std::unique_ptr<cluster::MpiExecutor> executor;
};
#else
struct Execution::Mpi {};
#endif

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

Execution::Execution(ExecutionArgs args) : args_(std::move(args)) {
  if (args_.executor != "mpi") return;
#ifdef DEMCAL_HAVE_CLUSTER
  mpi_ = std::make_unique<Mpi>();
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

std::string Execution::describe(const PreparedCampaign& prepared) const {
#ifdef DEMCAL_HAVE_CLUSTER
  if (mpi_ && mpi_->executor) return "executor: mpi, " + mpi_->executor->describe();
#endif
  return "executor: local, " + prepared.choice.describe();
}

} // namespace demcal::cli
