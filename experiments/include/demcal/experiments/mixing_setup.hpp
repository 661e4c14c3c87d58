#pragma once
// The paddle-mixer run of a described mixing experiment (dataset.hpp): the options and the two
// powders that `demcal synth` (synth.hpp) and the "mixer" simulator kind (mixer_simulator.hpp)
// both simulate, so that a truth's data and a calibration's runs come from one reading of the
// description (masses, sides, shaft speed, sampling points and depth).
#include <map>
#include <string>
#include <vector>

#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/ft4_parameters.hpp"
#include "demcal/experiments/mixer.hpp"

namespace demcal::experiments {

/// Options and powders of one mixer run. Seed, threads and effects are left at their defaults
/// for the caller to set.
struct MixingRun {
  MixerOptions options;
  MixerPowder a; // the powder the lateral fill puts at low x (mixer.hpp: A in x < 0)
  MixerPowder b;
};

/// The run of experiment `x` at mixer preset `preset`:
///  - powder A is the one whose side is low_x (or whose partner's is high_x), else the first;
///    each powder's name is its material, its mass the description's, its colour the material
///    file's (material_colour), its parameter set sets.at(material) as given (run_mixer rescales
///    it to the preset);
///  - rpm the description's shaft speed; the stops the positive times of `stops` (the t = 0
///    sample is always taken, so a 0 there needs no stop);
///  - sampling points x = x_mm / 1000 - L / 2 (the description's frame has x from the end wall,
///    the mixer's from the vessel's middle), sampling y from the first point, the scoop depth the
///    description's sampling depth when it gives one.
/// InputError when a powder has no parameter set in `sets` or its material file no colour.
MixingRun mixing_run(const MixingExperiment& x, const std::map<std::string, Ft4Parameters>& sets,
                     const std::string& preset, const std::vector<double>& stops);

} // namespace demcal::experiments
