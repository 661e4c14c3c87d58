// Reports of a campaign: the text the CLI prints and the JSON of --json.
#include <algorithm>
#include <cmath>
#include <string>

#include "demcal/calibration/campaign.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::calibration {

namespace {

using json = nlohmann::json;

// JSON has no NaN: a statistic that does not exist (R^2 of constant responses) is null.
json number_or_null(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

json vector_json(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i)
    a.push_back(v(i));
  return a;
}

std::string percent(double fraction) {
  return fmt_f(100.0 * fraction, 2) + " %";
}

std::string pad(std::string s, std::size_t width) {
  if (s.size() < width) s.append(width - s.size(), ' ');
  return s;
}

} // namespace

const char* to_string(Summary::Status s) {
  switch (s) {
  case Summary::Status::converged:
    return "converged";
  case Summary::Status::not_converged:
    return "not_converged";
  case Summary::Status::failed:
    return "failed";
  }
  DEMCAL_ASSERT(false, "unhandled Summary::Status");
}

std::optional<double> Summary::verified_error() const {
  if (const Round* r = best_round()) return r->verified_error;
  return std::nullopt;
}

std::string Summary::report(const std::vector<TargetSpec>& targets) const {
  std::string out = "campaign " + name + " (id " + std::to_string(campaign.value) + ")" +
                    (resumed ? ", resumed" : "") + ": " + std::to_string(runs) + " runs (" +
                    std::to_string(computed) + " computed, " + std::to_string(reused) +
                    " reused, " + std::to_string(failed) + " failed)";
  if (interrupted > 0)
    out += "; " + std::to_string(interrupted) + " interrupted runs re-run in place";
  out += "\n";
  if (!failures.empty()) {
    out += "failed runs (dropped from the fits):\n";
    for (const RunOutcome& f : failures)
      out += "  run " + std::to_string(f.id.value) + " (seed " + std::to_string(f.seed) +
             "): " + f.reason + "\n";
  }
  if (!replacements.empty()) {
    out += "design completed (on_failure replace): each failed design run replaced by a run "
           "halfway to its region's centre:\n";
    for (const Replacement& r : replacements)
      out += "  round " + std::to_string(r.round) + ": run " + std::to_string(r.failed.value) +
             " -> run " + std::to_string(r.replacement.value) + " (attempt " +
             std::to_string(r.attempt) + ", " + (r.done ? "done" : "failed") + ")\n";
  }
  for (const Round& r : rounds) {
    out += "round " + std::to_string(r.round) + ": " + r.design + ", " + std::to_string(r.planned) +
           " runs planned, fit on " + std::to_string(r.fitted) + " (R^2";
    for (const auto& [name_, r2] : r.r2)
      out += " " + name_ + " " + (std::isfinite(r2) ? fmt_f(r2, 4) : std::string("n/a"));
    out += "), " + std::string(optimizer::to_string(r.optimisation.status)) + ", predicted error " +
           percent(r.predicted_error);
    if (r.verified_error)
      out += ", verified error " + percent(*r.verified_error) +
             (r.within_tolerance ? " (verified)" : " (rejected)");
    else if (r.optimisation.status != optimizer::Status::failed)
      out += ", not verified (every verification run failed)";
    out += "\n";
  }
  out += "status: " + std::string(to_string(status)) + ": " + message + "\n";
  const Round* b = best_round();
  if (!b) return out;
  out += "optimum (round " + std::to_string(b->round) + "):\n";
  std::size_t w = 8;
  for (const auto& [n, v] : b->optimum)
    w = std::max(w, n.size() + 2);
  for (const TargetSpec& t : targets)
    w = std::max(w, t.response.size() + 2);
  std::vector<std::string> order = parameter_names;
  if (order.empty())
    for (const auto& [n, v] : b->optimum)
      order.push_back(n);
  for (const std::string& n : order) {
    const auto value = b->optimum.find(n);
    if (value == b->optimum.end()) continue;
    std::string line = "  " + pad(n, w) + fmt_g(value->second, 6);
    const auto it = b->intervals.find(n);
    if (it != b->intervals.end())
      line = pad(line, w + 16) + "[" + fmt_g(it->second.first, 6) + ", " +
             fmt_g(it->second.second, 6) + "]";
    out += line + "\n";
  }
  out += "targets:\n";
  for (const TargetSpec& t : targets) {
    const auto p = b->predicted.find(t.response);
    const auto v = b->verified.find(t.response);
    out += "  " + pad(t.response, w) + "measured " + fmt_g(t.measured, 6);
    if (p != b->predicted.end()) out += "  predicted " + fmt_g(p->second, 6);
    if (v != b->verified.end())
      out += "  verified " + fmt_g(v->second, 6) + "  error " +
             percent(std::abs(t.measured - v->second) / std::abs(t.measured));
    out += "\n";
  }
  return out;
}

json Summary::to_json() const {
  json failures_j = json::array();
  for (const RunOutcome& f : failures)
    failures_j.push_back({{"run", f.id.value},
                          {"seed", f.seed},
                          {"reason", f.reason},
                          {"reused", f.reused},
                          {"parameters", f.parameters}});
  json replacements_j = json::array();
  for (const Replacement& r : replacements)
    replacements_j.push_back({{"round", r.round},
                              {"failed", r.failed.value},
                              {"replacement", r.replacement.value},
                              {"attempt", r.attempt},
                              {"done", r.done}});
  json rounds_j = json::array();
  for (const Round& r : rounds) {
    json surrogates_j = json::array();
    for (db::SurrogateId id : r.surrogates)
      surrogates_j.push_back(id.value);
    json r2 = json::object();
    for (const auto& [n, v] : r.r2)
      r2[n] = number_or_null(v);
    json intervals = json::object();
    for (const auto& [n, lh] : r.intervals)
      intervals[n] = {lh.first, lh.second};
    json vruns = json::array();
    for (db::RunId id : r.verification_runs)
      vruns.push_back(id.value);
    rounds_j.push_back(
        {{"round", r.round},
         {"design", r.design},
         {"planned", r.planned},
         {"fitted", r.fitted},
         {"region", {{"lower", vector_json(r.lower)}, {"upper", vector_json(r.upper)}}},
         {"surrogates", surrogates_j},
         {"r2", r2},
         {"optimiser_status", optimizer::to_string(r.optimisation.status)},
         {"optimiser_message", r.optimisation.message},
         {"optimum_coded", vector_json(r.optimum_coded)},
         {"optimum", r.optimum},
         {"intervals", intervals},
         {"predicted", r.predicted},
         {"predicted_error", number_or_null(r.predicted_error)},
         {"calibration", r.calibration ? json(r.calibration->value) : json(nullptr)},
         {"verification_runs", vruns},
         {"verified", r.verified},
         {"verified_error", r.verified_error ? json(*r.verified_error) : json(nullptr)},
         {"within_tolerance", r.within_tolerance}});
  }
  const auto e = verified_error();
  return {{"status", to_string(status)},
          {"message", message},
          {"campaign", campaign.value},
          {"name", name},
          {"config_hash", config_hash},
          {"resumed", resumed},
          {"interrupted", interrupted},
          {"runs", runs},
          {"computed", computed},
          {"reused", reused},
          {"failed", failed},
          {"failures", failures_j},
          {"replacements", replacements_j},
          {"rounds", rounds_j},
          {"best_round", best ? json(rounds[*best].round) : json(nullptr)},
          {"verified_error", e ? json(*e) : json(nullptr)},
          {"within_tolerance", within_tolerance()},
          {"wall_time_s", wall_time_s}};
}

} // namespace demcal::calibration
