#include "demcal/experiments/mixing_setup.hpp"

#include <utility>

#include "demcal/experiments/materials.hpp"
#include "demcal/util/error.hpp"

namespace demcal::experiments {

MixingRun mixing_run(const MixingExperiment& x, const std::map<std::string, Ft4Parameters>& sets,
                     const std::string& preset, const std::vector<double>& stops) {
  if (x.powders.size() != 2)
    throw InvariantError("mixing experiment " + x.name + " does not have two powders");
  // Powder A is the one the lateral fill puts at low x (mixer.hpp).
  std::size_t ia = 0;
  if (x.powders[1].side == "low_x" || (x.powders[0].side == "high_x")) ia = 1;
  const MixingPowder& da = x.powders[ia];
  const MixingPowder& db = x.powders[1 - ia];
  MixingRun run;
  for (auto [dp, mp] : {std::pair{&da, &run.a}, std::pair{&db, &run.b}}) {
    const auto set = sets.find(dp->material);
    if (set == sets.end())
      throw InputError("no parameter set for the powder " + dp->material +
                       " of the mixing experiment " + x.name);
    const MaterialFile mf = load_material(dp->material);
    mp->name = dp->material;
    mp->parameters = set->second;
    mp->mass = dp->mass_g * 1e-3;
    const auto colour = material_colour(mf);
    if (!colour)
      throw InputError("material " + dp->material +
                       " has no facts.colour_cielab (the colorimeter model needs it)");
    mp->colour = colour->first;
    mp->colour_source = colour->second;
  }
  MixerOptions& o = run.options;
  o.preset = preset;
  o.rpm = x.shaft_speed_rpm.value;
  for (double t : stops)
    if (t > 0.0) o.stops.push_back(t);
  // The description's frame runs from the end wall at x = 0; the mixer's from the middle.
  const double half = 0.5 * o.geometry.vessel_length;
  for (const SamplingPoint& sp : x.sampling_points)
    o.sampling_points.push_back(sp.position_mm[0] * 1e-3 - half);
  if (!x.sampling_points.empty()) o.sampling_y = x.sampling_points.front().position_mm[1] * 1e-3;
  if (x.sampling_depth_mm) o.scoop.depth = x.sampling_depth_mm->value * 1e-3;
  return run;
}

} // namespace demcal::experiments
