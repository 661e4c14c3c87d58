// demcal campaigns run --config FILE.json: run or resume a calibration campaign (parsing, wiring,
// printing only; the loop is calibration/, docs/calibration.md; --executor mpi: docs/cluster.md).
//
// Everything in the campaign file is validated, and the whole plan checked against the simulator
// and the surrogate, before the store is opened: bad input leaves no row behind.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.hpp"
#include "demcal/calibration/campaign.hpp"
#include "demcal/calibration/config.hpp"
#include "demcal/calibration/simulator.hpp"
#include "demcal/db/store.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"
#include "execution.hpp"
#include "progress.hpp"
#include "registry.hpp"

namespace demcal::cli {

namespace {

// The command table's usage (commands.cpp), the one `demcal campaigns --help` prints.
const std::string kUsage = usage_line("campaigns");

} // namespace

int cmd_campaigns_run(Args& args) {
  const auto config = args.value("--config");
  const std::string path = args.value("--db", db::kDefaultStorePath);
  const ExecutionArgs exec_args = read_execution_args(args);
  const bool json = args.flag("--json");
  const auto action = args.positional(0); // "run", which is how cmd_campaigns got here
  const auto extra = args.positional(0);
  args.finish();
  DEMCAL_ASSERT(action && *action == "run", "cmd_campaigns_run called for another action");
  if (extra) throw InputError("campaigns run: unexpected argument \"" + *extra + "\"");
  if (!config) throw InputError(std::string("campaigns run needs --config; usage: ") + kUsage);

  // Under MPI every rank gets here; only rank 0 goes past serve() and prints.
  Execution exec(exec_args, "demcal campaigns run");
  // The simulator kinds this program knows: calibration's own table; experiments/ adds its table
  // of DEM lab tests here when it is built (docs/calibration.md, "How to add a simulator").
  const calibration::SimulatorRegistry registry = simulator_registry();
  auto printer = std::make_shared<CampaignProgressPrinter>("demcal campaigns run");
  const calibration::ProgressCallback progress = [printer](const calibration::Progress& p) {
    (*printer)(p);
  };
  auto prepare = [&] {
    return prepare_campaign(JsonNode::load_file(*config), *config, registry, exec.jobs(),
                            exec.primary() ? progress : calibration::ProgressCallback{});
  };
  if (!exec.primary()) return exec.serve(prepare);
  const PreparedCampaign prepared = exec.finish(prepare(), progress);
  const calibration::CampaignFile& file = *prepared.file;
  // How the runs are computed: stderr, like the progress, so that stdout stays the report (or
  // the one JSON document of --json).
  std::fprintf(stderr, "demcal campaigns run: %s\n", exec.describe(prepared).c_str());

  // Only now, with everything validated, is the store opened (and created when missing).
  db::Store store(path);
  const calibration::Summary s = prepared.campaign->run(store);
  printer->end_bar();

  const auto error = s.verified_error();
  if (json) {
    nlohmann::json j = s.to_json();
    j["tolerance"] = file.options.tolerance;
    j["store"] = store.path();
    j["executor"] = exec.executor_name();
    j["parallelism"] = exec.describe(prepared);
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s", s.report(file.options.targets).c_str());
    // The last line, for scripts: the best verified relative error of the campaign.
    if (error)
      std::printf("verified error: %s %%\n", fmt_f(100.0 * *error, 2).c_str());
    else
      std::printf("verified error: none (no verification run succeeded)\n");
  }
  return s.within_tolerance() ? 0 : 1;
}

} // namespace demcal::cli
