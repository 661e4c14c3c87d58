#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "demcal/db/hash.hpp"
#include "demcal/util/error.hpp"

namespace demcal::db {

namespace {

// 2^53: every integer of at most this magnitude is exactly representable as a double, so writing
// such a double as an integer loses nothing and makes 3 and 3.0 the same configuration.
constexpr double kExactIntegerLimit = 9007199254740992.0;

std::string escape_pointer_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

void write_number(double v, const std::string& path, std::string& out) {
  if (!std::isfinite(v))
    throw InputError("configuration value at " + (path.empty() ? std::string("/") : path) + " is " +
                     shortest_number(v) + "; only finite numbers can be stored");
  if (std::fabs(v) <= kExactIntegerLimit && v == std::trunc(v)) {
    out += std::to_string(static_cast<std::int64_t>(v));
    return;
  }
  out += shortest_number(v);
}

void write(const nlohmann::json& j, const std::string& path, std::string& out) {
  using T = nlohmann::json::value_t;
  switch (j.type()) {
  case T::null:
    out += "null";
    return;
  case T::boolean:
    out += j.get<bool>() ? "true" : "false";
    return;
  case T::number_integer: {
    const auto v = j.get<std::int64_t>();
    // Same text as an integral double of equal value (write_number), so 3 and 3.0 agree.
    out += std::to_string(v);
    return;
  }
  case T::number_unsigned:
    out += std::to_string(j.get<std::uint64_t>());
    return;
  case T::number_float:
    write_number(j.get<double>(), path, out);
    return;
  case T::string:
    // A lone string dumps with the escaping rules of nlohmann::json, which are fixed by RFC 8259
    // plus nlohmann's choice of lower-case \u00XX for control characters.
    out += nlohmann::json(j.get_ref<const std::string&>()).dump();
    return;
  case T::array: {
    out += '[';
    std::size_t i = 0;
    for (const auto& e : j) {
      if (i > 0) out += ',';
      write(e, path + "/" + std::to_string(i), out);
      ++i;
    }
    out += ']';
    return;
  }
  case T::object: {
    // nlohmann::json stores objects in a std::map<std::string, json>, so iteration is already in
    // byte order of the keys: the canonical order.
    out += '{';
    bool first = true;
    for (const auto& [key, value] : j.items()) {
      if (!first) out += ',';
      first = false;
      out += nlohmann::json(key).dump();
      out += ':';
      write(value, path + "/" + escape_pointer_token(key), out);
    }
    out += '}';
    return;
  }
  case T::binary:
  case T::discarded:
    break;
  }
  throw InputError("configuration value at " + (path.empty() ? std::string("/") : path) +
                   " is not representable as JSON text");
}

} // namespace

std::string shortest_number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[40];
  int p = 1;
  for (; p < 17; ++p) { // 17 significant digits always round-trip an IEEE double
    std::snprintf(buf, sizeof buf, "%.*g", p, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  std::snprintf(buf, sizeof buf, "%.*g", p, v);
  // %g switches to an exponent once the decimal exponent reaches the precision, which would
  // print 100 as "1e+02". Up to 17 integer digits, widen the precision to print it in full.
  const char* e = std::strchr(buf, 'e');
  if (e) {
    const int exponent = std::atoi(e + 1);
    if (exponent >= p && exponent < 17) std::snprintf(buf, sizeof buf, "%.*g", exponent + 1, v);
  }
  return buf;
}

std::string canonical_json(const nlohmann::json& j) {
  std::string out;
  write(j, "", out);
  return out;
}

std::string canonical_hash(const nlohmann::json& j) {
  return sha256_hex(canonical_json(j));
}

} // namespace demcal::db
