// blade_twist_error (truth only): the FT4 blade's twist differs from the modelled table
// (docs/effects.md; NOTES.md section 4: the twist law is reconstructed, not published). Outside
// the candidates (tests the "not explained" answer). Geometry: every face angle of the twist
// table multiplied by factor (dimensionless); the blade's validation keeps the angles below
// 90 deg.
#include "effect_list.hpp"

namespace demcal::experiments::effects {

EffectDefinition blade_twist_error() {
  EffectDefinition d;
  d.name = "blade_twist_error";
  d.role = EffectRole::truth_only;
  d.represents = "the FT4 blade twisted more or less than the modelled table";
  d.params = {{"factor", "1", 0.8, 0.5, 1.3, "multiplies every face angle of the twist table"}};
  d.ft4 = [](const EffectValues& v, Ft4Options& o, Ft4Parameters&) {
    for (TwistPoint& t : o.blade.twist)
      t.angle *= v.at("factor");
  };
  return d;
}

} // namespace demcal::experiments::effects
