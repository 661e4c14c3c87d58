// demcal synth --truth TRUTH.json --out DATASET.json|DIR [--fidelity F] [--seed N] [--threads N]
//   [--jobs N] [--executor local|mpi] [--db FILE] [--source TEXT] [--update DATA_DIR]: the truth
//   generator
//   (experiments/synth.hpp, docs/truth.md; --executor mpi: docs/cluster.md).
// demcal effects: the effect library's table (experiments/effects.hpp, docs/effects.md).
// Parsing, wiring and printing only.
#ifdef DEMCAL_HAVE_EXPERIMENTS
#include <algorithm>
#include <cstdio>
#include <string>

#include "commands.hpp"
#include "demcal/calibration/parallelism.hpp"
#include "demcal/experiments/effects.hpp"
#include "demcal/experiments/ft4_parameters.hpp"
#include "demcal/experiments/mixer.hpp"
#include "demcal/experiments/synth.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "execution.hpp"
#include "progress.hpp"
#include "registry.hpp"

namespace demcal::cli {

namespace {

// The command table's usage (commands.cpp), the one `demcal synth --help` prints.
const std::string kUsage = usage_line("synth");

} // namespace

int cmd_synth(Args& args) {
  const auto truth_file = args.value("--truth");
  const auto out = args.value("--out");
  const auto fidelity = args.value("--fidelity");
  const auto source = args.value("--source");
  const auto update = args.value("--update");
  const auto db = args.value("--db");
  const long long seed = args.integer("--seed", -1, -1, (1LL << 53));
  const long long threads = args.integer("--threads", 1, 1, 256);
  const ExecutionArgs exec_args = read_execution_args(args);
  args.finish();
  // Before any thread starts (execution.hpp); the worker ranks of an MPI job only serve runs:
  // rank 0 reads the truth and writes the dataset.
  Execution exec(exec_args, "demcal synth");
  if (!exec.primary()) {
    calibration::ParallelChoice choice;
    choice.cores = calibration::usable_cores();
    choice.threads_per_run = static_cast<int>(threads);
    choice.jobs = exec_args.jobs.value_or(
        std::max(1, static_cast<int>(choice.cores) / static_cast<int>(threads)));
    choice.reason = "--threads per simulation, the cores left over as simulations at a time";
    return exec.serve_described(simulator_registry(), choice);
  }
  if (!truth_file || !out)
    throw InputError(std::string("synth needs --truth TRUTH.json and --out DATASET.json|DIR; "
                                 "usage: ") +
                     kUsage);
  if (fidelity) {
    experiments::ft4_preset(*fidelity);
    experiments::mixer_preset(*fidelity);
  }
  // The whole truth is validated before the first simulation.
  const experiments::Truth truth = experiments::load_truth(*truth_file);
  experiments::SynthOptions o;
  if (fidelity) o.fidelity = *fidelity;
  if (seed >= 0) o.seed = static_cast<std::uint64_t>(seed);
  o.threads = static_cast<int>(threads);
  o.jobs = exec_args.jobs.value_or(1);
  o.executors = exec.executors();
  if (source) o.source = *source;
  if (db) o.db = *db;
  std::printf("truth %s: %zu powders, %zu mixing experiments, fidelity %s\n", truth.name.c_str(),
              truth.powders.size(), truth.mixing.size(),
              (fidelity ? *fidelity : truth.fidelity).c_str());
  std::fprintf(stderr, "demcal synth: %s\n",
               exec.describe_executors(std::to_string(o.jobs) + " simulation" +
                                       (o.jobs == 1 ? "" : "s") + " at a time x " +
                                       std::to_string(o.threads) + " thread" +
                                       (o.threads == 1 ? "" : "s") + " in this process")
                   .c_str());
  std::fflush(stdout);
  experiments::SynthDataset d;
  try {
    d = experiments::synthesize(truth, o, [](const experiments::SynthProgress& p) {
      std::fprintf(stderr, "demcal synth: [%d/%d] %s (%s elapsed)\n", p.index + 1, p.count,
                   p.what.c_str(), clock_text(p.wall_time).c_str());
      std::fflush(stderr);
    });
  } catch (const experiments::SynthFailure& e) {
    // A failed simulation is the run's outcome, not demcal's fault (docs/truth.md: exit 1).
    std::fprintf(stderr, "demcal synth: error: %s; nothing written%s\n", e.what(),
                 db ? (" (the run is stored as failed in " + *db + ")").c_str() : "");
    return 1;
  }
  experiments::write_synth_dataset(d, *out);
  if (update)
    for (const std::string& f : experiments::update_data_directory(d, *update))
      std::printf("updated %s\n", f.c_str());
  for (const std::string& line : d.log)
    std::printf("  %s\n", line.c_str());
  if (db)
    std::printf("store %s: %zu of %zu simulations served from it\n", db->c_str(), d.reused,
                d.log.size());
  std::printf("dataset: %zu material and %zu mixing documents -> %s (%s wall)\n",
              d.materials.size(), d.mixing.size(), out->c_str(), clock_text(d.wall_time).c_str());
  return 0;
}

int cmd_effects(Args& args) {
  const bool markdown = args.flag("--markdown");
  args.finish();
  if (markdown) {
    std::fputs(experiments::effect_table_markdown().c_str(), stdout);
    return 0;
  }
  for (const experiments::EffectDefinition& d : experiments::effect_library()) {
    std::printf("%-20s %-10s %s%s\n", d.name.c_str(), experiments::to_string(d.role),
                d.represents.c_str(), d.measurement_only ? " [measurement only]" : "");
    for (const experiments::EffectParameter& p : d.params)
      std::printf("    %-22s default %-8s range [%s, %s] %s: %s\n", p.name.c_str(),
                  fmt_g(p.default_value, 6).c_str(), fmt_g(p.lo, 6).c_str(), fmt_g(p.hi, 6).c_str(),
                  p.unit.c_str(), p.meaning.c_str());
  }
  return 0;
}

} // namespace demcal::cli
#endif
