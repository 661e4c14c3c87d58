#pragma once
// The demcal executable as a child process (tests/demcal_process.hpp), with the calibration
// suites' helpers.
#include "demcal_process.hpp"
#include "support.hpp"
