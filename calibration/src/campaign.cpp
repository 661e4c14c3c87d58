#include "demcal/calibration/campaign.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <set>
#include <thread>
#include <utility>

#include "demcal/db/hash.hpp"
#include "demcal/db/store.hpp"
#include "demcal/optimizer/response_model.hpp"
#include "demcal/surrogate/response_surface.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "evaluator.hpp"

namespace demcal::calibration {

namespace {

using json = nlohmann::json;
using detail::Observation;
using detail::PlannedRun;
using Clock = std::chrono::steady_clock;

// Coded coordinates closer than this to a trust-region face count as on it (and inside it).
constexpr double kBoxSlack = 1e-9;

// How often a campaign another process runs is looked at again.
constexpr auto kHoldPoll = std::chrono::milliseconds(500);

// Releases the campaign when Campaign::run leaves, by return or by exception.
class CampaignHold {
public:
  CampaignHold(db::Store& store, db::CampaignId id) : store_(store), id_(id) {}
  ~CampaignHold() { store_.release_campaign(id_); }
  CampaignHold(const CampaignHold&) = delete;
  CampaignHold& operator=(const CampaignHold&) = delete;

private:
  db::Store& store_;
  db::CampaignId id_;
};

doe::Design make_design(const DesignSpec& spec, std::size_t k, std::int64_t seed) {
  const std::string what = "design \"" + spec.name + "\"";
  try {
    doe::DesignRequest req = doe::parse_design_request(spec.name);
    if (spec.ccd) {
      if (req.type != doe::DesignRequest::Type::central_composite)
        throw InputError("a central composite type applies only to the ccd design");
      req.ccd = *spec.ccd;
    }
    req.center_points = spec.center_points;
    req.lhs.seed = static_cast<std::uint64_t>(seed);
    return doe::generate(req, k);
  } catch (const InputError& e) {
    throw InputError(what + ": " + e.what());
  }
}

/// "nlopt:cobyla" or "ipopt", the optimiser names of the calibrations table.
std::string optimiser_label(const std::string& algorithm) {
  return algorithm == "ipopt" ? algorithm : "nlopt:" + algorithm;
}

json vector_json(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i)
    a.push_back(v(i));
  return a;
}

/// Constant models: the verified error of measured values is computed by the same
/// optimizer::Problem::error_measure that the optimiser's error is, so the two cannot drift.
double error_of(const std::vector<TargetSpec>& targets, const std::map<std::string, double>& values,
                optimizer::ObjectiveKind kind, std::size_t k) {
  std::vector<optimizer::QuadraticResponse> models;
  models.reserve(targets.size());
  for (const TargetSpec& t : targets)
    models.emplace_back(values.at(t.response), Eigen::VectorXd::Zero(static_cast<Eigen::Index>(k)));
  std::vector<optimizer::Target> list;
  for (std::size_t i = 0; i < targets.size(); ++i)
    list.push_back({targets[i].response, targets[i].measured, targets[i].weight, &models[i]});
  const optimizer::Problem p(std::move(list));
  return p.error_measure(Eigen::VectorXd::Zero(static_cast<Eigen::Index>(k)), kind);
}

} // namespace

// ---- names -----------------------------------------------------------------------------------

const char* to_string(OnFailure f) {
  switch (f) {
  case OnFailure::continue_campaign:
    return "continue";
  case OnFailure::stop:
    return "stop";
  case OnFailure::replace:
    return "replace";
  }
  DEMCAL_ASSERT(false, "unhandled OnFailure");
}

const char* to_string(RefineFit f) {
  return f == RefineFit::all ? "all" : "local";
}

const char* to_string(Progress::Stage s) {
  switch (s) {
  case Progress::Stage::plan:
    return "plan";
  case Progress::Stage::evaluate:
    return "evaluate";
  case Progress::Stage::fit:
    return "fit";
  case Progress::Stage::optimise:
    return "optimise";
  case Progress::Stage::verify:
    return "verify";
  case Progress::Stage::refine:
    return "refine";
  case Progress::Stage::done:
    return "done";
  }
  DEMCAL_ASSERT(false, "unhandled Progress::Stage");
}

json DesignSpec::to_json() const {
  json j = {{"name", name}};
  if (ccd) j["ccd"] = doe::to_string(*ccd);
  if (center_points) j["center_points"] = *center_points;
  return j;
}

