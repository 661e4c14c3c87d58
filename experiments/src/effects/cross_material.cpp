// cross_material: the contact between the two powders of a mixer differs from the combining
// rule (docs/effects.md). The seed gave the cross contact the average of the two calibrated sets
// (its section 6.1) for want of a measurement; unlike surfaces adhere by their own work of
// adhesion, which no rule derives from the two pure powders. Physics: after the run's cross rule
// (mixer.hpp CrossRule), the cross contact's pull-off force and surface energy are multiplied by
// cohesion_factor and its sliding friction by friction_factor (both dimensionless). The FT4 (one
// powder) is untouched.
#include "effect_list.hpp"

namespace demcal::experiments::effects {

EffectDefinition cross_material() {
  EffectDefinition d;
  d.name = "cross_material";
  d.represents = "cohesion and friction between the two powders differ from the average rule";
  d.params = {
      {"cohesion_factor", "1", 0.5, 0.0, 4.0,
       "cross-contact pull-off force and surface energy as multiples of the rule's"},
      {"friction_factor", "1", 1.0, 0.25, 2.0, "cross-contact sliding friction as a multiple"}};
  d.mixer = [](const EffectValues& v, MixerOptions& o, Ft4Parameters&, Ft4Parameters&) {
    o.cross_cohesion_factor = v.at("cohesion_factor");
    o.cross_friction_factor = v.at("friction_factor");
  };
  return d;
}

} // namespace demcal::experiments::effects
