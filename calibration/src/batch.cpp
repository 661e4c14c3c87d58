#include "demcal/calibration/batch.hpp"

#include <Eigen/Core>

#include "evaluator.hpp"

namespace demcal::calibration {

std::vector<BatchOutcome> evaluate_batch(const Simulator& simulator, db::Store& store,
                                         db::CampaignId campaign, const std::vector<BatchRun>& runs,
                                         int jobs, const ProgressCallback& progress,
                                         Executor* executor) {
  for (const BatchRun& r : runs)
    simulator.validate(r.parameters);
  // The runs as the campaign plans its own (campaign.cpp): the same identity, so that a rerun,
  // or a campaign that needs the same point, finds them.
  const nlohmann::json experiment = simulator.configuration();
  std::vector<detail::PlannedRun> planned;
  for (const BatchRun& r : runs) {
    detail::PlannedRun p;
    p.coded = Eigen::VectorXd();
    p.parameters = r.parameters;
    p.seed = r.seed;
    p.spec.parameters = nlohmann::json(r.parameters);
    p.spec.experiment = experiment;
    p.spec.experiment_kind = simulator.kind();
    p.spec.material = simulator.material();
    p.spec.fidelity = simulator.fidelity();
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
    if (o.status == db::RunStatus::done)
      for (const db::Response& r : store.responses(o.id))
        if (r.is_curve()) b.curves[r.name] = r.curve.get<Curve>();
    out.push_back(std::move(b));
  }
  return out;
}

} // namespace demcal::calibration