// ---- validation ------------------------------------------------------------------------------

namespace {

Parameters physical_parameters(const doe::FactorSpace& space, const Eigen::VectorXd& coded) {
  const std::vector<std::string> names = space.physical_names();
  const std::vector<double> values = space.physical(space.decode(coded));
  Parameters p;
  for (std::size_t i = 0; i < names.size(); ++i)
    p[names[i]] = values[i];
  return p;
}

std::string describe_point(const Parameters& p) {
  std::string s;
  for (const auto& [n, v] : p)
    s += (s.empty() ? "" : ", ") + n + " = " + fmt_g(v, 6);
  return s;
}

void require_estimable(surrogate::ModelKind kind, const doe::Design& d, const DesignSpec& spec,
                       const std::vector<std::string>& names, const char* role) {
  const surrogate::Estimability e = surrogate::check_estimable(kind, d.coded, names);
  if (!e.estimable)
    throw InputError(std::string(role) + " \"" + spec.name + "\" cannot support the " +
                     surrogate::to_string(kind) + " surrogate: " + e.reason);
}

} // namespace

Campaign::Campaign(const Simulator& simulator, Options options)
    : simulator_(&simulator), options_(std::move(options)) {
  const Options& o = options_;
  const std::size_t k = o.space.size();
  if (k == 0) throw InputError("a campaign needs at least one factor");
  if (!std::isfinite(o.tolerance) || o.tolerance <= 0.0 || o.tolerance > 1.0)
    throw InputError("tolerance " + fmt_g(o.tolerance, 6) + " out of range; allowed: (0, 1]");
  if (o.aim && (!std::isfinite(*o.aim) || *o.aim <= 0.0 || *o.aim > o.tolerance))
    throw InputError("optimiser aim " + fmt_g(*o.aim, 6) +
                     " out of range; allowed: (0, tolerance = " + fmt_g(o.tolerance, 6) + "]");
  if (o.multistart < 1) throw InputError("multistart must be >= 1");
  if (o.jobs < 1) throw InputError("jobs must be >= 1");
  if (o.replicates < 1) throw InputError("replicates must be >= 1");
  if (o.verify_replicates && (*o.verify_replicates < 1 || *o.verify_replicates > 100))
    throw InputError("verify_replicates " + std::to_string(*o.verify_replicates) +
                     " out of range; allowed: [1, 100]");
  if (o.seed < 0) throw InputError("seed must be >= 0");
  if (o.refine.rounds < 0) throw InputError("refine rounds must be >= 0");
  if (!(o.refine.scale > 0.0 && o.refine.scale <= 1.0))
    throw InputError("refine scale " + fmt_g(o.refine.scale, 6) + " out of range; allowed: (0, 1]");
  if (!(o.refine.shrink > 0.0 && o.refine.shrink <= 1.0))
    throw InputError("refine shrink " + fmt_g(o.refine.shrink, 6) +
                     " out of range; allowed: (0, 1]");

  // Targets: each names a response the simulator produces, once.
  if (o.targets.empty()) throw InputError("a campaign needs at least one target");
  const std::vector<std::string> produced = simulator.responses();
  std::set<std::string> seen;
  for (const TargetSpec& t : o.targets) {
    if (std::find(produced.begin(), produced.end(), t.response) == produced.end()) {
      std::string list;
      for (const std::string& r : produced)
        list += (list.empty() ? "" : ", ") + r;
      throw InputError("target response \"" + t.response + "\" is not produced by the " +
                       simulator.kind() + " simulator (it gives: " + list + ")");
    }
    if (!seen.insert(t.response).second)
      throw InputError("target response \"" + t.response + "\" is given twice");
  }

  // The designs: they exist for k factors, stay within the factor bounds and ratio limits, and
  // support the surrogate. All before a single simulation.
  design_ = make_design(o.design, k, o.seed);
  plan_ = design_.coded_in_run_order();
  o.space.check_points(o.space.decode_rows(plan_), o.design.name);
  const std::vector<std::string> names = o.space.names();
  require_estimable(o.surrogate, design_, o.design, names, "design");
  const DesignSpec refine_spec = o.refine.design.value_or(o.design);
  refine_design_ = make_design(refine_spec, k, o.seed);
  if (o.refine.rounds > 0)
    require_estimable(o.surrogate, refine_design_, refine_spec, names, "refinement design");

  // The simulator accepts every planned point.
  for (Eigen::Index r = 0; r < plan_.rows(); ++r) {
    const Parameters p = physical_parameters(o.space, plan_.row(r).transpose());
    try {
      simulator.validate(p);
    } catch (const InputError& e) {
      throw InputError("design run " + std::to_string(r + 1) + " (" + describe_point(p) +
                       "): " + e.what());
    }
  }

  // The optimiser's own checks, on the campaign's targets with stand-in models of the right size.
  {
    const optimizer::QuadraticResponse stand_in(
        1.0, Eigen::VectorXd::Zero(static_cast<Eigen::Index>(k)));
    std::vector<optimizer::Target> list;
    for (const TargetSpec& t : o.targets)
      list.push_back({t.response, t.measured, t.weight, &stand_in});
    const optimizer::Problem problem(std::move(list));
    optimizer::Options opt;
    opt.algorithm = o.algorithm;
    opt.objective = o.objective;
    opt.tolerance = o.aim.value_or(o.tolerance / 4.0);
    opt.multistart = o.multistart;
    optimizer::validate(opt, problem);
  }

  // The resolved configuration: everything that determines the campaign's result, defaults
  // filled in; its hash names the campaign. Options::jobs and ::progress are not in it.
  json targets = json::array();
  for (const TargetSpec& t : o.targets)
    targets.push_back({{"response", t.response}, {"measured", t.measured}, {"weight", t.weight}});
  config_ = {
      {"format", "demcal-campaign"},
      {"version", 1},
      {"simulator",
       {{"kind", simulator.kind()},
        {"fidelity", simulator.fidelity()},
        {"material", simulator.material()},
        {"configuration", simulator.configuration()}}},
      {"factors", o.space.to_json()},
      {"design", o.design.to_json()},
      {"surrogate", surrogate::to_string(o.surrogate)},
      {"optimizer",
       {{"algorithm", o.algorithm},
        {"objective", optimizer::to_string(o.objective)},
        {"multistart", o.multistart},
        {"aim", o.aim.value_or(o.tolerance / 4.0)}}},
      {"targets", targets},
      {"tolerance", o.tolerance},
      {"refine",
       {{"rounds", o.refine.rounds},
        {"design", refine_spec.to_json()},
        {"scale", o.refine.scale},
        {"shrink", o.refine.shrink},
        {"fit", to_string(o.refine.fit)}}},
      {"seed", o.seed},
      {"replicates", o.replicates},
      {"on_failure", to_string(o.on_failure)},
  };
  // Only when set: a campaign stored before the option existed keeps its identity.
  if (o.verify_replicates) config_["verify_replicates"] = *o.verify_replicates;
  config_hash_ = db::canonical_hash(config_);
  name_ = o.name.empty() ? "campaign-" + config_hash_.substr(0, 12) : o.name;
}

