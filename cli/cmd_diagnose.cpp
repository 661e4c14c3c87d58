// demcal diagnose --data FILE|DIR [--material M | --calibration ID[,ID...]] [--parameters M=FILE]
//   [--holdout SPEC] [--fidelity F] [--jobs N] [--executor local|mpi] [--db FILE] [--out DIR]
//   [--replicas N] [--input-samples N] [--u-num F] [--candidates LIST|none] [--test-split SPEC]
//   [--no-base-refit] [--screen N] [--search-replicas N]:
//   where the sim-to-real gap lies and which candidate effect explains it
//   (diagnosis/diagnose.hpp, docs/diagnosis.md; --executor mpi: docs/cluster.md). Parsing,
//   wiring and printing only.
#if defined(DEMCAL_HAVE_EXPERIMENTS) && defined(DEMCAL_HAVE_DIAGNOSIS)
#include <cstdio>
#include <string>

#include "commands.hpp"
#include "demcal/calibration/parallelism.hpp"
#include "demcal/db/store.hpp"
#include "demcal/diagnosis/diagnose.hpp"
#include "demcal/util/error.hpp"
#include "execution.hpp"
#include "registry.hpp"

namespace demcal::cli {

namespace {

// The command table's usage (commands.cpp), the one `demcal diagnose --help` prints.
const std::string kUsage = usage_line("diagnose");

} // namespace

int cmd_diagnose(Args& args) {
  diagnosis::DiagnoseOptions o;
  const auto data = args.value("--data");
  const auto material = args.value("--material");
  const auto calibration = args.value("--calibration");
  const auto parameters = args.value("--parameters");
  o.holdout = args.value("--holdout", "");
  o.effects_file = args.value("--effects", "");
  o.fidelity = args.value("--fidelity", o.fidelity);
  const ExecutionArgs exec_args = read_execution_args(args);
  o.db = args.value("--db", db::kDefaultStorePath);
  o.out = args.value("--out", "diagnosis");
  o.replicas = static_cast<int>(args.integer("--replicas", o.replicas, 1, 50));
  o.input_samples = static_cast<int>(args.integer("--input-samples", o.input_samples, 0, 50));
  const auto u_num = args.value("--u-num");
  const auto stroke = args.value("--stroke");
  const auto candidates = args.value("--candidates");
  o.test_split = args.value("--test-split", "");
  o.refit_base = !args.flag("--no-base-refit");
  o.screen = static_cast<int>(args.integer("--screen", o.screen, 0, 100));
  o.search_replicas = static_cast<int>(args.integer("--search-replicas", o.search_replicas, 1, 50));
  args.finish();
  if (candidates) {
    o.candidates = std::vector<std::string>();
    if (*candidates != "none") {
      std::size_t pos = 0;
      while (pos <= candidates->size()) {
        const std::size_t comma = std::min(candidates->find(',', pos), candidates->size());
        const std::string name = candidates->substr(pos, comma - pos);
        if (name.empty())
          throw InputError("option --candidates: an empty effect name in \"" + *candidates +
                           "\" (a list EFFECT,EFFECT,... or none)");
        o.candidates->push_back(name);
        pos = comma + 1;
      }
    }
  }
  if (!data) throw InputError(std::string("diagnose needs --data FILE|DIR; usage: ") + kUsage);
  o.data = *data;
  if (material) o.materials = {*material};
  if (calibration) {
    std::size_t pos = 0;
    while (pos <= calibration->size()) {
      const std::size_t comma = std::min(calibration->find(',', pos), calibration->size());
      const std::string item = calibration->substr(pos, comma - pos);
      std::size_t used = 0;
      long long id = 0;
      try {
        id = std::stoll(item, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (item.empty() || used != item.size() || id < 1)
        throw InputError("option --calibration: \"" + item +
                         "\" is not a calibration id (a positive integer; a list ID,ID,... gives "
                         "one per material)");
      o.calibrations.push_back(id);
      pos = comma + 1;
    }
  }
  if (parameters) {
    std::string list = *parameters;
    std::size_t pos = 0;
    while (pos <= list.size()) {
      const std::size_t comma = std::min(list.find(',', pos), list.size());
      const std::string item = list.substr(pos, comma - pos);
      const std::size_t eq = item.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
        throw InputError("option --parameters: \"" + item + "\" is not MATERIAL=FILE");
      o.parameter_files[item.substr(0, eq)] = item.substr(eq + 1);
      pos = comma + 1;
    }
  }
  if (u_num) {
    try {
      o.u_num = std::stod(*u_num);
    } catch (const std::exception&) {
      throw InputError("option --u-num: \"" + *u_num + "\" is not a number");
    }
    if (!(o.u_num >= 0.0 && o.u_num <= 1.0))
      throw InputError("option --u-num: " + *u_num + " is outside [0, 1] (a fraction)");
  }
  if (stroke) {
    try {
      o.stroke_mm = std::stod(*stroke);
    } catch (const std::exception&) {
      throw InputError("option --stroke: \"" + *stroke + "\" is not a number of mm");
    }
  }
  // Before any thread starts (execution.hpp); the worker ranks of an MPI job only serve runs:
  // rank 0 checks the input and reports.
  Execution exec(exec_args, "demcal diagnose");
  if (!exec.primary()) {
    // The predictions run one thread each (the FT4 threads nothing below its one-thread size).
    calibration::RunShape shape;
    shape.runs = 1u << 20;
    return exec.serve_described(
        simulator_registry(),
        calibration::choose_parallelism(calibration::usable_cores(), shape, exec_args.jobs));
  }
  o.jobs = exec_args.jobs.value_or(1);
  // Everything checkable is checked before the first simulation (exit status 2).
  diagnosis::validate(o);
  o.executors = exec.executors();
  std::fprintf(stderr, "demcal diagnose: %s\n",
               exec.describe_executors(std::to_string(o.jobs) + " run" + (o.jobs == 1 ? "" : "s") +
                                       " at a time in this process")
                   .c_str());
  const diagnosis::DiagnoseResult r =
      diagnosis::diagnose(o, simulator_registry(), [](const diagnosis::DiagnoseProgress& p) {
        std::fprintf(stderr, "demcal diagnose: %s\n", p.message.c_str());
        std::fflush(stderr);
      });
  for (const std::string& line : r.summary)
    std::printf("%s\n", line.c_str());
  std::printf("outputs in %s/ (diagnosis.json, report.md, SVG plots)\n", o.out.c_str());
  return 0;
}

} // namespace demcal::cli
#endif
