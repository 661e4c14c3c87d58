#pragma once
// A closed-form simulator: responses that are polynomials of the parameters, with optional
// Gaussian noise, failure regions and an artificial run time. It exercises the whole campaign loop
// (store, resume, refinement, failures) in milliseconds and with a known answer, through the same
// Simulator interface as the DEM experiments. docs/calibration.md, "The analytic simulator".
//
// Response family. With the scaled parameters u_p = (p - offset_p) / scale_p (offset 0 and scale
// 1 unless configured), every response r is
//
//   r(p) = c_r + sum_t a_t prod_{q in t} u_q  +  sigma_r z_r(p, seed)
//
// a constant plus monomials (a term lists one or more parameter names, a name may repeat:
// ["mu_pp", "mu_pp"] is u_mu_pp^2, ["mu_pp", "e"] an interaction), plus noise: z_r is a standard
// normal deviate drawn from a std::mt19937_64 seeded with the first 64 bits of
// SHA-256(canonical JSON of {parameters, response, seed}), mapped by Box-Muller with demcal's own
// uniform mapping. So the noise is deterministic per (seed, parameters): a run served from the
// store equals the same run recomputed, on any platform.
//
// Failure injection: a run whose parameters lie inside a failure region (every listed parameter
// within its closed interval) fails with the region's reason, as a DEM run fails when particles
// escape. Curves: optionally, for a response r, a curve of n points (x_k, x_k r) with
// x_k = k / (n - 1), a stand-in for a cumulative flow-energy profile.
#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "demcal/calibration/simulator.hpp"

namespace demcal::calibration {

struct AnalyticTerm {
  std::vector<std::string> of; ///< parameter names multiplied together (degree = of.size())
  double coefficient = 0.0;
};

struct AnalyticResponse {
  std::string name;
  double constant = 0.0;
  std::vector<AnalyticTerm> terms;
  double noise_sd = 0.0; ///< standard deviation of the additive noise, in the response's units
};

struct AnalyticFailure {
  std::map<std::string, std::pair<double, double>> where; ///< parameter -> [lo, hi]
  std::string reason;
};

struct AnalyticCurve {
  std::string name;     ///< curve name
  std::string response; ///< the scalar response it scales
  int points = 2;
};

struct AnalyticConfig {
  std::string fidelity = "exact";
  std::string material = "synthetic";
  std::map<std::string, double> offsets; ///< u_p = (p - offset_p) / scale_p
  std::map<std::string, double> scales;
  std::vector<AnalyticResponse> responses;
  std::vector<AnalyticFailure> failures;
  std::vector<AnalyticCurve> curves;
  /// Artificial run time of every run (seconds), for tests that must kill a campaign mid-way.
  /// Not part of configuration(): it does not change a result.
  double sleep_s = 0.0;
  /// When not empty, every run appends one line to this file when it starts: the first 16 hex
  /// digits of db::canonical_hash({"parameters": ..., "seed": ...}), so that tests can count
  /// simulator invocations across processes (a killed run included). Not part of
  /// configuration().
  std::string trace_file;
};

class AnalyticSimulator final : public Simulator {
public:
  /// Throws InputError for an inconsistent configuration (no response, duplicate names, a zero or
  /// non-finite scale, an empty term, an inverted failure interval, a curve of an unknown
  /// response or with fewer than 2 points, a negative sleep).
  explicit AnalyticSimulator(AnalyticConfig config);
  /// The "simulator" object of a campaign file: {"kind": "analytic", "fidelity", "material",
  /// "offsets", "scales", "responses": {NAME: {"constant", "terms": [{"of": [...],
  /// "coefficient"}], "noise_sd"}}, "fail": [{"where": {NAME: [lo, hi]}, "reason"}],
  /// "curves": [{"name", "response", "points"}], "sleep_s", "trace_file"}.
  static std::unique_ptr<Simulator> from_json(const JsonNode& node);

  const AnalyticConfig& config() const { return config_; }
  /// The noise-free value of a response (InputError for an unknown name or missing parameter).
  double exact(const std::string& response, const Parameters& parameters) const;

  std::string kind() const override { return "analytic"; }
  std::string fidelity() const override { return config_.fidelity; }
  std::string material() const override { return config_.material; }
  nlohmann::json configuration() const override;
  std::vector<std::string> responses() const override;
  void validate(const Parameters& parameters) const override;
  SimulationResult run(const Parameters& parameters, std::int64_t seed) const override;

private:
  double scaled(const std::string& name, const Parameters& parameters) const;

  AnalyticConfig config_;
};

} // namespace demcal::calibration