std::size_t Campaign::initial_runs() const {
  return static_cast<std::size_t>(plan_.rows()) * static_cast<std::size_t>(options_.replicates);
}

// ---- the loop --------------------------------------------------------------------------------

namespace {

class Loop {
public:
  Loop(const Campaign& campaign, const doe::Design& refine_design, db::Store& store, Summary& s)
      : c_(campaign), o_(campaign.options()), sim_(campaign.simulator()),
        refine_design_(refine_design), store_(store), s_(s),
        k_(static_cast<Eigen::Index>(o_.space.size())),
        eval_(&sim_, store, s.campaign, o_.jobs, o_.progress, tally_, o_.executor) {
    experiment_ = sim_.configuration();
    for (int i = 0; i < o_.replicates; ++i)
      seeds_.push_back(o_.seed + i);
    for (int i = 0; i < o_.verify_replicates.value_or(o_.replicates); ++i)
      verify_seeds_.push_back(o_.seed + i);
  }

  void run() {
    Eigen::VectorXd lower = Eigen::VectorXd::Constant(k_, -1.0);
    Eigen::VectorXd upper = Eigen::VectorXd::Constant(k_, 1.0);
    if (!evaluate(c_.plan(), Progress::Stage::evaluate, 0, Eigen::VectorXd::Zero(k_))) return;
    double h = o_.refine.scale;
    for (int r = 0; r <= o_.refine.rounds; ++r) {
      Round round;
      round.round = r;
      round.design = r == 0 ? o_.design.name : config_refine_design();
      round.planned = static_cast<std::size_t>(r == 0 ? c_.plan().rows() : refine_design_.runs()) *
                      seeds_.size();
      if (r > 0) {
        // The trust region: a cube of half-width h around the best optimum so far, moved inside
        // the box so that the scaled design keeps its structure (no clipped, repeated points).
        const Eigen::VectorXd centre = s_.rounds[best_or_last()].optimum_coded;
        const Eigen::VectorXd c = centre.cwiseMax(-1.0 + h).cwiseMin(1.0 - h);
        lower = (c.array() - h).matrix();
        upper = (c.array() + h).matrix();
        const Eigen::MatrixXd d = refine_design_.coded_in_run_order();
        const double extent = d.cwiseAbs().maxCoeff();
        Eigen::MatrixXd points = (d * (h / extent)).rowwise() + c.transpose();
        points = points.cwiseMax(-1.0).cwiseMin(1.0); // rounding only: c +- h is inside
        o_.space.check_points(o_.space.decode_rows(points),
                              "refinement round " + std::to_string(r));
        for (Eigen::Index i = 0; i < points.rows(); ++i) {
          const Parameters p = physical_parameters(o_.space, points.row(i).transpose());
          try {
            sim_.validate(p);
          } catch (const InputError& e) {
            throw InputError("refinement round " + std::to_string(r) + ", point " +
                             std::to_string(i + 1) + " (" + describe_point(p) + "): " + e.what());
          }
        }
        if (!evaluate(points, Progress::Stage::refine, r, c)) return;
      }
      round.lower = lower;
      round.upper = upper;
      if (!fit_optimise_verify(round)) return;
      const bool within = round.within_tolerance;
      s_.rounds.push_back(std::move(round));
      update_best();
      if (within) {
        s_.status = Summary::Status::converged;
        s_.message = "verified error within the tolerance in round " + std::to_string(r);
        return;
      }
      if (r == o_.refine.rounds) break;
      // The next trust region: the first has half-width scale; later ones shrink, unless this
      // round's optimum sat on a face of its region inside the box (the answer lies beyond it).
      if (r > 0 && !on_inner_face(s_.rounds.back())) h *= o_.refine.shrink;
    }
    s_.status = Summary::Status::not_converged;
    s_.message = o_.refine.rounds == 0
                     ? "verified error above the tolerance and no refinement rounds configured"
                     : "verified error above the tolerance after " +
                           std::to_string(o_.refine.rounds) + " refinement rounds";
  }

