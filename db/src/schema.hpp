#pragma once
// The versioned schema of the run store and the checks that decide whether a file may be opened.
#include "sqlite.hpp"

namespace demcal::db::detail {

/// PRAGMA application_id of every demcal store ("DEMC"), so that a foreign SQLite file with a
/// user_version of its own is never mistaken for a demcal store.
inline constexpr int kApplicationId = 0x44454D43;

/// The version the last migration brings a store to.
int latest_version();

/// Prepares a freshly opened connection: refuses files that are not demcal stores or are newer
/// than this build, then, read-write, switches to WAL and applies the pending migrations in one
/// transaction; read-only, requires the latest version. Returns the schema version.
int prepare(Connection& c);

} // namespace demcal::db::detail
