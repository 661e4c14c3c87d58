#pragma once
// Helpers shared by the engine suites: run a scenario (from a file or inline JSON) and keep the
// trajectory of every particle in memory, keyed by id.
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "demcal/engine/scenario.hpp"
#include "demcal/engine/simulation.hpp"

namespace demcal::testing {

struct Sample {
  double t;
  engine::Vec3 x, v, w;
};

struct Trajectories {
  std::map<std::int64_t, std::vector<Sample>> by_id;
  engine::RunSummary summary;
  std::vector<engine::Wall> walls;
  const std::vector<Sample>& of(std::int64_t id) const { return by_id.at(id); }
};

inline std::string source_path(const std::string& rel) {
  return std::string(DEMCAL_SOURCE_DIR) + "/" + rel;
}

inline Trajectories run_recorded(engine::SimulationSetup setup, double duration, long every = 1) {
  engine::Simulation sim(std::move(setup));
  Trajectories out;
  auto record = [&](const engine::Simulation& s) {
    if (s.steps() % every != 0) return true;
    const engine::Particles& p = s.particles();
    for (std::size_t i = 0; i < p.size(); ++i)
      out.by_id[p.id[i]].push_back({s.time(), p.x[i], p.v[i], p.w[i]});
    return true;
  };
  record(sim);
  out.summary = sim.run(duration, record);
  out.walls = sim.walls();
  return out;
}

inline Trajectories run_file(const std::string& rel, long every = 1) {
  engine::Scenario sc = engine::load_scenario(source_path(rel));
  return run_recorded(sc.setup, sc.duration, every);
}

inline engine::Scenario parse(const nlohmann::json& j) {
  return engine::parse_scenario(j, "inline.json");
}

/// The vessel most engine beds settle in: a flat base (the plane z = 0, named "base") and an inner
/// cylinder wall of `radius` about the z axis ("vessel"), both of `material`.
inline nlohmann::json vessel_walls(double radius, const std::string& material) {
  return nlohmann::json::array({{{"name", "base"},
                                 {"type", "plane"},
                                 {"point", {0, 0, 0}},
                                 {"normal", {0, 0, 1}},
                                 {"material", material}},
                                {{"name", "vessel"},
                                 {"type", "cylinder"},
                                 {"point", {0, 0, 0}},
                                 {"axis", {0, 0, 1}},
                                 {"radius", radius},
                                 {"material", material}}});
}

} // namespace demcal::testing