  const detail::Tally& tally() const { return tally_; }
  const std::vector<Observation>& observations() const { return obs_; }

private:
  std::string config_refine_design() const { return o_.refine.design.value_or(o_.design).name; }

  void progress(Progress::Stage stage, int round, std::string message) const {
    if (!o_.progress) return;
    Progress p;
    p.stage = stage;
    p.round = round;
    p.message = std::move(message);
    o_.progress(p);
  }

  bool fail(std::string message) {
    s_.status = Summary::Status::failed;
    s_.message = std::move(message);
    return false;
  }

  PlannedRun planned(const Eigen::VectorXd& coded, std::int64_t seed) const {
    PlannedRun r;
    r.coded = coded;
    r.parameters = physical_parameters(o_.space, coded);
    r.seed = seed;
    r.spec.parameters = json(r.parameters);
    r.spec.experiment = experiment_;
    r.spec.experiment_kind = sim_.kind();
    r.spec.material = sim_.material();
    r.spec.fidelity = sim_.fidelity();
    r.spec.seed = seed;
    return r;
  }

  /// Evaluates the points (rows, coded) once per seed; false when the campaign must stop.
  /// `centre` (coded) is the centre of the points' region, towards which OnFailure::replace
  /// moves a failed point.
  bool evaluate(const Eigen::MatrixXd& points, Progress::Stage stage, int round,
                const Eigen::VectorXd& centre) {
    std::vector<PlannedRun> runs;
    // A repeated point is a replicate: its q-th repeat shifts the seeds by q replicates
    // (CampaignOptions::replicates).
    std::map<std::vector<double>, std::int64_t> repeats;
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
      const Eigen::VectorXd x = points.row(i).transpose();
      const std::int64_t q = repeats[std::vector<double>(x.data(), x.data() + x.size())]++;
      for (std::int64_t seed : seeds_)
        runs.push_back(planned(x, seed + q * static_cast<std::int64_t>(seeds_.size())));
    }
    std::vector<Observation> batch =
        eval_.evaluate(runs, stage, round, o_.on_failure == OnFailure::stop);
    if (!record(batch)) return false;
    if (o_.on_failure != OnFailure::replace) return true;
    // Completing the design: deterministic points, so a resumed campaign plans the same
    // replacements and finds them in the store.
    for (int attempt = 1; attempt <= kMaxReplacements; ++attempt) {
      std::vector<PlannedRun> again;
      std::vector<db::RunId> replaced;
      for (const Observation& ob : batch) {
        if (ob.status != db::RunStatus::failed) continue;
        const Eigen::VectorXd x = centre + 0.5 * (ob.run.coded - centre);
        PlannedRun p = planned(x, ob.run.seed);
        try {
          o_.space.check_points(o_.space.decode_rows(x.transpose()), "a replacement point");
          sim_.validate(p.parameters);
        } catch (const InputError& e) {
          progress(stage, round,
                   "run " + std::to_string(ob.id.value) + " is not replaced: " + e.what());
          continue;
        }
        again.push_back(std::move(p));
        replaced.push_back(ob.id);
      }
      if (again.empty()) break;
      progress(stage, round,
               "replacing " + std::to_string(again.size()) + " failed run" +
                   (again.size() == 1 ? "" : "s") + " by runs halfway to the centre (attempt " +
                   std::to_string(attempt) + " of " + std::to_string(kMaxReplacements) + ")");
      batch = eval_.evaluate(again, stage, round, false);
      if (!record(batch)) return false;
      for (std::size_t i = 0; i < batch.size(); ++i)
        s_.replacements.push_back(
            {replaced[i], batch[i].id, round, attempt, batch[i].status == db::RunStatus::done});
    }
    return true;
  }

