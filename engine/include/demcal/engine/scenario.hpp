#pragma once
// Scenario files: a JSON description of any engine run (docs/scenario.md). Reading validates
// everything before anything runs; a problem is an InputError naming the file, the JSON path and
// the allowed range.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "demcal/engine/simulation.hpp"
#include "demcal/engine/vtk.hpp"

namespace demcal::engine {

struct OutputOptions {
  long history_steps = 0; // write the history every N steps (0: history_interval in seconds)
  double history_interval = 0.0;
  enum class Select { all, none, list } history = Select::all;
  std::vector<std::int64_t> history_ids;
  long energy_steps = 0;     // 0: no energy.csv
  bool geometry = true;      // geometry_<wall>.csv at the history interval
  long vtk_steps = 0;        // VTK snapshots every N steps (0: vtk_interval; both 0: none)
  double vtk_interval = 0.0; // [s]
  VtkEncoding vtk_encoding = VtkEncoding::ascii;
  bool vtk_bodies = true;
  long checkpoint_steps = 0; // DIR/checkpoint.bin every N steps and at the end (0: never)
};

struct Scenario {
  std::string name;
  std::uint64_t seed = 1;
  SimulationSetup setup;
  bool settle = false; // run a settle phase before `duration`
  SettleOptions settle_options;
  double duration = 0.0;
  OutputOptions output;
};

/// Reads and validates a scenario file (InputError on any problem).
Scenario load_scenario(const std::string& file);
/// Same, from parsed JSON; `file` is used in messages.
Scenario parse_scenario(const nlohmann::json& j, const std::string& file);

/// Deterministic, library-independent random numbers: xoshiro256** seeded by splitmix64, mapped to
/// doubles by hand (std::uniform_real_distribution differs between standard libraries).
class Random {
public:
  explicit Random(std::uint64_t seed);
  double uniform(); // [0, 1)
  double uniform(double a, double b) { return a + (b - a) * uniform(); }

private:
  std::uint64_t state_[4];
  std::uint64_t next();
};

} // namespace demcal::engine
