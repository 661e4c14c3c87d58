// mixer_wall_friction: the powder-steel friction in the mixer differs from the FT4 blade's
// (docs/effects.md). The seed calibrated one particle-steel friction ratio psi on the FT4's
// polished blade and carried it into the mixer, whose rolled stainless-steel vessel and paddles
// have another finish. Physics: in the mixer only, the Hertz-Mindlin powder-steel friction
// coefficient is psi_mixer mu_pp for both powders (psi_mixer dimensionless, a ratio to the
// powder's mu_pp like the seed's psi); the FT4 is untouched.
#include "effect_list.hpp"

namespace demcal::experiments::effects {

EffectDefinition mixer_wall_friction() {
  EffectDefinition d;
  d.name = "mixer_wall_friction";
  d.represents = "particle-steel friction in the mixer decoupled from the FT4 blade's psi";
  d.params = {{"psi_mixer", "1", 0.3, 0.05, 1.0,
               "mixer powder-steel friction as a ratio to mu_pp (replaces psi in the mixer)"}};
  d.mixer = [](const EffectValues& v, MixerOptions&, Ft4Parameters& a, Ft4Parameters& b) {
    a.psi = v.at("psi_mixer");
    b.psi = v.at("psi_mixer");
  };
  return d;
}

} // namespace demcal::experiments::effects
