// demcal simulate --scenario FILE.json --out DIR   (and `simulate ft4 ...`: cmd_simulate_ft4.cpp)
#include <cstdio>

#include "commands.hpp"
#include "demcal/engine/output.hpp"
#include "demcal/engine/scenario.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::cli {

int cmd_simulate(Args& args) {
#ifdef DEMCAL_HAVE_EXPERIMENTS
  if (args.subcommand("ft4")) return cmd_simulate_ft4(args);
  if (args.subcommand("mixer")) return cmd_simulate_mixer(args);
#endif
  const auto scenario = args.value("--scenario");
  const std::string out = args.value("--out", "out");
  const auto threads = args.integer("--threads", -1, 0, 1024);
  const auto restart = args.value("--restart");
  const bool vtk = args.flag("--vtk");
  args.finish();
  if (!scenario) throw InputError("simulate needs --scenario FILE.json (see docs/scenario.md)");

  engine::Scenario sc = engine::load_scenario(*scenario);
  if (threads >= 0) sc.setup.threads = static_cast<int>(threads);
  // --vtk: snapshots at the history interval unless the scenario asks for its own.
  if (vtk && sc.output.vtk_steps == 0 && sc.output.vtk_interval <= 0.0)
    sc.output.vtk_interval =
        sc.output.history_interval > 0.0 ? sc.output.history_interval : sc.duration / 100.0;
  engine::Simulation sim(sc.setup);
  if (restart) {
    // Continue a run from its checkpoint (the settle phase, if any, is part of what was saved) for
    // another `duration`.
    sim.load_checkpoint(*restart);
    sc.settle = false;
    std::printf("restarted from %s at t = %s s (step %ld)\n", restart->c_str(),
                fmt_g(sim.time(), 9).c_str(), sim.steps());
  }
  engine::Recorder rec(out, sc, sim.dt());
  rec.observe(sim);
  auto observe = [&](const engine::Simulation& s) {
    rec.observe(s);
    return true;
  };
  if (sc.settle) {
    const engine::SettleResult st = sim.settle(sc.settle_options, observe);
    std::printf("settle: ended by %s after %s s simulated (KE %s J, %s s wall)\n",
                st.ended_by.c_str(), fmt_g(st.time, 6).c_str(), fmt_g(st.kinetic_energy, 4).c_str(),
                fmt_g(st.run.wall_seconds, 4).c_str());
    rec.set_settle(st);
    if (st.run.status != engine::RunStatus::completed) {
      rec.finish(sim);
      rec.write_summary(sim, st.run, "summary.json");
      std::fprintf(stderr, "demcal simulate: run failed while settling: %s\n",
                   st.run.reason.c_str());
      return 1;
    }
  }
  // After a restart the scenario's duration is run again from the checkpoint's time.
  const engine::RunSummary run = sim.run(sc.duration, observe);
  rec.finish(sim);
  rec.write_summary(sim, run, "summary.json");
  std::printf(
      "scenario %s: %s after %ld steps, %s s simulated, %s s wall, %zu particles, %d threads\n",
      sc.name.c_str(), engine::to_string(run.status), run.steps, fmt_g(run.time, 6).c_str(),
      fmt_g(run.wall_seconds, 4).c_str(), sim.bodies().size(), run.threads);
  if (run.status != engine::RunStatus::completed) {
    std::fprintf(stderr, "demcal simulate: run failed: %s\n", run.reason.c_str());
    return 1;
  }
  std::printf("outputs in %s/\n", out.c_str());
  return 0;
}

} // namespace demcal::cli