  /// Appends a batch to the campaign's observations; false (campaign failed) when a run failed
  /// and on_failure is stop.
  bool record(const std::vector<Observation>& batch) {
    const Observation* first_failure = nullptr;
    for (const Observation& ob : batch) {
      if (ob.status == db::RunStatus::pending) continue;
      if (ob.status == db::RunStatus::failed && !first_failure) first_failure = &ob;
      if (ob.status == db::RunStatus::failed && failed_ids_.insert(ob.id.value).second)
        s_.failures.push_back(
            {ob.id, ob.run.parameters, ob.run.seed, ob.status, ob.reason, ob.reused});
      // A configuration asked for again (a verification point that a refinement design
      // repeats) is one run: fitting it twice would fake a replicate with zero pure error.
      if (run_ids_.insert(ob.id.value).second) obs_.push_back(ob);
    }
    s_.runs = run_ids_.size();
    if (first_failure && o_.on_failure == OnFailure::stop)
      return fail("run " + std::to_string(first_failure->id.value) + " failed (" +
                  first_failure->reason + ") and on_failure is stop");
    return true;
  }

  std::size_t best_or_last() const { return s_.best ? *s_.best : s_.rounds.size() - 1; }

  void update_best() {
    for (std::size_t i = 0; i < s_.rounds.size(); ++i) {
      const auto& e = s_.rounds[i].verified_error;
      if (!e) continue;
      if (!s_.best || *e < *s_.rounds[*s_.best].verified_error) s_.best = i;
    }
  }

  static bool on_inner_face(const Round& r) {
    for (Eigen::Index j = 0; j < r.optimum_coded.size(); ++j) {
      const double x = r.optimum_coded(j);
      if (r.lower(j) > -1.0 + kBoxSlack && x <= r.lower(j) + kBoxSlack) return true;
      if (r.upper(j) < 1.0 - kBoxSlack && x >= r.upper(j) - kBoxSlack) return true;
    }
    return false;
  }

