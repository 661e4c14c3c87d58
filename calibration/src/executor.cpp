#include "demcal/calibration/executor.hpp"

#include <chrono>
#include <utility>

#include "demcal/util/error.hpp"

namespace demcal::calibration {

Executor::~Executor() = default;

LocalExecutor::LocalExecutor(const Simulator& simulator, int threads) : simulator_(simulator) {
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
      d.result = simulator_.run(t.parameters, t.seed);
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
