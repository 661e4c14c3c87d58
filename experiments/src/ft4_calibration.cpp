#include "demcal/experiments/ft4_calibration.hpp"

#include <algorithm>
#include <cmath>

#include "demcal/db/hash.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::experiments {

Ft4Measurements ft4_targets(const MaterialData& data, double tip_speed_mm_s) {
  Ft4Measurements m;
  m.file = data.file;
  m.name = data.name;
  m.schema_version = data.schema_version;
  m.versioned = data.versioned;
  m.tip_speed = tip_speed_mm_s * 1e-3;
  const std::string speed = fmt_g(tip_speed_mm_s, 4) + " mm/s";
  if (!data.has_measurements)
    throw InputError(data.file + ": /: no \"measurements\": calibrate needs a measured E_T at " +
                     speed + " (docs/datasets.md)");
  if (data.measurements.ft4_bfe.empty())
    throw InputError(data.file +
                     ": /measurements: no \"ft4_bfe\" results: calibrate needs a measured E_T");
  std::string measured;
  double sum = 0.0, sum2 = 0.0;
  for (const Ft4BfeResult& t : data.measurements.ft4_bfe) {
    if (std::abs(t.tip_speed_mm_s - tip_speed_mm_s) > 1e-9) {
      const std::string s = fmt_g(t.tip_speed_mm_s, 4);
      if (measured.find(s + " ") == std::string::npos) measured += s + " ";
      continue;
    }
    sum += t.E_T_mJ;
    sum2 += t.E_T_mJ * t.E_T_mJ;
    m.tests.push_back(t);
    if (m.E_T_source.empty()) m.E_T_source = t.source;
    if (t.cv_percent && !m.E_T_cv_stated) {
      m.E_T_cv_stated = true;
      m.E_T_cv = *t.cv_percent / 100.0;
      m.E_T_cv_source = t.source;
    }
    if (!t.Ec_curve.empty() && m.Ec.empty()) {
      m.Ec = t.Ec_curve;
      m.Ec_source = t.source;
    }
  }
  m.repeats = m.tests.size();
  if (m.repeats == 0)
    throw InputError(data.file + ": /measurements/ft4_bfe: no E_T measured at " + speed +
                     ", the tip speed calibrate matches (measured at: " + measured + "mm/s)");
  const double n = static_cast<double>(m.repeats);
  m.E_T_mJ = sum / n;
  if (m.repeats > 1 && !m.E_T_cv_stated)
    m.E_T_cv = std::sqrt(std::max(0.0, (sum2 - n * m.E_T_mJ * m.E_T_mJ) / (n - 1.0))) / m.E_T_mJ;
  if (const auto& b = data.measurements.bulk_density_kg_m3) {
    m.has_bulk_density = true;
    m.bulk_density = b->value;
    m.bulk_density_source = b->source;
  }
  return m;
}

Ft4Measurements read_ft4_measurements(const nlohmann::json& doc, const std::string& file,
                                      double tip_speed_mm_s) {
  return ft4_targets(parse_material_data(doc, file), tip_speed_mm_s);
}

Ft4Measurements calibration_targets(const MaterialFile& material,
                                    const std::optional<std::string>& data_path,
                                    double tip_speed_mm_s) {
  if (!data_path) return ft4_targets(material.data, tip_speed_mm_s);
  const Dataset d = load_dataset(*data_path);
  return ft4_targets(d.material(material.name), tip_speed_mm_s);
}

