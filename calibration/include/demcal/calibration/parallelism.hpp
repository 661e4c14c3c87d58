#pragma once
// How one process spends its cores on a campaign (docs/cluster.md, "One machine"): several runs at
// a time (one thread each), threads within a run, or both.
//
// Runs in parallel are independent computations that share nothing but memory bandwidth, so they
// scale almost perfectly; threads within a DEM run share a neighbour list and meet at a barrier
// every time step, so they scale sub-linearly, and not at all below the engine's one-thread
// threshold (loops below 512 spheres run on one thread). The choice therefore fills the cores
// with runs first, up to the runs a batch has, and gives each run the cores left over only when
// the run is big enough to use them. The thread count never changes a result (the engine's sums
// are in a fixed order), so the choice is free to differ between machines and ranks.
#include <cstddef>
#include <optional>
#include <string>

namespace demcal::calibration {

/// What the choice needs to know about the work.
struct RunShape {
  /// Runs of the largest batch (the initial design times the replicates).
  std::size_t runs = 1;
  /// Whether the simulator can thread one run at all (the FT4 can, the analytic one cannot).
  bool threads_within_run = false;
  /// Spheres (contact elements) of one run; 0 when unknown or not a particle simulation.
  std::size_t spheres = 0;
};

struct ParallelChoice {
  int jobs = 1;            ///< runs at a time
  int threads_per_run = 1; ///< threads inside each run
  unsigned cores = 1;      ///< the cores the choice was made for
  std::string reason;      ///< why, in one sentence

  /// One line: "2 runs at a time x 1 thread each on 2 cores: <reason>".
  std::string describe() const;
};

/// Spheres one thread of a run must have to itself before another thread pays off (twice the
/// engine's one-thread threshold: below that, the per-step fork and join cost more than the
/// contact loop they split).
inline constexpr std::size_t kSpheresPerThread = 1024;

/// The cores this process may use: its CPU affinity mask (what taskset, Slurm's cgroup or
/// mpirun's binding leaves it), else std::thread::hardware_concurrency(); at least 1.
unsigned usable_cores();

/// Chooses jobs and threads per run for `cores`. `jobs` (--jobs) and `threads` (a simulator
/// file's own thread count) override their half of the choice; the other half is then chosen
/// around them. InputError for an override below 1.
ParallelChoice choose_parallelism(unsigned cores, const RunShape& shape,
                                  std::optional<int> jobs = std::nullopt,
                                  std::optional<int> threads = std::nullopt);

} // namespace demcal::calibration
