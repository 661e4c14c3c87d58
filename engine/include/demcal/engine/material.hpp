#pragma once
// Species and interactions, kept apart as in MercuryDPM: a Material is what one body is made of;
// an Interaction is what happens when two materials touch (restitution, friction, rolling friction
// and the contact law). Interactions are looked up once per run into a dense pair table.
#include <string>
#include <vector>

namespace demcal::engine {

/// Elastic solid. Units: shear_modulus G [Pa], density rho [kg/m^3], Poisson ratio nu [-].
/// A rigid material (walls of Chung & Ooi's tests 2-4) has zero compliance: it contributes nothing
/// to 1/E* and 1/G*.
struct Material {
  std::string name;
  double shear_modulus = 0.0;
  double poisson_ratio = 0.0;
  double density = 0.0;
  bool rigid = false;

  /// Young's modulus E = 2 G (1 + nu) [Pa].
  double youngs_modulus() const { return 2.0 * shear_modulus * (1.0 + poisson_ratio); }
  /// Hertz compliance (1 - nu^2)/E [1/Pa]; zero for a rigid material.
  double normal_compliance() const {
    return rigid ? 0.0 : (1.0 - poisson_ratio * poisson_ratio) / youngs_modulus();
  }
  /// Mindlin compliance (2 - nu)/G [1/Pa]; zero for a rigid material.
  double shear_compliance() const { return rigid ? 0.0 : (2.0 - poisson_ratio) / shear_modulus; }
};

/// Parameters of the EEPA contact law (Thakur et al. 2014; contact_laws.hpp), used when
/// Interaction::model is "eepa". Defaults: the seed's Table 5.
struct EepaParameters {
  double plasticity_ratio = 0.9;    // lambda_p in [0, 1)
  double overlap_exponent = 1.5;    // n >= 1
  double adhesion_exponent = 5.0;   // x >= 1
  double pull_off_force = 0.0;      // f0 [N], <= 0 (attractive)
  double surface_energy = 0.0;      // Delta gamma [J/m^2], >= 0
  double adhesion_stiffness = -1.0; // k_adh [N/m^x] given directly; < 0: from surface_energy
  double tangential_stiffness_ratio = 2.0 / 7.0; // K_tm
  double loading_stiffness = -1.0; // k1 [N/m^n] given directly; < 0: (4/3) E* sqrt(R*), n = 3/2
};

/// Interaction of two materials. restitution e in [0, 1], friction mu >= 0 (Coulomb),
/// rolling_friction mu_r >= 0 (dimensionless, constant directional torque), model: registered
/// contact-law name (contact_laws.hpp).
struct Interaction {
  std::string material_a, material_b;
  std::string model = "hertz_mindlin";
  double restitution = 0.5;
  double friction = 0.5;
  double rolling_friction = 0.0;
  EepaParameters eepa{};
};

/// Effective modulus 1/E* = (1 - nu_i^2)/E_i + (1 - nu_j^2)/E_j [Pa] (NOTES.md section 2, with the
/// nu^2 that Hertz needs).
double effective_youngs(const Material& a, const Material& b);
/// Effective shear modulus 1/G* = (2 - nu_i)/G_i + (2 - nu_j)/G_j [Pa] (Mindlin).
double effective_shear(const Material& a, const Material& b);

} // namespace demcal::engine
