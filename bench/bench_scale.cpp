// Cost growth with particle count (issue "Engine speed"; bench/README.md, "Cost growth"): a
// static bed of N spheres of the standard bed's material (NOTES.md section 8: r = 1.5 mm,
// rho = 2500, E = 5 MPa, nu = 0.3, e = 0.5, mu = 0.5, rolling friction 0.1, dt = 1e-5 s, skin
// 0.6 mm) on a simple cubic lattice of spacing 2 r (1 - 1e-3), so that every sphere starts with
// its six neighbours in contact (overlap 1.5 um), in a box of five planes under gravity. No
// pour: a poured bed of 10^6 spheres would cost hours before the first timed step, and the
// question here is how the cost of one step grows with N, not how a bed forms.
// Prints, per thread count, particle-steps per second and the process's peak resident memory
// per particle (VmHWM of /proc/self/status: everything, contact history included). Run each N
// in its own process (bench/run_scale.sh) so that the peak belongs to that N.
//   demcal_bench_scale N [timed_steps] [threads...]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "demcal/engine/scenario.hpp"
#include "demcal/engine/simulation.hpp"

using namespace demcal::engine;

namespace {

/// Peak resident set size of this process [kB] (VmHWM), 0 where /proc is unavailable.
long peak_rss_kb() {
  std::ifstream f("/proc/self/status");
  std::string key;
  while (f >> key) {
    if (key == "VmHWM:") {
      long kb = 0;
      f >> kb;
      return kb;
    }
    std::getline(f, key);
  }
  return 0;
}

} // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s N [timed_steps] [threads...]\n", argv[0]);
    return 2;
  }
  const long n = std::atol(argv[1]);
  const long timed = argc > 2 ? std::atol(argv[2]) : 200;
  std::vector<int> threads;
  for (int i = 3; i < argc; ++i)
    threads.push_back(std::atoi(argv[i]));
  if (threads.empty()) threads = {1, 2};
  if (n < 8 || timed < 1) {
    std::fprintf(stderr, "N must be >= 8 and timed_steps >= 1\n");
    return 2;
  }

  const double r = 0.0015, a = 2.0 * r * (1.0 - 1e-3);
  // A square base nx x nx, nz layers; nz about nx / 2 (a bed wider than deep, as in the FT4).
  const auto nx = static_cast<long>(std::ceil(std::cbrt(2.0 * static_cast<double>(n))));
  const long nz = (n + nx * nx - 1) / (nx * nx);
  const double lx = static_cast<double>(nx) * a, lz = static_cast<double>(nz) * a;
  auto plane = [](const char* name, std::vector<double> p, std::vector<double> normal) {
    return nlohmann::json{{"name", name},
                          {"type", "plane"},
                          {"point", p},
                          {"normal", normal},
                          {"material", "powder"}};
  };
  const nlohmann::json j = {
      {"name", "scale_bed"},
      {"seed", 1},
      {"domain",
       {{"min", {-0.01, -0.01, -0.01}}, {"max", {lx + 0.01, lx + 0.01, 2.0 * lz + 0.05}}}},
      {"gravity", {0, 0, -9.81}},
      {"materials",
       {{{"name", "powder"}, {"youngs_modulus", 5e6}, {"poisson_ratio", 0.3}, {"density", 2500}}}},
      {"interactions",
       {{{"materials", {"powder", "powder"}},
         {"restitution", 0.5},
         {"friction", 0.5},
         {"rolling_friction", 0.1}}}},
      {"walls",
       {plane("base", {0, 0, 0}, {0, 0, 1}), plane("x0", {0, 0, 0}, {1, 0, 0}),
        plane("x1", {lx, 0, 0}, {-1, 0, 0}), plane("y0", {0, 0, 0}, {0, 1, 0}),
        plane("y1", {0, lx, 0}, {0, -1, 0})}},
      {"time_step", {{"dt", 1e-5}}},
      {"neighbor", {{"skin", 0.0006}}},
      {"duration", 0.0}};
  // The setup is built afresh for each thread count and moved into the engine, so that the
  // process holds no copy of the input beside the engine's state: the peak is the engine's.
  long placed = 0;
  auto lattice = [&] {
    Scenario sc = parse_scenario(j, "bench_scale");
    placed = 0;
    for (long k = 0; k < nz && placed < n; ++k)
      for (long jy = 0; jy < nx && placed < n; ++jy)
        for (long i = 0; i < nx && placed < n; ++i, ++placed)
          sc.setup.particles.add(placed + 1,
                                 {(static_cast<double>(i) + 0.5) * a,
                                  (static_cast<double>(jy) + 0.5) * a,
                                  (static_cast<double>(k) + 0.5) * a},
                                 {}, {}, r, 2500.0, 0);
    return std::move(sc.setup);
  };
  for (int t : threads) {
    SimulationSetup st = lattice();
    if (t == threads.front())
      std::printf("bed: %ld spheres, %ld x %ld x %ld lattice, spacing %.6g m\n", placed, nx, nx, nz,
                  a);
    st.threads = t;
    Simulation sim(std::move(st));
    sim.run(20 * sim.dt()); // the first neighbour build and contact histories
    const auto t0 = std::chrono::steady_clock::now();
    const RunSummary s = sim.run(static_cast<double>(timed) * sim.dt());
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (s.status != RunStatus::completed) {
      std::fprintf(stderr, "the bed failed: %s\n", to_string(s.status));
      return 1;
    }
    const double rate = static_cast<double>(placed) * static_cast<double>(s.steps) / wall;
    const long kb = peak_rss_kb();
    std::printf("demcal N=%ld threads=%d steps=%ld wall=%.3f s particle-steps/s=%.4e "
                "ns/particle-step=%.2f contacts=%zu rebuilds=%ld peak_kB=%ld "
                "bytes/particle=%.0f\n",
                placed, t, s.steps, wall, rate, 1e9 / rate, sim.contact_count(), s.neighbor_builds,
                kb, 1024.0 * static_cast<double>(kb) / static_cast<double>(placed));
  }
  return 0;
}
