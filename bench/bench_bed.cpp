// Standard benchmark bed (NOTES.md section 8): spheres settled into a cylinder, then a fixed number
// of timed steps of the static bed, at 1 and 2 threads in the same process. Prints particle-steps
// per second; the bench script (bench/run_bed.sh) prints LIGGGHTS beside it.
//   demcal_bench_bed SCENARIO.json [settle_seconds] [timed_steps] [threads...]
// DEMCAL_BENCH_SETTLED=FILE times the bed of that checkpoint (written by an earlier run of the same
// scenario, e.g. by another build in the same script) instead of settling it again.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "demcal/engine/scenario.hpp"
#include "demcal/engine/simulation.hpp"

using namespace demcal::engine;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s SCENARIO.json [settle_s] [timed_steps] [threads...]\n",
                 argv[0]);
    return 2;
  }
  const double settle = argc > 2 ? std::atof(argv[2]) : 0.3;
  const long timed = argc > 3 ? std::atol(argv[3]) : 5000;
  std::vector<int> threads;
  for (int i = 4; i < argc; ++i)
    threads.push_back(std::atoi(argv[i]));
  if (threads.empty()) threads = {1, 2};

  Scenario sc = load_scenario(argv[1]);
  sc.setup.threads = threads.back();
  const char* settled = std::getenv("DEMCAL_BENCH_SETTLED");
  const std::string checkpoint = settled ? settled : "bench_bed_settled.bin";
  if (!settled) {
    Simulation sim(sc.setup);
    const auto t0 = std::chrono::steady_clock::now();
    RunSummary s = sim.run(settle);
    const double settle_wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("settle: %s, %ld steps, %.1f s wall, KE %.3e J, contacts %zu, %zu particles, "
                "%zu listed pairs\n",
                to_string(s.status), s.steps, settle_wall, s.energies.kinetic, sim.contact_count(),
                sim.particles().size(), sim.neighbor_list().pairs());
    if (s.status != RunStatus::completed) return 1;
    // The same settled bed is timed at each thread count: a checkpoint restores it exactly.
    sim.save_checkpoint(checkpoint);
  }
  for (int t : threads) {
    SimulationSetup st = sc.setup;
    st.threads = t;
    Simulation timed_sim(st);
    timed_sim.load_checkpoint(checkpoint);
    timed_sim.run(50 * timed_sim.dt()); // warm caches, first rebuilds
    const auto a = std::chrono::steady_clock::now();
    RunSummary r = timed_sim.run(static_cast<double>(timed) * timed_sim.dt());
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
    // Rate per sphere (contact element): a pair counts as two.
    const double rate =
        static_cast<double>(timed_sim.particles().size()) * static_cast<double>(r.steps) / wall;
    std::printf(
        "demcal threads=%d steps=%ld wall=%.3f s particle-steps/s=%.3e rebuilds=%ld KE=%.17e\n", t,
        r.steps, wall, rate, r.neighbor_builds, r.energies.kinetic);
  }
  return 0;
}