  /// The existing surrogate of this fit (a resumed or rerun campaign), or a new row.
  db::SurrogateId store_surrogate(const surrogate::ResponseSurface& surface, int round,
                                  const std::vector<const Observation*>& rows,
                                  const Round& region) {
    json coded = json::array(), y = json::array(), ids = json::array();
    for (const Observation* ob : rows) {
      coded.push_back(vector_json(ob->run.coded));
      y.push_back(ob->scalars.at(surface.response()));
      ids.push_back(ob->id.value);
    }
    const std::string fit_hash = db::canonical_hash({{"round", round},
                                                     {"response", surface.response()},
                                                     {"model", to_string(surface.kind())},
                                                     {"coded", coded},
                                                     {"y", y}});
    for (const db::SurrogateRecord& rec : store_.surrogates(s_.campaign))
      if (rec.diagnostics.value("fit_hash", "") == fit_hash) return rec.id;
    json model = surface.to_json();
    json diagnostics = model.at("diagnostics");
    diagnostics["round"] = round;
    diagnostics["response"] = surface.response();
    diagnostics["fit_hash"] = fit_hash;
    diagnostics["run_ids"] = ids;
    diagnostics["region"] = {{"lower", vector_json(region.lower)},
                             {"upper", vector_json(region.upper)}};
    return store_.add_surrogate(
        {s_.campaign, std::string(to_string(surface.kind())), model, diagnostics});
  }

  std::optional<db::CalibrationRecord> stored_calibration(db::SurrogateId surrogate) const {
    for (const db::CalibrationRecord& rec : store_.calibrations(s_.campaign))
      if (rec.surrogate == surrogate) return rec;
    return std::nullopt;
  }

