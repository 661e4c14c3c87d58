// shaft_speed_error (truth only): the mixer's shaft turns at another speed than its nominal rpm
// (docs/effects.md): a drive's slip or a misread setting, outside the candidates (tests the
// "not explained" answer). Kinematics: rpm multiplied by factor (dimensionless).
#include "effect_list.hpp"

namespace demcal::experiments::effects {

EffectDefinition shaft_speed_error() {
  EffectDefinition d;
  d.name = "shaft_speed_error";
  d.role = EffectRole::truth_only;
  d.represents = "the mixer's shaft speed differs from the nominal rpm";
  d.params = {{"factor", "1", 1.2, 0.5, 2.0, "actual over nominal shaft speed"}};
  d.mixer = [](const EffectValues& v, MixerOptions& o, Ft4Parameters&, Ft4Parameters&) {
    o.rpm *= v.at("factor");
  };
  return d;
}

} // namespace demcal::experiments::effects
