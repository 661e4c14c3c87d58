// demcal simulate --scenario FILE.json --out DIR
#include <cstdio>

#include "commands.hpp"
#include "demcal/engine/output.hpp"
#include "demcal/engine/scenario.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::cli {

int cmd_simulate(Args& args) {
  const auto scenario = args.value("--scenario");
  const std::string out = args.value("--out", "out");
  const auto threads = args.integer("--threads", -1, 0, 1024);
  args.finish();
  if (!scenario) throw InputError("simulate needs --scenario FILE.json (see docs/scenario.md)");

  engine::Scenario sc = engine::load_scenario(*scenario);
  if (threads >= 0) sc.setup.threads = static_cast<int>(threads);
  engine::Simulation sim(sc.setup);
  engine::Recorder rec(out, sc, sim.dt());
  rec.observe(sim);
  const engine::RunSummary run = sim.run(sc.duration, [&](const engine::Simulation& s) {
    rec.observe(s);
    return true;
  });
  rec.write_summary(sim, run, "summary.json");
  std::printf(
      "scenario %s: %s after %ld steps, %s s simulated, %s s wall, %zu particles, %d threads\n",
      sc.name.c_str(), engine::to_string(run.status), run.steps, fmt_g(run.time, 6).c_str(),
      fmt_g(run.wall_seconds, 4).c_str(), sim.particles().size(), run.threads);
  if (run.status != engine::RunStatus::completed) {
    std::fprintf(stderr, "demcal simulate: run failed: %s\n", run.reason.c_str());
    return 1;
  }
  std::printf("outputs in %s/\n", out.c_str());
  return 0;
}

} // namespace demcal::cli
