// sampling_depth: the lab's scoop reaches another depth than the 20 mm the analysis assumes
// (docs/effects.md). The seed took its colorimetric samples with a scoop at the surface
// (section 6.1) without a stated depth; the concentration under the surface differs from the top
// layer's while the bed is still segregated. Measurement: the scoop depth [mm] of the 8 samples
// (mixer_observables.hpp Scoop). The particles' motion is untouched.
#include "effect_list.hpp"

namespace demcal::experiments::effects {

EffectDefinition sampling_depth() {
  EffectDefinition d;
  d.name = "sampling_depth";
  d.represents = "scoop depth of the colorimetric samples other than the assumed 20 mm";
  d.measurement_only = true;
  d.params = {{"depth_mm", "mm", 40.0, 5.0, 80.0, "depth of the scoop below the bed surface"}};
  d.mixer = [](const EffectValues& v, MixerOptions& o, Ft4Parameters&, Ft4Parameters&) {
    o.scoop.depth = v.at("depth_mm") * 1e-3;
  };
  return d;
}

} // namespace demcal::experiments::effects
