#include "demcal/diagnosis/identifiability.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "demcal/diagnosis/distributions.hpp"
#include "demcal/diagnosis/statistics.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::diagnosis {

namespace {

/// The measurement an observation belongs to: {name, kind}.
std::pair<std::string, std::string> measurement_of(const std::string& id) {
  const ObservationId o = parse_id(id);
  switch (o.kind) {
  case Observable::ft4_energy:
    return {"ft4/" + o.subject + "/E_T@" + fmt_g(o.tip_speed, 6), "tip_speed"};
  case Observable::ft4_segment:
    return {"ft4/" + o.subject + "/Ef@" + fmt_g(o.tip_speed, 6), "ec_shape"};
  case Observable::bulk_density:
    return {"ft4/" + o.subject + "/bulk_density", "bulk_density"};
  case Observable::chroma:
  case Observable::rsd:
    return {"mix/" + o.subject + "/stop@" + fmt_g(o.time_s, 6) + "s", "mixing_stop"};
  case Observable::fill_level:
    return {"mix/" + o.subject + "/fill_level", "fill_level"};
  }
  throw InvariantError("identifiability: an observable without a measurement");
}

} // namespace

Identifiability identifiability(const std::vector<Observation>& obs,
                                const std::map<std::string, std::vector<double>>& set_predictions,
                                const std::vector<std::size_t>& calibration, double alpha) {
  if (!(alpha > 0.0 && alpha < 1.0))
    throw InputError("identifiability: alpha must be in (0, 1), got " + fmt_g(alpha, 6));
  const std::set<std::size_t> in_cal(calibration.begin(), calibration.end());
  Identifiability out;
  std::vector<MeasurementSeparation> list;
  std::map<std::string, std::size_t> index; // measurement -> position in list
  std::map<std::string, bool> all_calibration;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const auto p = set_predictions.find(obs[i].id);
    if (p == set_predictions.end() || p->second.size() < 2) continue;
    const std::vector<double>& v = p->second;
    if (!std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); })) continue;
    const auto [name, kind] = measurement_of(obs[i].id);
    auto [it, fresh] = index.emplace(name, list.size());
    if (fresh) {
      MeasurementSeparation m;
      m.measurement = name;
      m.kind = kind;
      m.sets = v.size();
      m.in_calibration = true;
      list.push_back(m);
    }
    MeasurementSeparation& m = list[it->second];
    const double u = std::sqrt(obs[i].u_meas * obs[i].u_meas + obs[i].u_seed * obs[i].u_seed +
                               obs[i].u_num * obs[i].u_num);
    const double scale = weight_scale(u, obs[i].measured);
    const double ratio = replica_sd(v) / scale;
    m.separation += ratio * ratio;
    ++m.observations;
    m.sets = std::min(m.sets, v.size());
    out.sets = std::max(out.sets, v.size());
    if (!in_cal.count(i)) m.in_calibration = false;
    if (ratio > m.max_ratio || m.max_observation.empty()) {
      m.max_ratio = ratio;
      m.max_observation = obs[i].id;
    }
  }
  for (MeasurementSeparation& m : list) {
    m.threshold = chi2_upper_quantile(alpha, static_cast<double>(m.observations));
    m.separates = m.separation > m.threshold;
    if (m.separates && !m.in_calibration) out.unique = false;
  }
  std::stable_sort(list.begin(), list.end(),
                   [](const MeasurementSeparation& a, const MeasurementSeparation& b) {
                     return a.separation / a.threshold > b.separation / b.threshold;
                   });
  for (const MeasurementSeparation& m : list)
    if (!m.in_calibration) {
      out.best = m.measurement;
      break;
    }
  out.measurements = std::move(list);
  return out;
}

nlohmann::json to_json(const Identifiability& r) {
  nlohmann::json list = nlohmann::json::array();
  for (const MeasurementSeparation& m : r.measurements)
    list.push_back({{"measurement", m.measurement},
                    {"kind", m.kind},
                    {"observations", m.observations},
                    {"sets", m.sets},
                    {"separation", m.separation},
                    {"threshold", m.threshold},
                    {"separates", m.separates},
                    {"in_calibration", m.in_calibration},
                    {"max_ratio", m.max_ratio},
                    {"max_observation", m.max_observation}});
  return {{"sets", r.sets}, {"unique", r.unique}, {"best", r.best}, {"measurements", list}};
}

} // namespace demcal::diagnosis
