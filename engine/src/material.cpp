#include "demcal/engine/material.hpp"

#include <limits>

namespace demcal::engine {

double effective_youngs(const Material& a, const Material& b) {
  const double c = a.normal_compliance() + b.normal_compliance();
  return c > 0.0 ? 1.0 / c : std::numeric_limits<double>::infinity();
}

double effective_shear(const Material& a, const Material& b) {
  const double c = a.shear_compliance() + b.shear_compliance();
  return c > 0.0 ? 1.0 / c : std::numeric_limits<double>::infinity();
}

} // namespace demcal::engine
