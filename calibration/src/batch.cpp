#include "demcal/calibration/batch.hpp"

#include <Eigen/Core>

#include "demcal/util/error.hpp"
#include "evaluator.hpp"

namespace demcal::calibration {

namespace {

/// Both overloads: `simulator` is the batch's (null when every run names its own).
std::vector<BatchOutcome> evaluate(const Simulator* simulator, db::Store& store,
                                   db::CampaignId campaign, const std::vector<BatchRun>& runs,
                                   int jobs, const ProgressCallback& progress, Executor* executor) {
  auto simulator_of = [&](const BatchRun& r) -> const Simulator& {
    const Simulator* s = r.simulator ? r.simulator->simulator : simulator;
    DEMCAL_ASSERT(s != nullptr, "a batch run without a simulator");
    return *s;
  };
  for (const BatchRun& r : runs)
    simulator_of(r).validate(r.parameters);
  // The runs as the campaign plans its own (campaign.cpp): the same identity, so that a rerun,
  // or a campaign that needs the same point, finds them.
  std::vector<detail::PlannedRun> planned;
  for (const BatchRun& r : runs) {
    const Simulator& sim = simulator_of(r);
    detail::PlannedRun p;
    p.coded = Eigen::VectorXd();
    p.parameters = r.parameters;
    p.seed = r.seed;
    p.simulator = r.simulator;
    p.spec.parameters = nlohmann::json(r.parameters);
    p.spec.experiment = sim.configuration();
    p.spec.experiment_kind = sim.kind();
    p.spec.material = sim.material();
    p.spec.fidelity = sim.fidelity();
    p.spec.seed = r.seed;
    const db::RunId id = store.plan_run(p.spec, campaign);
    if (!r.role.empty()) store.set_run_role(campaign, id, r.role);
    planned.push_back(std::move(p));
  }
  detail::Tally tally;
  detail::Evaluator ev(simulator, store, campaign, jobs, progress, tally, executor);
  const std::vector<detail::Observation> obs =
      ev.evaluate(planned, Progress::Stage::evaluate, 0, /*stop_on_failure=*/false);
  std::vector<BatchOutcome> out;
  for (const detail::Observation& o : obs) {
    BatchOutcome b;
    b.id = o.id;
    b.status = o.status;
    b.reason = o.reason;
    b.scalars = o.scalars;
    b.reused = o.reused;
    if (const auto rec = store.run(o.id)) b.wall_time_s = rec->wall_time_s;
    if (o.status == db::RunStatus::done)
      for (const db::Response& r : store.responses(o.id))
        if (r.is_curve()) b.curves[r.name] = r.curve.get<Curve>();
    out.push_back(std::move(b));
  }
  return out;
}

} // namespace

std::vector<BatchOutcome> evaluate_batch(const Simulator& simulator, db::Store& store,
                                         db::CampaignId campaign, const std::vector<BatchRun>& runs,
                                         int jobs, const ProgressCallback& progress,
                                         Executor* executor) {
  return evaluate(&simulator, store, campaign, runs, jobs, progress, executor);
}

std::vector<BatchOutcome> evaluate_batch(db::Store& store, db::CampaignId campaign,
                                         const std::vector<BatchRun>& runs, int jobs,
                                         const ProgressCallback& progress, Executor* executor) {
  return evaluate(nullptr, store, campaign, runs, jobs, progress, executor);
}

} // namespace demcal::calibration