  bool fit_optimise_verify(Round& round) {
    const int r = round.round;
    // Fit: the done runs (inside the trust region for a local refinement fit), in plan order.
    std::vector<const Observation*> rows;
    std::size_t dropped = 0;
    const bool local = r > 0 && o_.refine.fit == RefineFit::local;
    for (const Observation& ob : obs_) {
      if (local && ((ob.run.coded - round.lower).minCoeff() < -kBoxSlack ||
                    (round.upper - ob.run.coded).minCoeff() < -kBoxSlack))
        continue;
      if (ob.status != db::RunStatus::done) {
        ++dropped;
        continue;
      }
      rows.push_back(&ob);
    }
    round.fitted = rows.size();
    Eigen::MatrixXd x(static_cast<Eigen::Index>(rows.size()), k_);
    for (std::size_t i = 0; i < rows.size(); ++i)
      x.row(static_cast<Eigen::Index>(i)) = rows[i]->run.coded.transpose();
    progress(Progress::Stage::fit, r,
             std::string(surrogate::to_string(o_.surrogate)) + " fit on " +
                 std::to_string(rows.size()) + " runs" +
                 (dropped ? " (" + std::to_string(dropped) + " failed runs dropped)" : ""));
    std::vector<surrogate::ResponseSurface> surfaces;
    for (const TargetSpec& t : o_.targets) {
      Eigen::VectorXd y(static_cast<Eigen::Index>(rows.size()));
      for (std::size_t i = 0; i < rows.size(); ++i)
        y(static_cast<Eigen::Index>(i)) = rows[i]->scalars.at(t.response);
      try {
        surfaces.push_back(
            surrogate::ResponseSurface::fit(o_.surrogate, o_.space, x, y, t.response));
      } catch (const InputError& e) {
        // The plan supported the model; what is left after dropping failed runs does not.
        return fail("round " + std::to_string(r) + ": the " + std::to_string(rows.size()) +
                    " done runs (" + std::to_string(dropped) +
                    " failed runs dropped) cannot support the surrogate: " + e.what());
      }
    }
    for (const surrogate::ResponseSurface& sf : surfaces) {
      round.surrogates.push_back(store_surrogate(sf, r, rows, round));
      round.r2[sf.response()] = sf.diagnostics().r2;
    }

    // Optimise on the surfaces, inside the region the fit is trusted in.
    progress(Progress::Stage::optimise, r, o_.algorithm + " on the surrogates");
    std::vector<optimizer::QuadraticResponse> models;
    models.reserve(surfaces.size());
    for (const surrogate::ResponseSurface& sf : surfaces) {
      const surrogate::QuadraticForm q = sf.quadratic_form();
      models.emplace_back(q.c, q.b, q.a);
    }
    std::vector<optimizer::Target> targets;
    for (std::size_t i = 0; i < o_.targets.size(); ++i)
      targets.push_back(
          {o_.targets[i].response, o_.targets[i].measured, o_.targets[i].weight, &models[i]});
    const optimizer::Problem problem(targets, round.lower, round.upper);
    optimizer::Options opt;
    opt.algorithm = o_.algorithm;
    opt.objective = o_.objective;
    opt.tolerance = o_.aim.value_or(o_.tolerance / 4.0);
    opt.multistart = o_.multistart;
    opt.seed = static_cast<std::uint64_t>(o_.seed);
    opt.compute_intervals = false;
    if (r > 0)
      opt.x0 = s_.rounds[best_or_last()].optimum_coded.cwiseMax(round.lower).cwiseMin(round.upper);
    round.optimisation = optimizer::solve(problem, opt);
    const optimizer::Summary& os = round.optimisation;
    const std::string optimiser = optimiser_label(o_.algorithm);
    if (os.status == optimizer::Status::failed) {
      if (!stored_calibration(round.surrogates.front())) {
        db::CalibrationSpec spec;
        spec.campaign = s_.campaign;
        spec.surrogate = round.surrogates.front();
        spec.dataset = s_.dataset;
        spec.optimiser = optimiser;
        spec.status = db::CalibrationStatus::failed;
        spec.reason = os.message.empty() ? "the optimiser found no usable point" : os.message;
        store_.add_calibration(spec);
      }
      s_.rounds.push_back(round);
      return fail("round " + std::to_string(r) + ": the optimiser failed: " + os.message);
    }
    round.optimum_coded = os.x;
    round.optimum = physical_parameters(o_.space, os.x);
    for (std::size_t i = 0; i < models.size(); ++i)
      round.predicted[o_.targets[i].response] = models[i].value(os.x);
    round.predicted_error = os.error;
    // Intervals: the extent of each factor over the set within the campaign's tolerance (not the
    // aim): how far a parameter may move, the others compensating, before a target leaves it.
    optimizer::Options iv = opt;
    iv.tolerance = o_.tolerance;
    iv.compute_intervals = true;
    iv.x0 = os.x;
    const optimizer::Summary is = optimizer::solve(problem, iv);
    if (is.status == optimizer::Status::in_tolerance)
      for (std::size_t j = 0; j < o_.space.size(); ++j) {
        const doe::Factor& f = o_.space[j];
        round.intervals[f.name] = {f.decode(is.intervals[j].lower),
                                   f.decode(is.intervals[j].upper)};
      }

    // The calibration row (found again on a resume: one per surrogate).
    std::optional<db::CalibrationRecord> stored = stored_calibration(round.surrogates.front());
    if (stored) {
      round.calibration = stored->id;
    } else {
      db::CalibrationSpec spec;
      spec.campaign = s_.campaign;
      spec.surrogate = round.surrogates.front();
      spec.dataset = s_.dataset;
      spec.optimiser = optimiser;
      spec.optimum = json(round.optimum);
      json intervals = json::object();
      for (const auto& [n, lh] : round.intervals)
        intervals[n] = {lh.first, lh.second};
      spec.intervals = intervals;
      spec.predicted = json(round.predicted);
      spec.status = db::CalibrationStatus::optimised;
      round.calibration = store_.add_calibration(spec);
    }

    // Verify: new simulations at the reported optimum.
    progress(Progress::Stage::verify, r,
             "verifying the optimum (predicted error " + fmt_f(100.0 * os.error, 2) + " %)");
    std::vector<PlannedRun> runs;
    for (std::int64_t seed : verify_seeds_)
      runs.push_back(planned(os.x, seed));
    const auto batch =
        eval_.evaluate(runs, Progress::Stage::verify, r, o_.on_failure == OnFailure::stop);
    std::map<std::string, double> sums;
    std::size_t done = 0;
    for (const Observation& ob : batch) {
      if (ob.status != db::RunStatus::done) continue;
      ++done;
      round.verification_runs.push_back(ob.id);
      for (const TargetSpec& t : o_.targets)
        sums[t.response] += ob.scalars.at(t.response);
    }
    if (!record(batch)) {
      s_.rounds.push_back(round);
      return false;
    }
    if (done == 0) {
      // Every verification run failed: nothing verified; refinement may still move away.
      progress(Progress::Stage::verify, r, "every verification run failed");
      return true;
    }
    for (auto& [name, sum] : sums)
      round.verified[name] = sum / static_cast<double>(done);
    const double error =
        error_of(o_.targets, round.verified, o_.objective, static_cast<std::size_t>(k_));
    round.verified_error = error;
    round.within_tolerance = error <= o_.tolerance;
    if (!stored || !stored->verification_run)
      store_.record_verification(*round.calibration, round.verification_runs.front(),
                                 json(round.verified), error,
                                 round.within_tolerance ? db::CalibrationStatus::verified
                                                        : db::CalibrationStatus::rejected);
    progress(Progress::Stage::verify, r,
             "verified error " + fmt_f(100.0 * error, 2) + " % (" +
                 (round.within_tolerance ? "within" : "above") + " the tolerance of " +
                 fmt_f(100.0 * o_.tolerance, 2) + " %)");
    return true;
  }

