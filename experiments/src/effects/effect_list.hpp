#pragma once
// The definitions of the effect library, one file each (effects.hpp); registry.cpp lists them.
#include "demcal/experiments/effects.hpp"

namespace demcal::experiments::effects {

EffectDefinition wall_adhesion();
EffectDefinition mixer_wall_friction();
EffectDefinition cross_material();
EffectDefinition particle_size();
EffectDefinition rate_dependence();
EffectDefinition chroma_nonlinearity();
EffectDefinition sampling_depth();
EffectDefinition paddle_angle_error();
EffectDefinition shaft_speed_error();
EffectDefinition blade_twist_error();

} // namespace demcal::experiments::effects
