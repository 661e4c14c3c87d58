// particle_size: the real powder is finer than the DEM particles, or polydisperse
// (docs/effects.md). Every preset coarse-grains the seed's powders (tens of micrometres) into
// millimetre pairs, and scales the cohesion with the size (ft4_parameters.hpp: f0 ~ L^2,
// Delta_gamma ~ L, which raises the Bond number f0 / (m g) ~ 1 / L as particles shrink); the
// scaling is exact for neither the packing nor the flow. Physics: the truth's pairs have radius
// r / coarse_graining_ratio (the parameter set rescaled to that size by the same rule), each
// pair's radius drawn uniformly from r (1 - spread) .. r (1 + spread) (dimensionless). Cost: about
// ratio^4 more work (ratio^3 particles, a ratio smaller time step).
#include "effect_list.hpp"

namespace demcal::experiments::effects {

EffectDefinition particle_size() {
  EffectDefinition d;
  d.name = "particle_size";
  d.represents = "finer (coarse-graining ratio) or polydisperse (size-distribution width) real "
                 "particles";
  d.params = {{"coarse_graining_ratio", "1", 1.25, 1.0, 1.6,
               "DEM particle radius over the real one: the truth's radius is r / ratio"},
              {"spread", "1", 0.0, 0.0, 0.4,
               "half-width of the uniform radius distribution as a fraction of the radius"}};
  // Finer or wider-spread particles pack and interlock differently, which a calibration
  // without the effect has absorbed in the sliding friction.
  d.interacts_with = {"mu_pp"};
  d.ft4 = [](const EffectValues& v, Ft4Options& o, Ft4Parameters&) {
    o.radius_scale /= v.at("coarse_graining_ratio");
    o.radius_spread = v.at("spread");
  };
  d.mixer = [](const EffectValues& v, MixerOptions& o, Ft4Parameters&, Ft4Parameters&) {
    o.radius_scale /= v.at("coarse_graining_ratio");
    o.radius_spread = v.at("spread");
  };
  return d;
}

} // namespace demcal::experiments::effects
