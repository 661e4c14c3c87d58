#pragma once
// The effects switched on in one FT4 or mixer simulation, as data (effects.hpp holds the library
// that knows what each one does). A separate header so that the experiments' option structs can
// carry a set without depending on the library.
#include <map>
#include <string>
#include <vector>

namespace demcal::experiments {

/// One effect of the library (effects.hpp) with its parameter values by name; parameters left
/// out take the effect's documented defaults.
struct EffectSpec {
  std::string name;
  std::map<std::string, double> params;
  bool operator==(const EffectSpec&) const = default;
};

/// The effects of a simulation. They are applied in the order of the library's registration
/// table, whatever the order here, so a set means the same physics however it was written.
using EffectSet = std::vector<EffectSpec>;

/// Adhesion between the powder and the steel (FT4 blade; mixer vessel, shaft and paddles): the
/// powder-steel contact becomes EEPA with the powder's own plasticity, exponents and stiffness
/// ratio and the pull-off force and surface energy of the powder-powder contact multiplied by
/// these ratios (dimensionless, >= 0). Ratios, not absolute values, because both follow the
/// parameter set's particle-size rescaling (f0 ~ L^2, surface energy ~ L). All zero: the seed's
/// Hertz-Mindlin without adhesion.
struct WallAdhesion {
  double surface_energy_ratio = 0.0;
  double pull_off_ratio = 0.0;
  bool active() const { return surface_energy_ratio > 0.0 || pull_off_ratio > 0.0; }
  bool operator==(const WallAdhesion&) const = default;
};

/// The knobs the effects set on a run (radius scale in [0.5, 1.5], radius spread in [0, 0.45],
/// steel adhesion ratios in [0, 10]); InputError prefixed with `where` otherwise.
void validate_knobs(const std::string& where, double radius_scale, double radius_spread,
                    const WallAdhesion& steel_adhesion);

} // namespace demcal::experiments
