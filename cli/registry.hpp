#pragma once
// The simulator kinds this executable knows: calibration's built-in ones and, when the
// experiments library is built, the DEM lab tests (docs/calibration.md, "How to add a simulator").
#include "demcal/calibration/simulator.hpp"
#ifdef DEMCAL_HAVE_EXPERIMENTS
#include "demcal/experiments/ft4_simulator.hpp"
#endif

namespace demcal::cli {

inline calibration::SimulatorRegistry simulator_registry() {
#ifdef DEMCAL_HAVE_EXPERIMENTS
  return calibration::SimulatorRegistry(
      {calibration::builtin_simulator_kinds(), experiments::simulator_kinds()});
#else
  return calibration::SimulatorRegistry();
#endif
}

} // namespace demcal::cli
