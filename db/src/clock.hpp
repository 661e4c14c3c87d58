#pragma once
#include <string>

namespace demcal::db::detail {

/// The current time as ISO-8601 UTC with milliseconds, e.g. "2024-05-01T12:00:00.123Z": sortable
/// as text, and read as-is by SQLite's date functions (julianday, strftime).
std::string utc_now();

} // namespace demcal::db::detail