  const Campaign& c_;
  const Options& o_;
  const Simulator& sim_;
  const doe::Design& refine_design_;
  db::Store& store_;
  Summary& s_;
  Eigen::Index k_;
  detail::Tally tally_;
  detail::Evaluator eval_;
  json experiment_;
  std::vector<std::int64_t> seeds_, verify_seeds_;
  std::vector<Observation> obs_;
  std::set<std::int64_t> run_ids_, failed_ids_;
};

} // namespace

Summary Campaign::run(db::Store& store) const {
  const auto start = Clock::now();
  Summary s;
  s.name = name_;
  s.config_hash = config_hash_;
  s.parameter_names = options_.space.physical_names();
  db::CampaignSpec spec;
  spec.name = name_;
  spec.design = options_.design.name;
  spec.factors = options_.space.to_json();
  spec.fidelity = simulator_->fidelity();
  for (int i = 0; i < std::max(options_.replicates, options_.verify_replicates.value_or(1)); ++i)
    spec.seeds.push_back(options_.seed + i);
  spec.config = config_;
  spec.simulator = options_.simulator_source;
  s.resumed = store.find_campaign(name_).has_value();
  s.campaign = store.open_campaign(spec);
  // One runner per campaign: a second process started on the same campaign waits for the first
  // instead of racing it through fits and verifications, then resumes what it left (all of it
  // served from the store when it finished).
  if (!store.hold_campaign(s.campaign)) {
    if (options_.progress) {
      Progress p;
      p.stage = Progress::Stage::plan;
      p.message = "campaign " + name_ + " is being run by another process on store " +
                  store.path() +
                  "; waiting for it to finish (nothing is lost by stopping this one)";
      options_.progress(p);
    }
    while (!store.hold_campaign(s.campaign))
      std::this_thread::sleep_for(kHoldPoll);
    s.resumed = true;
  }
  const CampaignHold hold(store, s.campaign);
  store.set_campaign_status(s.campaign, db::CampaignStatus::running);
  // Stored before any run, so that a calibration is never written without its data.
  if (options_.dataset) s.dataset = store.put_dataset(*options_.dataset);
  // This process owns the campaign now: a run still `running` was left by a process that died.
  s.interrupted = store.mark_interrupted(
      s.campaign, "interrupted: the process running the campaign stopped; re-run on resume");
  if (options_.progress) {
    Progress p;
    p.stage = Progress::Stage::plan;
    p.total = initial_runs();
    p.message = std::string(s.resumed ? "resuming" : "starting") + " campaign " + name_ + " (" +
                std::to_string(initial_runs()) + " initial runs" +
                (s.interrupted ? ", " + std::to_string(s.interrupted) + " interrupted runs to redo"
                               : std::string()) +
                ")";
    options_.progress(p);
  }
  try {
    Loop loop(*this, refine_design_, store, s);
    loop.run();
    s.computed = loop.tally().computed;
    s.reused = loop.tally().reused;
    s.failed = s.failures.size();
  } catch (...) {
    try {
      store.set_campaign_status(s.campaign, db::CampaignStatus::failed);
    } catch (...) {
      // The store failed too; the original problem is the one to report.
    }
    throw;
  }
  store.set_campaign_status(s.campaign, s.status == Summary::Status::failed
                                            ? db::CampaignStatus::failed
                                            : db::CampaignStatus::done);
  s.wall_time_s = std::chrono::duration<double>(Clock::now() - start).count();
  if (options_.progress) {
    Progress p;
    p.stage = Progress::Stage::done;
    p.message = std::string(to_string(s.status)) + ": " + s.message;
    options_.progress(p);
  }
  return s;
}

} // namespace demcal::calibration
