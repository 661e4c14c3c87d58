#pragma once
// Umbrella header of demcal::calibration (docs/calibration.md).
#include "demcal/calibration/analytic_simulator.hpp" // IWYU pragma: export
#include "demcal/calibration/campaign.hpp"           // IWYU pragma: export
#include "demcal/calibration/compare.hpp"            // IWYU pragma: export
#include "demcal/calibration/config.hpp"             // IWYU pragma: export
#include "demcal/calibration/executor.hpp"           // IWYU pragma: export
#include "demcal/calibration/parallelism.hpp"        // IWYU pragma: export
#include "demcal/calibration/report.hpp"             // IWYU pragma: export
#include "demcal/calibration/simulator.hpp"          // IWYU pragma: export