nlohmann::json ft4_campaign_document(const MaterialFile& material, const Ft4Measurements& data,
                                     const CalibrateSettings& s) {
  const Ft4Preset& to = ft4_preset(s.fidelity);
  if (material.ranges.size() != ft4_factor_names().size())
    throw InputError(material.file + ": /calibration_ranges must give all seven factors (e, mu_pp, "
                                     "chi, psi, f0, surface_energy, rho_s)");
  // Ranges of the size-dependent factors belong to a preset: rescale them like a parameter set.
  const double ratio = to.particle_radius / ft4_preset(material.ranges_preset).particle_radius;
  nlohmann::json factors = nlohmann::json::array();
  for (const std::string& f : ft4_factor_names()) {
    auto [lo, hi] = material.ranges.at(f);
    if (f == "f0") {
      lo *= ratio * ratio;
      hi *= ratio * ratio;
    } else if (f == "surface_energy") {
      lo *= ratio;
      hi *= ratio;
    }
    factors.push_back({{"name", f}, {"low", lo}, {"high", hi}});
  }
  nlohmann::json targets = nlohmann::json::array();
  targets.push_back({{"response", "E_T"}, {"measured", data.E_T_mJ}, {"weight", 1.0}});
  if (s.bulk_density_target) {
    if (!data.has_bulk_density)
      throw InputError(data.file +
                       ": /measurements/bulk_density_kg_m3 is missing: the split-bed bulk density "
                       "is a target of calibrate (or pass --no-bulk-density)");
    targets.push_back(
        {{"response", "bulk_density"}, {"measured", data.bulk_density}, {"weight", 1.0}});
  }
  nlohmann::json simulator = {{"kind", "ft4"},
                              {"material", material.name},
                              {"fidelity", s.fidelity},
                              {"tip_speed_mm_s", data.tip_speed * 1e3}};
  // Only a shorter stroke is written: the instrument's 70 mm is the simulator's default, and a
  // campaign document without the key keeps the identity of the campaigns stored before it.
  if (s.stroke_mm != 70.0) simulator["stroke_mm"] = s.stroke_mm;
  nlohmann::json doc = {{"simulator", simulator},
                        {"factors", factors},
                        {"design", s.design},
                        {"surrogate", s.surrogate},
                        {"optimizer", s.optimizer},
                        {"targets", targets},
                        {"tolerance", s.tolerance_percent},
                        {"refine", s.refine},
                        {"seed", s.seed},
                        {"replicates", s.replicates},
                        {"on_failure", "continue"},
                        {"data", ft4_targets_dataset(material, data, targets)}};
  // Only when set, so that the campaigns stored before the option keep their identity.
  if (s.verify_replicates > 0) doc["verify_replicates"] = s.verify_replicates;
  return doc;
}

nlohmann::json ft4_targets_dataset(const MaterialFile& material, const Ft4Measurements& data,
                                   const nlohmann::json& targets) {
  const nlohmann::json content = {{"format", "demcal-targets"},
                                  {"version", 1},
                                  {"test", "FT4 BFE"},
                                  {"file", data.file},
                                  {"tip_speed_mm_s", data.tip_speed * 1e3},
                                  {"targets", targets},
                                  {"provenance", provenance(material, data)}};
  // Named by its content, so that changed data (or the same material's data from another file)
  // is stored next to the old, never over it.
  return {{"name", data.name + " FT4 targets " + db::canonical_hash(content).substr(0, 12)},
          {"material", data.name},
          {"source", data.file},
          {"content", content}};
}

std::vector<std::string> provenance(const MaterialFile& material, const Ft4Measurements& data) {
  std::vector<std::string> out;
  out.push_back("data for " + data.name + ": " + data.file + " (" +
                (data.versioned ? "schema version " + std::to_string(data.schema_version)
                                : std::string("unversioned material file, read as schema 1")) +
                ")");
  std::string et = "E_T = " + fmt_g(data.E_T_mJ, 6) + " mJ at " + fmt_g(data.tip_speed * 1e3, 4) +
                   " mm/s: the mean of " + std::to_string(data.repeats) + " repeat" +
                   (data.repeats == 1 ? "" : "s");
  if (data.E_T_cv_stated)
    et += ", CV " + fmt_g(100.0 * data.E_T_cv, 3) + " % as stated (" + data.E_T_cv_source + ")";
  else if (data.repeats > 1)
    et += ", CV " + fmt_g(100.0 * data.E_T_cv, 3) + " % of the repeats";
  out.push_back(et);
  for (const Ft4BfeResult& t : data.tests)
    out.push_back("  repeat " + std::to_string(t.repeat) +
                  (t.test ? " (test " + std::to_string(*t.test) + ")" : std::string()) +
                  ": E_T = " + fmt_g(t.E_T_mJ, 10) + " mJ: " + t.source);
  if (data.has_bulk_density)
    out.push_back("bulk density = " + fmt_g(data.bulk_density, 6) +
                  " kg/m^3: " + data.bulk_density_source);
  if (!data.Ec.empty())
    out.push_back("E_c(z) curve (" + std::to_string(data.Ec.size()) +
                  " points): " + data.Ec_source);
  out.push_back("factor ranges from " + material.file + " (" + material.ranges_source + ")");
  out.push_back("fixed parameters (seed Table 5) and base set from " + material.file + ": " +
                material.defaults.source);
  return out;
}

} // namespace demcal::experiments
