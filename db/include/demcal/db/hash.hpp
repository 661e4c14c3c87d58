#pragma once
// Stable identities for stored configurations. A run is identified by the SHA-256 of the canonical
// JSON of its fully resolved configuration: two runs with the same hash are the same computation,
// and the store serves the second from the first. The canonical form is therefore a contract: any
// change to it silently disables reuse of every stored run, and tests pin it byte for byte.
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace demcal::db {

/// Lower-case hex SHA-256 (FIPS 180-4) of the bytes of `data` (64 characters).
std::string sha256_hex(std::string_view data);

/// Canonical JSON text of `j`: no whitespace, object keys in byte order, strings escaped as by
/// nlohmann::json::dump (UTF-8 kept), and numbers written by value rather than by type, so that
/// 1, 1.0 and 1.0e0 give the same text:
///  - a number with an integral value of magnitude <= 2^53 is written as a decimal integer
///    (-0.0 becomes 0);
///  - other floating-point numbers use the shortest %.{p}g that reads back to the same double;
///  - integers beyond 2^53 are written exactly as stored.
/// Throws InputError naming the JSON path of a NaN or infinite number (JSON cannot express them).
std::string canonical_json(const nlohmann::json& j);

/// Hex SHA-256 of canonical_json(j).
std::string canonical_hash(const nlohmann::json& j);

/// The shortest "%.{p}g" text (p = 1..17) that parses back to exactly `v`; "nan", "inf" or "-inf"
/// for non-finite values. Used wherever a stored double is printed, so that printing is lossless
/// without the noise of 17 digits (0.1 prints as "0.1").
std::string shortest_number(double v);

} // namespace demcal::db
