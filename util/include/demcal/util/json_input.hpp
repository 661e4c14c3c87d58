#pragma once
// Validated reading of user JSON. Every accessor knows the file and the JSON path (RFC 6901 style,
// e.g. "/materials/0/poisson_ratio") of the node it reads, so that a rejection message names the
// file, the path and the allowed range. Objects are checked for unknown keys: a misspelt key is an
// error, never silently ignored.
#include <array>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "demcal/util/error.hpp"

namespace demcal {

/// Allowed interval for a number; open or closed at each end.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  static Range positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false}; }
  static Range non_negative() {
    return {0.0, std::numeric_limits<double>::infinity(), false, false};
  }
  static Range closed(double a, double b) { return {a, b, false, false}; }
  static Range any() { return {}; }
  bool contains(double v) const;
  std::string describe() const;
};

/// Reads a file as ordered JSON (keeps the key order of hand-written files when a part is
/// replaced); InputError naming the file when it cannot be opened or is not JSON.
nlohmann::ordered_json load_ordered_json(const std::string& file);

class JsonNode {
public:
  JsonNode(const nlohmann::json& j, std::string file, std::string path = "")
      : j_(&j), file_(std::move(file)), path_(std::move(path)) {}

  /// Parses a file; a missing file or a syntax error is an InputError naming the file.
  static nlohmann::json load_file(const std::string& file);

  const nlohmann::json& raw() const { return *j_; }
  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }
  std::string where() const { return file_ + ": " + (path_.empty() ? "/" : path_); }
  [[noreturn]] void fail(const std::string& what) const;

  bool has(const std::string& key) const;
  /// Rejects keys outside the list (call once per object).
  void allow_keys(std::initializer_list<const char*> keys) const;
  void require_object() const;

  JsonNode child(const std::string& key) const; // must exist
  JsonNode at(std::size_t i) const;             // array element
  std::size_t size() const;                     // array length (requires an array)
  std::vector<JsonNode> array(const std::string& key, std::size_t min_len = 0) const;

  double number(const std::string& key, Range r) const;
  double number(const std::string& key, Range r, double fallback) const;
  double as_number(Range r) const;
  long long integer(const std::string& key, long long lo, long long hi) const;
  long long integer(const std::string& key, long long lo, long long hi, long long fallback) const;
  bool boolean(const std::string& key, bool fallback) const;
  std::string string(const std::string& key) const;
  std::string string(const std::string& key, const std::string& fallback) const;
  std::string choice(const std::string& key, std::initializer_list<const char*> allowed,
                     const std::string& fallback) const;
  std::array<double, 3> vec3(const std::string& key) const;
  std::array<double, 3> vec3(const std::string& key, std::array<double, 3> fallback) const;

private:
  const nlohmann::json* j_;
  std::string file_;
  std::string path_;
};

} // namespace demcal
