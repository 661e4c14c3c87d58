#pragma once
// Helpers of the calibration suites: temporary directories and campaign files over the analytic
// simulator with a known answer.
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "demcal/calibration/calibration.hpp"
#include "demcal/db/store.hpp"
#include "demcal/util/json_input.hpp"

#include "temp_dir.hpp"

namespace demcal::testing {

using json = nlohmann::json;

/// Rows a store holds per table: what a rerun or a rejected input must not change.
struct Counts {
  std::size_t campaigns = 0, runs = 0, surrogates = 0, calibrations = 0;
  friend bool operator==(const Counts&, const Counts&) = default;
};

inline Counts counts(const std::string& path) {
  const db::Store s(path, db::OpenMode::read_only);
  Counts n;
  n.runs = s.runs({}, false).size();
  for (const auto& c : s.campaigns()) {
    ++n.campaigns;
    n.surrogates += s.surrogates(c.id).size();
    n.calibrations += s.calibrations(c.id).size();
  }
  return n;
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

inline std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

inline std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);)
    out.push_back(l);
  return out;
}

/// The seed paper's seven factors (Pantaleev et al. 2017; illustrative ranges, docs/design.md)
/// with the derived wall frictions mu_pg = chi mu_pp and mu_pb = psi mu_pp.
inline json seed_factors() {
  return json::parse(R"([
    {"name": "e", "low": 0.2, "high": 0.6},
    {"name": "mu_pp", "low": 0.3, "high": 0.9},
    {"name": "chi", "low": 0.2, "high": 1.0},
    {"name": "psi", "low": 0.2, "high": 1.0},
    {"name": "f0", "low": -0.005, "high": -0.0001},
    {"name": "surface_energy", "low": 0.001, "high": 0.1, "scale": "log"},
    {"name": "rho_s", "low": 1000, "high": 2000}])");
}

inline json seed_derived() {
  return json::parse(R"([
    {"name": "mu_pg", "kind": "product", "operands": ["chi", "mu_pp"], "ratio_max": 1},
    {"name": "mu_pb", "kind": "product", "operands": ["psi", "mu_pp"], "ratio_max": 1}])");
}

/// An analytic stand-in for the FT4 test over the seed factors: the total flow energy E_T (mJ)
/// and the bulk density (kg/m^3) with the main effects of a cohesive powder (friction, cohesion
/// and density raise E_T, restitution lowers it), mild curvature in mu_pp and rho_s, an mu_pp*e
/// interaction, and Gaussian noise. The parameters are scaled by the centre and half-width of
/// their ranges (u = coded value for the linear factors), so the coefficients read as effects.
/// Surface energy is a log-scale factor but enters linearly in natural units: curved in coded
/// units, which a linear surrogate over the whole box cannot follow - the reason to refine.
inline json seed_simulator(double noise_e_t = 0.3, double noise_rho = 1.0) {
  json s = json::parse(R"({
    "kind": "analytic",
    "fidelity": "exact",
    "material": "synthetic-lactose",
    "offsets": {"e": 0.4, "mu_pp": 0.6, "chi": 0.6, "psi": 0.6, "f0": -0.00255,
                "surface_energy": 0.05, "rho_s": 1500, "mu_pg": 0.36},
    "scales": {"e": 0.2, "mu_pp": 0.3, "chi": 0.4, "psi": 0.4, "f0": 0.00245,
               "surface_energy": 0.05, "rho_s": 500, "mu_pg": 0.3},
    "responses": {
      "E_T": {"constant": 120, "terms": [
        {"of": ["mu_pp"], "coefficient": 25}, {"of": ["surface_energy"], "coefficient": 10},
        {"of": ["mu_pg"], "coefficient": 8}, {"of": ["e"], "coefficient": -5},
        {"of": ["rho_s"], "coefficient": 12}, {"of": ["f0"], "coefficient": 2},
        {"of": ["mu_pp", "mu_pp"], "coefficient": 4}, {"of": ["mu_pp", "e"], "coefficient": 2}]},
      "bulk_density": {"constant": 600, "terms": [
        {"of": ["rho_s"], "coefficient": 150}, {"of": ["surface_energy"], "coefficient": -20},
        {"of": ["mu_pp"], "coefficient": 10}, {"of": ["rho_s", "rho_s"], "coefficient": 8}]}
    }})");
  s["responses"]["E_T"]["noise_sd"] = noise_e_t;
  s["responses"]["bulk_density"]["noise_sd"] = noise_rho;
  return s;
}

/// A known truth inside the box; the targets are its noise-free responses, so a calibration
/// within tolerance exists.
inline calibration::Parameters seed_truth() {
  return {{"e", 0.45},     {"mu_pp", 0.7},  {"chi", 0.5},
          {"psi", 0.6},    {"f0", -0.002},  {"surface_energy", 0.02},
          {"rho_s", 1600}, {"mu_pg", 0.35}, {"mu_pb", 0.42}};
}

/// The seed workflow on the analytic simulator: PB-12, linear surrogate, E_T and bulk density.
inline json seed_campaign(double tolerance_percent = 1.0, int refine = 3) {
  const auto sim = calibration::AnalyticSimulator::from_json(JsonNode(seed_simulator(), "sim"));
  const auto& a = dynamic_cast<const calibration::AnalyticSimulator&>(*sim);
  json c;
  c["simulator"] = seed_simulator();
  c["factors"] = seed_factors();
  c["derived"] = seed_derived();
  c["design"] = "pb12";
  c["surrogate"] = "linear";
  c["optimizer"] = {{"algorithm", "slsqp"}, {"multistart", 1}};
  c["targets"] = {{{"response", "E_T"}, {"measured", a.exact("E_T", seed_truth())}, {"weight", 1}},
                  {{"response", "bulk_density"},
                   {"measured", a.exact("bulk_density", seed_truth())},
                   {"weight", 1}}};
  c["tolerance"] = tolerance_percent;
  c["refine"] = refine;
  c["seed"] = 1;
  c["on_failure"] = "continue";
  return c;
}

} // namespace demcal::testing
