#pragma once
// Small helpers shared by the commands that report progress on stderr.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace demcal::cli {

/// m:ss, or h:mm:ss from an hour on.
inline std::string clock_text(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%ld:%02ld", s / 60, s % 60);
  return buf;
}

} // namespace demcal::cli
