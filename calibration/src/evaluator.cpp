#include "evaluator.hpp"

#include <chrono>
#include <cmath>
#include <thread>
#include <utility>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::calibration::detail {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::string what_of(const std::exception_ptr& e) {
  try {
    std::rethrow_exception(e);
  } catch (const std::exception& x) {
    return x.what();
  } catch (...) {
    return "an exception that is not a std::exception";
  }
}

// How often a run that another live process is computing (ClaimOutcome::busy) is looked at again.
constexpr auto kBusyPoll = std::chrono::milliseconds(500);

} // namespace

// ---- Evaluator -------------------------------------------------------------------------------

Evaluator::Evaluator(const Simulator* simulator, db::Store& store, db::CampaignId campaign,
                     int jobs, const ProgressCallback& progress, Tally& tally, Executor* executor)
    : simulator_(simulator), store_(store), campaign_(campaign), progress_(progress), tally_(tally),
      own_(executor               ? nullptr
           : simulator != nullptr ? std::make_unique<LocalExecutor>(*simulator, jobs)
                                  : std::make_unique<LocalExecutor>(jobs)),
      executor_(executor ? *executor : *own_) {}

std::vector<Observation> Evaluator::evaluate(const std::vector<PlannedRun>& runs,
                                             Progress::Stage stage, int round,
                                             bool stop_on_failure) {
  // Points repeated with the same seed (the centre points of a Box-Behnken design) are one
  // computation: only the first of each configuration is claimed, the others share its outcome.
  std::vector<std::size_t> first(runs.size());
  std::vector<std::size_t> distinct;
  {
    std::map<std::string, std::size_t> seen;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const auto [it, added] = seen.emplace(runs[i].spec.config_hash(), i);
      first[i] = it->second;
      if (added) distinct.push_back(i);
    }
  }
  const std::size_t n = distinct.size();
  std::vector<Observation> obs(runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i)
    obs[i].run = runs[i];
  // Pending rows for the whole batch first, so that `campaigns show` counts what is left.
  for (std::size_t i : distinct)
    store_.plan_run(runs[i].spec, campaign_);

  const auto start = Clock::now();
  Progress p;
  p.stage = stage;
  p.round = round;
  p.total = n;
  std::size_t computed_here = 0;
  auto report = [&](std::string message) {
    if (!progress_) return;
    p.elapsed_s = seconds_since(start);
    p.eta_s.reset();
    if (computed_here > 0)
      p.eta_s = p.elapsed_s / static_cast<double>(computed_here) * static_cast<double>(n - p.done);
    p.message = std::move(message);
    progress_(p);
  };
  // Position in the batch's distinct runs, for messages.
  std::vector<std::size_t> position(runs.size(), 0);
  for (std::size_t k = 0; k < n; ++k)
    position[distinct[k]] = k;
  auto label = [&](std::size_t i) {
    return "run " + std::to_string(position[i] + 1) + "/" + std::to_string(n) + " (id " +
           std::to_string(obs[i].id.value) + ")";
  };
  report(std::to_string(n) + " runs planned");

  auto serve = [&](std::size_t i, db::RunId id) {
    const auto rec = store_.run(id);
    DEMCAL_ASSERT(rec.has_value(), "a stored run vanished");
    Observation& o = obs[i];
    o.id = id;
    o.status = rec->status;
    o.reason = rec->reason;
    o.reused = true;
    for (const db::Response& r : rec->responses)
      if (!r.is_curve()) o.scalars[r.name] = r.value;
    const bool new_here = tally_.counted.insert(id.value).second;
    if (new_here) ++tally_.reused;
    ++p.reused;
    ++p.done;
    if (o.status == db::RunStatus::failed) {
      if (new_here) ++tally_.failed;
      ++p.failed;
    }
    report(label(i) + (o.status == db::RunStatus::failed ? " stored as failed: " + o.reason
                                                         : std::string(" reused from the store")));
  };

  const auto slots = static_cast<std::size_t>(executor_.slots());
  std::size_t next = 0, in_flight = 0;
  bool stop = false;
  std::exception_ptr abort;
  std::vector<std::size_t> busy;
  // Claims run i: serves it, hands it to a worker, or reports it busy (another live process is
  // computing it) by returning false.
  auto claim = [&](std::size_t i) {
    const db::RunClaim c = store_.begin_run(runs[i].spec, campaign_);
    switch (c.outcome) {
    case db::ClaimOutcome::stored:
      serve(i, c.id);
      if (obs[i].status == db::RunStatus::failed && stop_on_failure) stop = true;
      return true;
    case db::ClaimOutcome::busy:
      obs[i].id = c.id;
      return false;
    case db::ClaimOutcome::claimed:
      obs[i].id = c.id;
      executor_.submit({i, runs[i].parameters, runs[i].seed, runs[i].simulator});
      ++in_flight;
      return true;
    }
    DEMCAL_ASSERT(false, "unhandled ClaimOutcome");
  };

  auto commit = [&](std::size_t i, SimulationResult result) {
    Observation& o = obs[i];
    std::vector<db::Response> responses;
    const Simulator* sim = runs[i].simulator ? runs[i].simulator->simulator : simulator_;
    DEMCAL_ASSERT(sim != nullptr, "a run without a simulator");
    if (result.status == SimulationResult::Status::done) {
      for (const std::string& name : sim->responses())
        if (result.scalars.count(name) == 0)
          throw InvariantError("simulator \"" + sim->kind() + "\" declares response \"" + name +
                               "\" but " + label(i) + " did not return it");
      for (const auto& [name, v] : result.scalars) {
        if (!std::isfinite(v)) {
          // A NaN response is a numerical failure of the run, not a result to fit.
          result = SimulationResult::failure(
              "response \"" + name + "\" is not finite (" + fmt_g(v, 6) + ")", result.wall_time_s);
          break;
        }
        responses.push_back(db::Response::scalar(name, v));
      }
    }
    if (result.status == SimulationResult::Status::done) {
      for (const auto& [name, curve] : result.curves) {
        nlohmann::json points = nlohmann::json::array();
        bool finite = true;
        for (const auto& [x, y] : curve) {
          finite = finite && std::isfinite(x) && std::isfinite(y);
          points.push_back({x, y});
        }
        if (!finite) {
          result = SimulationResult::failure("curve \"" + name + "\" has a non-finite point",
                                             result.wall_time_s);
          break;
        }
        responses.push_back(db::Response::curve_of(name, std::move(points)));
      }
    }
    tally_.counted.insert(o.id.value);
    ++tally_.computed;
    ++computed_here;
    ++p.done;
    if (result.status == SimulationResult::Status::done) {
      store_.finish_run(o.id, responses);
      o.status = db::RunStatus::done;
      o.scalars = result.scalars;
      report(label(i) + " done in " + fmt_f(result.wall_time_s, 2) + " s");
    } else {
      if (result.reason.empty()) result.reason = "the simulator gave no reason";
      store_.fail_run(o.id, result.reason);
      o.status = db::RunStatus::failed;
      o.reason = result.reason;
      ++tally_.failed;
      ++p.failed;
      if (stop_on_failure) stop = true;
      report(label(i) + " failed: " + result.reason);
    }
  };

  for (;;) {
    while (!stop && !abort && in_flight < slots && next < n) {
      if (!claim(distinct[next])) busy.push_back(distinct[next]);
      ++next;
    }
    if (in_flight == 0) {
      if (stop || abort || busy.empty()) break;
      // Everything left is being computed by another live process (a campaign sharing these
      // configurations): wait for its results instead of computing them twice.
      report(std::to_string(busy.size()) + " runs are being computed by another process; waiting");
      std::this_thread::sleep_for(kBusyPoll);
      std::vector<std::size_t> still;
      for (std::size_t i : busy) {
        if (in_flight >= slots || stop) {
          still.push_back(i);
          continue;
        }
        // If the process computing it died meanwhile, its row would stay running for ever:
        // take it over (the store knows whether a live connection still has it).
        store_.mark_abandoned(obs[i].id,
                              "interrupted: the process computing it stopped; re-run by another");
        if (!claim(i)) still.push_back(i);
      }
      busy = std::move(still);
      continue;
    }
    RunCompletion d = executor_.wait();
    --in_flight;
    if (d.error) {
      // Not a result: the row is left for a rerun to compute again, and nothing new starts.
      std::string reason = "aborted: the simulator raised: " + what_of(d.error);
      store_.mark_interrupted(obs[d.task].id, reason);
      if (!abort) abort = d.error;
      continue;
    }
    try {
      commit(d.task, std::move(d.result));
    } catch (...) {
      // A broken result (a simulator bug) or a store failure: let the runs in flight finish and
      // be committed first, then report the first problem.
      if (!abort) abort = std::current_exception();
      try {
        store_.mark_interrupted(obs[d.task].id, "aborted: " + what_of(std::current_exception()));
      } catch (...) {
        // The store itself failed; the row stays `running`, which a resume handles the same way.
      }
    }
  }
  if (abort) std::rethrow_exception(abort);
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (first[i] != i) {
      const PlannedRun own = obs[i].run;
      obs[i] = obs[first[i]];
      obs[i].run = own;
    }
  return obs;
}

} // namespace demcal::calibration::detail
