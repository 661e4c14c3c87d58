#include "clock.hpp"

#include <chrono>
#include <cstdio>
#include <ctime>

namespace demcal::db::detail {

std::string utc_now() {
  using namespace std::chrono;
  const auto now = system_clock::now();
  const auto secs = floor<seconds>(now);
  const auto ms = duration_cast<milliseconds>(now - secs).count();
  const std::time_t t = system_clock::to_time_t(secs);
  std::tm tm{};
  gmtime_r(&t, &tm); // the reentrant form: a Store may be used from several threads at once
  char buf[96];      // room for any int fields, as -Wformat-truncation demands
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buf;
}

} // namespace demcal::db::detail
