#pragma once
// Umbrella header of demcal::optimizer (docs/optimizer.md).
#include "demcal/optimizer/problem.hpp"        // IWYU pragma: export
#include "demcal/optimizer/response_model.hpp" // IWYU pragma: export
#include "demcal/optimizer/solver.hpp"         // IWYU pragma: export
