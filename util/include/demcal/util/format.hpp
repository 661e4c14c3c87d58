#pragma once
// Number formatting helpers (GCC 12 has no std::format).
#include <string>

namespace demcal {

/// printf-style %.{digits}g; used for CSV output where 9+ significant digits are a contract.
std::string fmt_g(double v, int digits = 10);
/// printf-style %.{decimals}f.
std::string fmt_f(double v, int decimals);
/// demcal's version string, e.g. "0.1.0".
const char* version();
/// The git revision the binary was built from ("unknown" outside a checkout).
const char* git_revision();

} // namespace demcal
