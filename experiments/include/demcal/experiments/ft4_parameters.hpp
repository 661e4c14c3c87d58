#pragma once
// The DEM parameter set of a powder and the fidelity presets of the virtual lab tests
// (docs/ft4.md, "Parameter sets" and "Fidelity presets").
//
// A parameter set holds the seven factors of the seed's Table 4a (e, mu_pp, chi, psi, f0,
// surface_energy, rho_s) and the values the seed's Table 5 fixes (lambda_p, K_tm, n, x, mu_r),
// for paired particles with EEPA between them and Hertz-Mindlin at the walls. It names the preset
// its size-dependent values belong to: f0 and surface_energy depend on the particle size, so a set
// used at another preset is rescaled (NOTES.md section 2, Thakur, Ooi and Ahmadian 2015):
//   n = 3/2:  E* fixed (the Hertz stiffness (4/3) E* sqrt(R*) already scales with L),
//             f0 ~ L^2,  Delta_gamma ~ L   (f_min = -(3/2) pi Delta_gamma a, a ~ L),
// with L the particle radius; the ratio is of the presets' radii. The shear modulus is the
// preset's, not a calibration factor.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "demcal/calibration/simulator.hpp"

namespace demcal {
class JsonNode;
}

namespace demcal::experiments {

/// Fidelity preset: particle size, count and stiffness chosen together (docs/ft4.md).
struct Ft4Preset {
  std::string name;
  double particle_radius = 0.0; // radius of each sphere of a pair [m]
  long pairs = 0; // typical pairs in the split bed (documentation; the fill is sized by ft4.cpp)
  double shear_modulus = 0.0;     // particle shear modulus G [Pa]
  double rayleigh_fraction = 0.2; // time step as a fraction of the Rayleigh time (seed: 0.2 T_R)
  bool sweep_split = false;       // split by sweeping the upper vessel (else delete above)
  std::string purpose;
};

/// micro, quick, standard, paper.
const std::vector<Ft4Preset>& ft4_presets();
/// InputError naming the allowed presets when the name is unknown.
const Ft4Preset& ft4_preset(const std::string& name);

/// The DEM parameter set (units: f0 in N, attractive when negative; surface_energy in J/m^2;
/// rho_s in kg/m^3; the rest dimensionless). chi and psi are the particle-vessel (glass) and
/// particle-blade (steel) friction coefficients as ratios to mu_pp (seed Table 4a), at most 1.
struct Ft4Parameters {
  std::string material; // material name the set describes ("" when none)
  std::string preset = "quick";
  std::string source; // where the values come from (a calibration, a default, a file)
  double e = 0.5;
  double mu_pp = 0.5;
  double chi = 0.6;
  double psi = 0.6;
  double f0 = -1e-4;
  double surface_energy = 1.0;
  double rho_s = 1400.0;
  double lambda_p = 0.9;
  double K_tm = 2.0 / 7.0;
  double n = 1.5;
  double x = 5.0;
  double mu_r = 0.01;
  double poisson_ratio = 0.25;
};

/// Names accepted by set_parameter (the calibration factors first).
const std::vector<std::string>& ft4_parameter_names();
/// The seven factors of the seed's Table 4a.
const std::vector<std::string>& ft4_factor_names();
/// Allowed physical range of a named parameter, as text for messages, and the check.
std::string ft4_parameter_range(const std::string& name);
/// Sets one named value; InputError for an unknown name or a value outside its physical range.
void set_parameter(Ft4Parameters& p, const std::string& name, double value);
double get_parameter(const Ft4Parameters& p, const std::string& name);
/// Applies calibration parameters by name (unknown names are an InputError).
void apply(Ft4Parameters& p, const calibration::Parameters& values);
/// InputError naming `where` and the parameter when a value is outside its physical range.
void validate(const Ft4Parameters& p, const std::string& where);

/// Reads a parameter file ({"format": "demcal-parameters", "version": 1, "material", "preset",
/// "source", "parameters": {name: value}}) or the "dem_parameters" object of a material file.
Ft4Parameters parameters_from_json(const JsonNode& node);
Ft4Parameters load_parameters(const std::string& file);
nlohmann::json to_json(const Ft4Parameters& p);
void save_parameters(const Ft4Parameters& p, const std::string& file);

/// The set rescaled to another preset (f0 ~ L^2, surface_energy ~ L); *warning receives the
/// message to print when a rescaling happened (empty otherwise).
Ft4Parameters rescaled(const Ft4Parameters& p, const Ft4Preset& to, std::string* warning);

} // namespace demcal::experiments
