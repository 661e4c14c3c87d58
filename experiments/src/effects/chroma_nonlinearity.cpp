// chroma_nonlinearity: the colorimeter's chroma is not linear in the concentration
// (docs/effects.md). The seed converted its samples' colour to a mixing state through chroma
// (Eq. 20) as if L*a*b* mixed linearly with the concentration, and suspected that it does not
// (its section 6.3). Measurement: the scoop colour becomes the power law of mixer_observables.hpp,
//   Lab = w Lab_A + (1 - w) Lab_B,  w = c^gamma,
// c the number fraction of powder A, gamma dimensionless (1: linear). The particles' motion is
// untouched, so stored snapshots can be re-measured.
#include "effect_list.hpp"

namespace demcal::experiments::effects {

EffectDefinition chroma_nonlinearity() {
  EffectDefinition d;
  d.name = "chroma_nonlinearity";
  d.represents = "non-linear concentration-to-colour mapping of the colorimeter";
  d.measurement_only = true;
  d.params = {{"exponent", "1", 1.5, 0.3, 3.0, "gamma of the colour weight c^gamma"}};
  d.mixer = [](const EffectValues& v, MixerOptions& o, Ft4Parameters&, Ft4Parameters&) {
    o.colour_mixing = ColourMixing::power;
    o.colour_exponent = v.at("exponent");
  };
  return d;
}

} // namespace demcal::experiments::effects
