#include "demcal/experiments/ft4_calibration.hpp"

#include <cmath>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::experiments {

Ft4Measurements read_ft4_measurements(const nlohmann::json& doc, const std::string& file,
                                      double tip_speed_mm_s) {
  const JsonNode root(doc, file);
  Ft4Measurements m;
  m.file = file;
  m.tip_speed = tip_speed_mm_s * 1e-3;
  if (!root.has("measurements"))
    root.fail("no \"measurements\": calibrate needs a measured E_T at " + fmt_g(tip_speed_mm_s, 4) +
              " mm/s (docs/datasets.md)");
  const JsonNode meas = root.child("measurements");
  meas.allow_keys({"ft4_bfe", "bulk_density_kg_m3", "source"});
  if (!meas.has("ft4_bfe")) meas.fail("no \"ft4_bfe\" results: calibrate needs a measured E_T");
  double sum = 0.0, sum2 = 0.0;
  for (const JsonNode& t : meas.array("ft4_bfe", 1)) {
    t.allow_keys({"tip_speed_mm_s", "repeat", "E_T_mJ", "Ec_curve", "source", "cv"});
    const double v = t.number("tip_speed_mm_s", {0.0, 1000.0, true, false});
    if (std::abs(v - tip_speed_mm_s) > 1e-9) continue;
    const double e = t.number("E_T_mJ", Range::positive());
    sum += e;
    sum2 += e * e;
    ++m.repeats;
    const std::string src = t.string("source");
    if (m.E_T_source.empty()) m.E_T_source = src;
    if (t.has("Ec_curve") && m.Ec.empty()) {
      for (const JsonNode& p : t.array("Ec_curve", 2)) {
        if (!p.raw().is_array() || p.size() != 2) p.fail("expected [depth_mm, Ec_mJ]");
        m.Ec.emplace_back(p.at(0).as_number(Range::non_negative()),
                          p.at(1).as_number(Range::any()));
      }
      m.Ec_source = src;
    }
  }
  if (m.repeats == 0)
    meas.child("ft4_bfe").fail("no E_T measured at " + fmt_g(tip_speed_mm_s, 4) +
                               " mm/s, the tip speed calibrate matches");
  const double n = static_cast<double>(m.repeats);
  m.E_T_mJ = sum / n;
  if (m.repeats > 1)
    m.E_T_cv = std::sqrt(std::max(0.0, (sum2 - n * m.E_T_mJ * m.E_T_mJ) / (n - 1.0))) / m.E_T_mJ;
  if (meas.has("bulk_density_kg_m3")) {
    const JsonNode b = meas.child("bulk_density_kg_m3");
    b.allow_keys({"value", "source"});
    m.bulk_density = b.number("value", {1.0, 30000.0, false, false});
    m.bulk_density_source = b.string("source");
    m.has_bulk_density = true;
  }
  return m;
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
  return {{"simulator",
           {{"kind", "ft4"},
            {"material", material.name},
            {"fidelity", s.fidelity},
            {"tip_speed_mm_s", data.tip_speed * 1e3}}},
          {"factors", factors},
          {"design", s.design},
          {"surrogate", s.surrogate},
          {"optimizer", s.optimizer},
          {"targets", targets},
          {"tolerance", s.tolerance_percent},
          {"refine", s.refine},
          {"seed", s.seed},
          {"on_failure", "continue"}};
}

std::vector<std::string> provenance(const MaterialFile& material, const Ft4Measurements& data) {
  std::vector<std::string> out;
  std::string et = "E_T = " + fmt_g(data.E_T_mJ, 6) + " mJ at " + fmt_g(data.tip_speed * 1e3, 4) +
                   " mm/s (" + std::to_string(data.repeats) + " repeat" +
                   (data.repeats == 1 ? "" : "s");
  if (data.repeats > 1) et += ", CV " + fmt_g(100.0 * data.E_T_cv, 3) + " %";
  out.push_back(et + ") from " + data.file + ": " + data.E_T_source);
  if (data.has_bulk_density)
    out.push_back("bulk density = " + fmt_g(data.bulk_density, 6) + " kg/m^3 from " + data.file +
                  ": " + data.bulk_density_source);
  if (!data.Ec.empty())
    out.push_back("E_c(z) curve (" + std::to_string(data.Ec.size()) + " points) from " + data.file +
                  ": " + data.Ec_source);
  out.push_back("factor ranges from " + material.file + " (" + material.ranges_source + ")");
  out.push_back("fixed parameters (seed Table 5) and base set from " + material.file + ": " +
                material.defaults.source);
  return out;
}

} // namespace demcal::experiments
