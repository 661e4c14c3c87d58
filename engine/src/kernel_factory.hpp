#pragma once
#include <memory>
#include <vector>

#include "state.hpp"

namespace demcal::engine {

struct KernelInputs {
  const std::vector<Material>& materials;
  const std::vector<Interaction>& interactions;
  std::vector<bool> pp_used;   // materials x materials: pair occurs between particles
  std::vector<bool> wall_used; // particle material x wall material
  bool energy_budget = false;  // book dissipation and wall work per contact (SimulationSetup)
};

/// Instantiates the contact loop for the laws the interactions name, each material pair with its
/// own (InputError if unknown or missing).
std::unique_ptr<ForceKernel> make_force_kernel(const KernelInputs& in);

} // namespace demcal::engine
