#include "demcal/calibration/parallelism.hpp"

#include <sched.h>

#include <algorithm>
#include <thread>

#include "demcal/util/error.hpp"

namespace demcal::calibration {

namespace {

std::string plural(long n, const char* one, const char* many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

// Threads a run of `spheres` can use, at most `available`.
int threads_for(const RunShape& shape, unsigned available) {
  if (!shape.threads_within_run || available <= 1) return 1;
  const std::size_t useful = shape.spheres / kSpheresPerThread;
  return static_cast<int>(std::max<std::size_t>(1, std::min<std::size_t>(available, useful)));
}

std::string size_clause(const RunShape& shape) {
  if (!shape.threads_within_run) return "the simulator runs each run on one thread";
  if (shape.spheres == 0) return "the run size is unknown";
  return "a run has " + std::to_string(shape.spheres) + " spheres, " +
         (shape.spheres < 2 * kSpheresPerThread
              ? "too few to share between threads"
              : "enough for " + plural(static_cast<long>(shape.spheres / kSpheresPerThread),
                                       "thread", "threads"));
}

} // namespace

std::string ParallelChoice::describe() const {
  return plural(jobs, "run", "runs") + " at a time x " +
         plural(threads_per_run, "thread", "threads") + " each on " +
         plural(static_cast<long>(cores), "core", "cores") + ": " + reason;
}

unsigned usable_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) {
    const int n = CPU_COUNT(&set);
    if (n > 0) return static_cast<unsigned>(n);
  }
  return std::max(1u, std::thread::hardware_concurrency());
}

ParallelChoice choose_parallelism(unsigned cores, const RunShape& shape, std::optional<int> jobs,
                                  std::optional<int> threads) {
  if (jobs && *jobs < 1) throw InputError("jobs must be >= 1 (got " + std::to_string(*jobs) + ")");
  if (threads && *threads < 1)
    throw InputError("threads per run must be >= 1 (got " + std::to_string(*threads) + ")");
  ParallelChoice c;
  c.cores = std::max(1u, cores);
  const auto runs = static_cast<unsigned>(std::clamp<std::size_t>(shape.runs, 1, 1u << 20));
  if (jobs && threads) {
    c.jobs = *jobs;
    c.threads_per_run = *threads;
    c.reason = "both given (--jobs and the simulator's threads)";
  } else if (jobs) {
    c.jobs = *jobs;
    // The cores --jobs leaves over go to each run, if it can use them.
    c.threads_per_run = threads_for(shape, c.cores / static_cast<unsigned>(*jobs));
    c.reason = "--jobs " + std::to_string(*jobs) + " given; " + size_clause(shape);
  } else if (threads) {
    c.threads_per_run = *threads;
    c.jobs =
        static_cast<int>(std::max(1u, std::min(runs, c.cores / static_cast<unsigned>(*threads))));
    c.reason = "the simulator asks for " + plural(*threads, "thread", "threads") +
               " per run; the cores left fill with runs";
  } else {
    // Runs first: they scale almost perfectly. Cores beyond the batch's runs go into each run.
    c.jobs = static_cast<int>(std::min(runs, c.cores));
    c.threads_per_run = threads_for(shape, c.cores / static_cast<unsigned>(c.jobs));
    if (c.jobs == static_cast<int>(c.cores))
      c.reason = "a batch has " + plural(static_cast<long>(runs), "run", "runs") +
                 ", enough to fill the cores with independent runs";
    else
      c.reason = "a batch has only " + plural(static_cast<long>(runs), "run", "runs") + "; " +
                 size_clause(shape) +
                 (c.threads_per_run > 1 ? ", so the cores left go into each run" : "");
  }
  return c;
}

} // namespace demcal::calibration
