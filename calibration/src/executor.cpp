#include "demcal/calibration/executor.hpp"

#include <chrono>
#include <map>
#include <utility>

#include "demcal/util/error.hpp"

namespace demcal::calibration {

Executor::~Executor() = default;

std::vector<RunCompletion> run_tasks(Executor& executor, const std::vector<RunTask>& tasks,
                                     const std::function<void(const RunCompletion&)>& done) {
  std::map<std::size_t, std::size_t> index; // task handle -> position in `tasks`
  for (std::size_t i = 0; i < tasks.size(); ++i)
    DEMCAL_ASSERT(index.emplace(tasks[i].task, i).second, "two tasks with the same handle");
  std::vector<RunCompletion> out(tasks.size());
  std::size_t next = 0, in_flight = 0;
  const auto slots = static_cast<std::size_t>(executor.slots());
  while (next < tasks.size() || in_flight > 0) {
    while (next < tasks.size() && in_flight < slots) {
      executor.submit(tasks[next++]);
      ++in_flight;
    }
    RunCompletion c = executor.wait();
    --in_flight;
    const auto it = index.find(c.task);
    DEMCAL_ASSERT(it != index.end(), "a completion for a task that was not submitted");
    if (done) done(c);
    out[it->second] = std::move(c);
  }
  return out;
}

LocalExecutor::LocalExecutor(const Simulator& simulator, int threads) : LocalExecutor(threads) {
  simulator_ = &simulator;
}

LocalExecutor::LocalExecutor(int threads) {
  DEMCAL_ASSERT(threads >= 1, "a local executor needs at least one thread");
  for (int i = 0; i < threads; ++i)
    threads_.emplace_back([this] { work(); });
}

LocalExecutor::~LocalExecutor() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closing_ = true;
    tasks_.clear(); // not started: nobody will commit them, so do not run them
  }
  has_task_.notify_all();
  for (std::thread& t : threads_)
    t.join();
}

std::string LocalExecutor::describe() const {
  const std::size_t n = threads_.size();
  return std::to_string(n) + " worker thread" + (n == 1 ? "" : "s") + " in this process";
}

void LocalExecutor::submit(RunTask task) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    tasks_.push_back(std::move(task));
  }
  has_task_.notify_one();
}

RunCompletion LocalExecutor::wait() {
  std::unique_lock<std::mutex> lock(mutex_);
  has_done_.wait(lock, [this] { return !done_.empty(); });
  RunCompletion d = std::move(done_.front());
  done_.pop_front();
  return d;
}

std::optional<RunCompletion> LocalExecutor::try_wait() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (done_.empty()) return std::nullopt;
  RunCompletion d = std::move(done_.front());
  done_.pop_front();
  return d;
}

void LocalExecutor::work() {
  using Clock = std::chrono::steady_clock;
  for (;;) {
    RunTask t;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      has_task_.wait(lock, [this] { return closing_ || !tasks_.empty(); });
      if (closing_) return;
      t = std::move(tasks_.front());
      tasks_.pop_front();
    }
    RunCompletion d;
    d.task = t.task;
    const auto start = Clock::now();
    try {
      const Simulator* sim = t.simulator ? t.simulator->simulator : simulator_;
      DEMCAL_ASSERT(sim != nullptr, "a run without a simulator on an executor without one");
      d.result = sim->run(t.parameters, t.seed);
      if (d.result.wall_time_s <= 0.0)
        d.result.wall_time_s = std::chrono::duration<double>(Clock::now() - start).count();
    } catch (...) {
      // Never let an exception escape a worker (std::terminate); the committing thread decides.
      d.error = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_.push_back(std::move(d));
    }
    has_done_.notify_one();
  }
}

} // namespace demcal::calibration
