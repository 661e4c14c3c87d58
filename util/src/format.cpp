#include "demcal/util/format.hpp"

#include <cstdio>

namespace demcal {

std::string fmt_g(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string fmt_f(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

const char* version() {
  return DEMCAL_VERSION;
}
const char* git_revision() {
  return DEMCAL_GIT_REVISION;
}

} // namespace demcal
