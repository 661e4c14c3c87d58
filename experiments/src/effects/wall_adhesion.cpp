// wall_adhesion: the powder sticks to steel (docs/effects.md). The seed modelled the walls with
// Hertz-Mindlin without adhesion because its powders did not visibly stick to glass or steel;
// a thin adhering layer on the paddles and the mixer wall would still slow the exchange near the
// walls, which is where the seed's prediction was worst (its section 6.3, near the end walls).
// Physics: the powder-steel contact becomes EEPA (Thakur et al. 2014; docs/physics.md) with the
// powder's plasticity ratio, exponents and tangential stiffness ratio and
//   f0_wall = pull_off_ratio f0,   Delta_gamma_wall = surface_energy_ratio Delta_gamma,
// f0 [N] and Delta_gamma [J/m^2] of the powder-powder contact (so the effect carries across
// presets through the same particle-size rescaling). Touches the FT4 blade (steel) and every
// steel surface of the mixer; the FT4's glass vessel keeps Hertz-Mindlin.
#include "effect_list.hpp"

namespace demcal::experiments::effects {

EffectDefinition wall_adhesion() {
  EffectDefinition d;
  d.name = "wall_adhesion";
  d.represents = "adhesive (EEPA) contact between the powder and steel: the FT4 blade, the "
                 "mixer's vessel, shaft and paddles";
  d.params = {{"surface_energy_ratio", "1", 1.0, 0.0, 3.0,
               "powder-steel surface energy as a multiple of the powder-powder one"},
              {"pull_off_ratio", "1", 1.0, 0.0, 3.0,
               "powder-steel pull-off force f0 as a multiple of the powder-powder one"}};
  // Adhesion to the blade drags powder along it as a higher blade friction would: a calibration
  // without the effect has raised psi to match.
  d.interacts_with = {"psi"};
  d.ft4 = [](const EffectValues& v, Ft4Options& o, Ft4Parameters&) {
    o.steel_adhesion = {v.at("surface_energy_ratio"), v.at("pull_off_ratio")};
  };
  d.mixer = [](const EffectValues& v, MixerOptions& o, Ft4Parameters&, Ft4Parameters&) {
    o.steel_adhesion = {v.at("surface_energy_ratio"), v.at("pull_off_ratio")};
  };
  return d;
}

} // namespace demcal::experiments::effects
