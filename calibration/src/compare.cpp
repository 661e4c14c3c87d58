#include "demcal/calibration/compare.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <utility>

#include "demcal/db/hash.hpp"
#include "demcal/db/store.hpp"
#include "demcal/doe/random.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"
#include "evaluator.hpp"

namespace demcal::calibration {

namespace {

using json = nlohmann::json;
using detail::kNaN;

// Leverages this close to 1 leave the LOO prediction undefined (as in response_surface.cpp).
constexpr double kLeverageOne = 1e-10;

const char* const kValidation = "validation";

std::string campaign_label(const db::CampaignRecord& c) {
  return "campaign " + c.name + " (id " + std::to_string(c.id.value) + ")";
}

/// A stored JSON object name -> number as Parameters; non-numbers are left out.
Parameters parameters_of(const json& j) {
  Parameters p;
  if (!j.is_object()) return p;
  for (const auto& [k, v] : j.items())
    if (v.is_number()) p[k] = v.get<double>();
  return p;
}

/// The coded point of physical parameters (the factors of `space`, by name).
std::optional<Eigen::VectorXd> coded_point(const doe::FactorSpace& space, const Parameters& p) {
  Eigen::VectorXd natural(static_cast<Eigen::Index>(space.size()));
  for (std::size_t j = 0; j < space.size(); ++j) {
    const auto it = p.find(space[j].name);
    if (it == p.end()) return std::nullopt;
    natural(static_cast<Eigen::Index>(j)) = it->second;
  }
  return space.encode(natural);
}

int role_rank(const std::string& role) {
  if (role == "design") return 0;
  if (role == "refinement") return 1;
  if (role == "verification") return 2;
  return 3;
}

void sort_points(std::vector<ParityPoint>& points) {
  std::stable_sort(points.begin(), points.end(), [](const ParityPoint& a, const ParityPoint& b) {
    if (a.round != b.round) return a.round < b.round;
    if (role_rank(a.role) != role_rank(b.role)) return role_rank(a.role) < role_rank(b.role);
    return a.run < b.run;
  });
}

/// A surrogate of the loop, as campaign.cpp stores it.
struct StoredFit {
  db::SurrogateRecord record;
  int round = 0;
  std::string response;
  std::vector<db::RunId> runs; ///< fit order
};

std::optional<StoredFit> read_fit(const db::SurrogateRecord& rec) {
  const json& d = rec.diagnostics;
  if (!d.is_object() || !d.contains("round") || !d.contains("response") || !d.contains("run_ids") ||
      !d["round"].is_number_integer() || !d["response"].is_string() || !d["run_ids"].is_array())
    return std::nullopt; // not one of the loop's fits
  StoredFit f;
  f.record = rec;
  f.round = d["round"].get<int>();
  f.response = d["response"].get<std::string>();
  for (const json& id : d["run_ids"])
    f.runs.push_back(db::RunId{id.get<std::int64_t>()});
  return f;
}

json number_or_null(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

json score_json(const PredictionScore& s) {
  return {{"n", s.n},
          {"rmse", number_or_null(s.rmse)},
          {"r2", number_or_null(s.r2)},
          {"max_abs_error", number_or_null(s.max_abs_error)},
          {"mean_relative_error", number_or_null(s.mean_relative_error)}};
}

/// The stored simulator description of a campaign: {kind, fidelity, material, configuration}.
const json& stored_simulator(const db::CampaignRecord& c) {
  if (!c.config.is_object() || !c.config.contains("simulator") ||
      !c.config["simulator"].is_object() || !c.config["simulator"].contains("kind"))
    throw InputError(campaign_label(c) +
                     " has no simulator in its stored configuration (not a campaign of the "
                     "calibration loop)");
  return c.config["simulator"];
}

json simulator_description(const Simulator& s) {
  return {{"kind", s.kind()},
          {"fidelity", s.fidelity()},
          {"material", s.material()},
          {"configuration", s.configuration()}};
}

} // namespace

PredictionScore score(const std::vector<const ParityPoint*>& points, bool loo) {
  PredictionScore s;
  double sse = 0.0, sum = 0.0, max_abs = 0.0, rel = 0.0;
  std::size_t rel_n = 0;
  std::vector<double> ys;
  for (const ParityPoint* p : points) {
    const double pred = loo ? p->loo : p->predicted;
    if (!std::isfinite(p->simulated) || !std::isfinite(pred)) continue;
    const double e = p->simulated - pred;
    sse += e * e;
    max_abs = std::max(max_abs, std::abs(e));
    if (p->simulated != 0.0) {
      rel += std::abs(e) / std::abs(p->simulated);
      ++rel_n;
    }
    sum += p->simulated;
    ys.push_back(p->simulated);
  }
  s.n = ys.size();
  if (s.n == 0) return s;
  const double n = static_cast<double>(s.n);
  s.rmse = std::sqrt(sse / n);
  s.max_abs_error = max_abs;
  if (rel_n > 0) s.mean_relative_error = rel / static_cast<double>(rel_n);
  const double mean = sum / n;
  double sst = 0.0;
  for (double y : ys)
    sst += (y - mean) * (y - mean);
  if (s.n >= 2 && sst > 0.0) s.r2 = 1.0 - sse / sst;
  return s;
}

doe::FactorSpace campaign_space(const db::CampaignRecord& c) {
  if (!c.config.is_object() || !c.config.contains("factors"))
    throw InputError(campaign_label(c) + " has no factors in its stored configuration");
  return doe::FactorSpace::from_json(c.config["factors"], campaign_label(c) + " factors");
}

CampaignComparison compare_campaign(const db::Store& store, db::CampaignId id,
                                    std::optional<int> round) {
  const std::optional<db::CampaignRecord> rec = store.campaign(id);
  if (!rec)
    throw InputError("no campaign with id " + std::to_string(id.value) + " in store " +
                     store.path());
  const std::string label = campaign_label(*rec);
  CampaignComparison out;
  out.campaign = id;
  out.name = rec->name;
  out.space = campaign_space(*rec);
  const json& cfg = rec->config;
  if (cfg.contains("tolerance") && cfg["tolerance"].is_number())
    out.tolerance = cfg["tolerance"].get<double>();
  out.seed =
      !rec->seeds.empty() ? rec->seeds.front() : cfg.value("seed", static_cast<std::int64_t>(1));
  if (cfg.contains("targets") && cfg["targets"].is_array())
    for (const json& t : cfg["targets"])
      out.targets.push_back(
          {t.value("response", std::string()), t.value("measured", 0.0), t.value("weight", 1.0)});
  if (out.targets.empty()) throw InputError(label + " has no targets in its stored configuration");

  // The loop's fits: one per (round, response); a fit stored twice (a rerun that fitted the same
  // runs again) is found again by its hash, so the last row is as good as the first.
  std::map<std::pair<int, std::string>, StoredFit> fits;
  std::set<int> rounds;
  std::map<std::int64_t, int> round_of_surrogate;
  for (const db::SurrogateRecord& s : store.surrogates(id))
    if (auto f = read_fit(s)) {
      rounds.insert(f->round);
      round_of_surrogate[s.id.value] = f->round;
      fits[{f->round, f->response}] = std::move(*f);
    }
  if (fits.empty())
    throw InputError(label + " has no surrogate yet: its first round has not been fitted (run "
                             "`demcal campaigns run` to finish it)");
  out.rounds.assign(rounds.begin(), rounds.end());

  // One calibration per round (linked to the round's first surrogate); the best has the smallest
  // verified error.
  std::map<int, db::CalibrationRecord> calibration_of;
  for (const db::CalibrationRecord& c : store.calibrations(id)) {
    // Every calibration of a campaign links the same dataset (Options::dataset).
    if (c.dataset && !out.data) out.data = store.dataset(*c.dataset);
    if (c.surrogate) {
      const auto it = round_of_surrogate.find(c.surrogate->value);
      if (it != round_of_surrogate.end()) calibration_of[it->second] = c;
    }
  }
  if (out.data && out.data->content.contains("provenance") &&
      out.data->content["provenance"].is_array())
    for (const json& line : out.data->content["provenance"])
      if (line.is_string()) out.provenance.push_back(line.get<std::string>());
  std::optional<int> best;
  for (const auto& [r, c] : calibration_of)
    if (c.error && (!best || *c.error < *calibration_of[*best].error)) best = r;
  if (round) {
    if (rounds.count(*round) == 0) {
      std::string list;
      for (int r : rounds)
        list += (list.empty() ? "" : ", ") + std::to_string(r);
      throw InputError(label + " has no round " + std::to_string(*round) +
                       " with surrogates (its rounds: " + list + ")");
    }
    out.round = *round;
  } else {
    out.round = best ? *best : *rounds.rbegin();
  }
  out.best = best && *best == out.round;

  // The role of every done run: the first event of the loop that needed it. Events in loop order
  // are keyed design 0, verification of round r 2r + 1, refinement of round r >= 1 2r.
  const std::vector<db::RunRecord> runs = store.runs({.campaign = id}, true);
  const std::map<db::RunId, std::string> roles = store.run_roles(id);
  std::map<std::int64_t, int> first_event;
  auto note = [&](db::RunId run, int key) {
    auto [it, added] = first_event.emplace(run.value, key);
    if (!added) it->second = std::min(it->second, key);
  };
  for (const auto& [key, fit] : fits)
    for (db::RunId r : fit.runs)
      note(r, key.first == 0 ? 0 : 2 * key.first);
  for (const auto& [r, c] : calibration_of) {
    if (c.verification_run) note(*c.verification_run, 2 * r + 1);
    const Parameters optimum = parameters_of(c.optimum);
    if (optimum.empty()) continue;
    for (const db::RunRecord& run : runs)
      if (parameters_of(run.parameters) == optimum) note(run.id, 2 * r + 1);
  }
  const int after_last = 2 * (*rounds.rbegin() + 1);

  for (const db::RunRecord& run : runs)
    if (run.status == db::RunStatus::failed)
      out.failed.push_back(
          {run.id, parameters_of(run.parameters), run.seed, run.status, run.reason, false});

  for (const TargetSpec& t : out.targets) {
    const auto fit_it = fits.find({out.round, t.response});
    if (fit_it == fits.end())
      throw InputError(label + ": round " + std::to_string(out.round) +
                       " has no surrogate of the target response \"" + t.response + "\"");
    const StoredFit& fit = fit_it->second;
    ResponseComparison rc;
    rc.response = t.response;
    rc.surrogate = fit.record.id;
    rc.model = fit.record.type;
    rc.round = fit.round;
    rc.surface = surrogate::ResponseSurface::from_json(
        fit.record.coefficients, label + " surrogate #" + std::to_string(fit.record.id.value));
    const surrogate::Diagnostics& d = rc.surface->diagnostics();
    if (d.runs != fit.runs.size())
      throw InputError(label + " surrogate #" + std::to_string(fit.record.id.value) + " lists " +
                       std::to_string(fit.runs.size()) + " runs but was fitted to " +
                       std::to_string(d.runs));
    rc.fitted = d.runs;
    std::map<std::int64_t, std::size_t> row;
    for (std::size_t i = 0; i < fit.runs.size(); ++i)
      row[fit.runs[i].value] = i;

    for (const db::RunRecord& run : runs) {
      if (run.status != db::RunStatus::done) continue;
      const auto event = first_event.find(run.id.value);
      const auto role = roles.find(run.id);
      if (event == first_event.end() && role != roles.end() && role->second == kValidation)
        continue; // validate() scores these
      const int key = event != first_event.end() ? event->second : after_last;
      ParityPoint p;
      p.run = run.id;
      p.seed = run.seed;
      p.parameters = parameters_of(run.parameters);
      p.round = key == 0 ? 0 : key / 2;
      p.role = key == 0 ? "design" : key % 2 == 1 ? "verification" : "refinement";
      for (const db::Response& r : run.responses)
        if (!r.is_curve() && r.name == t.response) p.simulated = r.value;
      if (!std::isfinite(p.simulated)) continue;
      const auto x = coded_point(out.space, p.parameters);
      if (!x) continue; // a run without the campaign's factors cannot be placed
      p.predicted = rc.surface->predict(*x);
      if (const auto it = row.find(run.id.value); it != row.end()) {
        const auto i = static_cast<Eigen::Index>(it->second);
        p.fitted_index = it->second;
        const double one_minus_h = 1.0 - d.leverage(i);
        p.loo = one_minus_h > kLeverageOne ? p.simulated - d.residuals(i) / one_minus_h : kNaN;
      }
      rc.points.push_back(std::move(p));
    }
    sort_points(rc.points);

    // R^2 and Q^2 of the fitted points, from their predictions and LOO predictions.
    std::vector<const ParityPoint*> fitted, held_out;
    for (const ParityPoint& p : rc.points)
      (p.fitted() ? fitted : held_out).push_back(&p);
    const PredictionScore in_fit = score(fitted, false);
    const PredictionScore loo = score(fitted, true);
    rc.r2 = in_fit.r2;
    rc.q2 = loo.n == fitted.size() ? loo.r2 : kNaN;
    rc.held_out = score(held_out, false);
    out.responses.push_back(std::move(rc));
  }
  return out;
}

std::unique_ptr<Simulator> rebuild_simulator(const db::CampaignRecord& c,
                                             const SimulatorRegistry& registry) {
  const json& stored = stored_simulator(c);
  const std::string kind = stored["kind"].is_string() ? stored["kind"].get<std::string>() : "";
  json source;
  std::string origin;
  if (!c.simulator.is_null()) {
    source = c.simulator;
    origin = "the simulator object stored with " + campaign_label(c);
  } else {
    // A campaign stored before the simulator object was kept: its resolved configuration is the
    // only description left, which a simulator whose configuration() is its own input reads back.
    source = stored.value("configuration", json::object());
    if (source.is_object()) source["kind"] = kind;
    origin = "the resolved configuration of " + campaign_label(c) +
             " (stored without its simulator object; rerun the campaign once with this demcal to "
             "store it)";
  }
  std::unique_ptr<Simulator> sim;
  try {
    sim = registry.make(JsonNode(source, "simulator of " + campaign_label(c)));
  } catch (const InputError& e) {
    throw InputError("cannot build the " + kind + " simulator again from " + origin + ": " +
                     e.what());
  }
  if (db::canonical_hash(simulator_description(*sim)) != db::canonical_hash(stored))
    throw InputError("the " + kind + " simulator built again from " + origin +
                     " is not the one the campaign ran (its kind, fidelity, material or "
                     "configuration differ, e.g. a parameter file changed since): its runs "
                     "would not be comparable with the campaign's");
  return sim;
}

std::vector<Parameters> validation_points(const doe::FactorSpace& space, std::size_t n,
                                          std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const auto k = static_cast<Eigen::Index>(space.size());
  Eigen::MatrixXd natural(static_cast<Eigen::Index>(n), k);
  for (Eigen::Index i = 0; i < natural.rows(); ++i) {
    Eigen::VectorXd coded(k);
    for (Eigen::Index j = 0; j < k; ++j)
      coded(j) = 2.0 * doe::uniform01(rng) - 1.0;
    natural.row(i) = space.decode(coded).transpose();
  }
  space.check_points(natural, "validation points");
  const std::vector<std::string> names = space.physical_names();
  std::vector<Parameters> out;
  for (Eigen::Index i = 0; i < natural.rows(); ++i) {
    const std::vector<double> values = space.physical(natural.row(i).transpose());
    Parameters p;
    for (std::size_t j = 0; j < names.size(); ++j)
      p[names[j]] = values[j];
    out.push_back(std::move(p));
  }
  return out;
}

ValidationReport validate(const Simulator& simulator, const doe::FactorSpace& space,
                          db::Store& store, CampaignComparison& comparison,
                          const ValidationOptions& options) {
  if (options.points < 1)
    throw InputError("validation needs at least 1 point (got " + std::to_string(options.points) +
                     ")");
  if (options.jobs < 1) throw InputError("jobs must be >= 1");
  if (!(space == comparison.space))
    throw InputError("the factor space given for validation is not the campaign's");
  const std::optional<db::CampaignRecord> rec = store.campaign(comparison.campaign);
  if (!rec)
    throw InputError("no campaign with id " + std::to_string(comparison.campaign.value) +
                     " in store " + store.path());
  // The validation runs must be the computation the campaign's runs were, or they score the
  // surrogate against another experiment.
  if (db::canonical_hash(simulator_description(simulator)) !=
      db::canonical_hash(stored_simulator(*rec)))
    throw InputError("the " + simulator.kind() +
                     " simulator given for validation is not the "
                     "one " +
                     campaign_label(*rec) + " ran");
  const std::vector<std::string> produced = simulator.responses();
  for (const ResponseComparison& rc : comparison.responses) {
    if (std::find(produced.begin(), produced.end(), rc.response) == produced.end())
      throw InputError("the " + simulator.kind() + " simulator does not give the response \"" +
                       rc.response + "\"");
    DEMCAL_ASSERT(rc.surface.has_value(), "a response comparison without its surrogate");
  }

  ValidationReport report;
  report.points = validation_points(space, options.points, options.seed);
  for (std::size_t i = 0; i < report.points.size(); ++i) {
    std::string where;
    for (const auto& [n, v] : report.points[i])
      where += (where.empty() ? "" : ", ") + n + " = " + fmt_g(v, 6);
    try {
      simulator.validate(report.points[i]);
    } catch (const InputError& e) {
      throw InputError("validation point " + std::to_string(i + 1) + " (" + where +
                       "): " + e.what());
    }
  }

  // The runs as the campaign plans its own (campaign.cpp): same identity, so a rerun finds them.
  const auto seed = static_cast<std::int64_t>(options.seed);
  const json experiment = simulator.configuration();
  std::vector<detail::PlannedRun> planned;
  for (const Parameters& p : report.points) {
    detail::PlannedRun r;
    r.coded = *coded_point(space, p);
    r.parameters = p;
    r.seed = seed;
    r.spec.parameters = json(p);
    r.spec.experiment = experiment;
    r.spec.experiment_kind = simulator.kind();
    r.spec.material = simulator.material();
    r.spec.fidelity = simulator.fidelity();
    r.spec.seed = seed;
    // Recorded up front with their role, so that a run stopped half-way is still known as one.
    const db::RunId id = store.plan_run(r.spec, comparison.campaign);
    store.set_run_role(comparison.campaign, id, kValidation);
    // Only a killed validation leaves one of these running: nothing else asks for this point.
    const auto stored = store.run(id);
    if (stored && stored->status == db::RunStatus::running)
      store.mark_interrupted(id, "interrupted: the validation computing it stopped; re-run");
    planned.push_back(std::move(r));
  }
  detail::Tally tally;
  detail::Evaluator evaluator(&simulator, store, comparison.campaign, options.jobs,
                              options.progress, tally);
  const std::vector<detail::Observation> obs =
      evaluator.evaluate(planned, Progress::Stage::evaluate, comparison.round, false);
  report.computed = tally.computed;
  report.reused = tally.reused;

  for (ResponseComparison& rc : comparison.responses) {
    std::vector<const ParityPoint*> validation;
    std::vector<ParityPoint> added;
    for (const detail::Observation& o : obs) {
      if (o.status != db::RunStatus::done) continue;
      ParityPoint p;
      p.run = o.id;
      p.role = kValidation;
      p.round = comparison.round;
      p.seed = o.run.seed;
      p.parameters = o.run.parameters;
      p.simulated = o.scalars.at(rc.response);
      p.predicted = rc.surface->predict(o.run.coded);
      added.push_back(std::move(p));
    }
    for (ParityPoint& p : added)
      rc.points.push_back(std::move(p));
    sort_points(rc.points);
    for (const ParityPoint& p : rc.points)
      if (p.role == kValidation) validation.push_back(&p);
    rc.validation = score(validation, false);
  }
  for (const detail::Observation& o : obs) {
    report.runs.push_back(o.id);
    if (o.status == db::RunStatus::failed)
      report.failures.push_back({o.id, o.run.parameters, o.run.seed, o.status, o.reason, o.reused});
  }
  return report;
}

json to_json(const CampaignComparison& c) {
  json responses = json::array();
  for (const ResponseComparison& rc : c.responses) {
    json points = json::array();
    for (const ParityPoint& p : rc.points)
      points.push_back({{"run", p.run.value},
                        {"role", p.role},
                        {"round", p.round},
                        {"seed", p.seed},
                        {"fitted", p.fitted()},
                        {"simulated", number_or_null(p.simulated)},
                        {"predicted", number_or_null(p.predicted)},
                        {"loo", number_or_null(p.loo)},
                        {"parameters", p.parameters}});
    json r = {{"response", rc.response},
              {"surrogate", rc.surrogate.value},
              {"model", rc.model},
              {"round", rc.round},
              {"fitted", rc.fitted},
              {"r2", number_or_null(rc.r2)},
              {"q2", number_or_null(rc.q2)},
              {"held_out", score_json(rc.held_out)},
              {"validation", score_json(rc.validation)},
              {"points", points}};
    if (rc.surface) {
      const surrogate::Diagnostics& d = rc.surface->diagnostics();
      r["r2_adj"] = number_or_null(d.r2_adj);
      r["rmse"] = number_or_null(d.rmse);
      r["press"] = number_or_null(d.press);
    }
    responses.push_back(std::move(r));
  }
  json failed = json::array();
  for (const RunOutcome& f : c.failed)
    failed.push_back({{"run", f.id.value}, {"seed", f.seed}, {"reason", f.reason}});
  json rounds = json::array();
  for (int r : c.rounds)
    rounds.push_back(r);
  json targets = json::array();
  for (const TargetSpec& t : c.targets)
    targets.push_back({{"response", t.response}, {"measured", t.measured}, {"weight", t.weight}});
  json data = nullptr;
  if (c.data)
    data = {{"dataset", c.data->id.value},
            {"name", c.data->name},
            {"material", c.data->material},
            {"source", c.data->source},
            {"provenance", c.provenance}};
  return {{"campaign", c.campaign.value},
          {"name", c.name},
          {"round", c.round},
          {"best_round", c.best},
          {"rounds", rounds},
          {"tolerance", number_or_null(c.tolerance)},
          {"targets", targets},
          {"data", data},
          {"responses", responses},
          {"failed", failed}};
}

} // namespace demcal::calibration
