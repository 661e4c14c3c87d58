// Sets up and runs a scenario through the engine's C++ API (no JSON): a small polydisperse heap of
// spheres dropped on a steel plate inside a glass cylinder; prints the settling and the force the
// powder puts on the plate, which must equal its weight once at rest.
#include <cmath>
#include <cstdio>

#include "demcal/engine/scenario.hpp"
#include "demcal/engine/simulation.hpp"

using namespace demcal::engine;

int main() {
  SimulationSetup st;
  st.materials = {{"powder", 2e6, 0.3, 2500, false},
                  {"steel", 7.9e10, 0.3, 7800, false},
                  {"glass", 2.6e10, 0.22, 2500, false}};
  st.interactions = {{"powder", "powder", "hertz_mindlin", 0.5, 0.5, 0.05},
                     {"powder", "steel", "hertz_mindlin", 0.5, 0.3, 0.05},
                     {"powder", "glass", "hertz_mindlin", 0.5, 0.2, 0.05}};
  st.domain = {{-0.02, -0.02, -0.001}, {0.02, 0.02, 0.08}};
  Random rng(2024);
  for (int i = 0; i < 300; ++i) {
    const int layer = i / 30, k = i % 30;
    const double r = rng.uniform(0.0012, 0.0016);
    const double a = 6.2831853 * k / 30.0, rho = 0.004 + 0.01 * (k % 3) / 2.0;
    st.particles.add(i, {rho * std::cos(a), rho * std::sin(a), 0.003 + 0.0045 * layer}, {}, {}, r,
                     2500, 0);
  }
  Wall plate;
  plate.name = "plate";
  plate.material = 1;
  plate.geometry = {WallType::plane, {0, 0, 0}, {0, 0, 1}, 0.0, -1e300, 1e300};
  Wall vessel;
  vessel.name = "vessel";
  vessel.material = 2;
  vessel.geometry = {WallType::cylinder, {0, 0, 0}, {0, 0, 1}, 0.018, -1e300, 1e300};
  st.walls = {plate, vessel};
  st.time_step.dt = 2e-5;

  Simulation sim(st);
  const RunSummary s = sim.run(0.6);
  double weight = 0.0;
  for (double m : sim.particles().m)
    weight += 9.81 * m;
  const double carried = -(sim.walls()[0].force.z + sim.walls()[1].force.z);
  std::printf("status %s, %ld steps, %.2f s wall, KE %.3e J\n", to_string(s.status), s.steps,
              s.wall_seconds, s.energies.kinetic);
  std::printf("weight %.5f N, carried by plate and vessel %.5f N\n", weight, carried);
  const bool ok = s.status == RunStatus::completed && std::abs(carried - weight) < 0.02 * weight;
  std::printf("%s\n", ok ? "ok" : "MISMATCH");
  return ok ? 0 : 1;
}
