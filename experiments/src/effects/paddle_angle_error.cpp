// paddle_angle_error (truth only): the real paddles are set at another angle than the model's
// (docs/effects.md). An instrument error outside the effect library's candidates: it tests that
// the diagnosis answers "not explained" instead of forcing a candidate. Geometry: each blade's
// angle magnitude grows by offset [deg] (sign kept; mixer_geometry.hpp blade_angles).
#include <cmath>
#include <numbers>

#include "demcal/util/error.hpp"
#include "effect_list.hpp"

namespace demcal::experiments::effects {

EffectDefinition paddle_angle_error() {
  EffectDefinition d;
  d.name = "paddle_angle_error";
  d.role = EffectRole::truth_only;
  d.represents = "the mixer's paddles set at another angle than modelled";
  d.params = {{"offset_deg", "deg", 10.0, -30.0, 30.0, "added to every blade angle's magnitude"}};
  d.mixer = [](const EffectValues& v, MixerOptions& o, Ft4Parameters&, Ft4Parameters&) {
    const double off = v.at("offset_deg") * std::numbers::pi / 180.0;
    MixerGeometry& g = o.geometry;
    if (g.blade_angles.empty()) {
      g.blade_angle += off;
    } else {
      for (double& a : g.blade_angles)
        a = std::copysign(std::abs(a) + off, a);
    }
  };
  return d;
}

} // namespace demcal::experiments::effects
