#include "demcal/util/json_input.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "demcal/util/format.hpp"

namespace demcal {

bool Range::contains(double v) const {
  if (!std::isfinite(v)) return false;
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (hi_open ? !(v < hi) : !(v <= hi)) return false;
  return true;
}

std::string Range::describe() const {
  const bool lo_inf = std::isinf(lo), hi_inf = std::isinf(hi);
  if (lo_inf && hi_inf) return "any finite number";
  if (hi_inf) return std::string(lo_open ? "> " : ">= ") + fmt_g(lo, 6);
  if (lo_inf) return std::string(hi_open ? "< " : "<= ") + fmt_g(hi, 6);
  return std::string(lo_open ? "(" : "[") + fmt_g(lo, 6) + ", " + fmt_g(hi, 6) +
         (hi_open ? ")" : "]");
}

namespace {

/// `file` parsed as Json (nlohmann::json or ordered_json); InputError naming the file when it
/// cannot be opened or is not JSON.
template <class Json> Json parse_file(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file + ": cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return Json::parse(ss.str());
  } catch (const nlohmann::json::exception& e) {
    // parse_error, and out_of_range (406) for a number no double holds, e.g. 1E49117: still a
    // defect of the user's file, not of demcal.
    throw InputError(file + ": invalid JSON: " + e.what());
  }
}

} // namespace

nlohmann::json JsonNode::load_file(const std::string& file) {
  return parse_file<nlohmann::json>(file);
}

nlohmann::ordered_json load_ordered_json(const std::string& file) {
  return parse_file<nlohmann::ordered_json>(file);
}

void JsonNode::fail(const std::string& what) const {
  throw InputError(where() + ": " + what);
}

static const char* type_name(const nlohmann::json& j) {
  return j.type_name();
}

void JsonNode::require_object() const {
  if (!j_->is_object()) fail(std::string("expected an object, got ") + type_name(*j_));
}

bool JsonNode::has(const std::string& key) const {
  return j_->is_object() && j_->contains(key);
}

void JsonNode::allow_keys(std::initializer_list<const char*> keys) const {
  require_object();
  for (auto it = j_->begin(); it != j_->end(); ++it) {
    bool ok = false;
    for (const char* k : keys)
      ok = ok || it.key() == k;
    if (!ok) {
      std::string list;
      for (const char* k : keys)
        list += (list.empty() ? "" : ", ") + std::string(k);
      JsonNode(*j_, file_, path_ + "/" + it.key())
          .fail("unknown key \"" + it.key() + "\" (allowed: " + list + ")");
    }
  }
}

JsonNode JsonNode::child(const std::string& key) const {
  require_object();
  if (!j_->contains(key)) fail("missing required key \"" + key + "\"");
  return JsonNode((*j_)[key], file_, path_ + "/" + key);
}

JsonNode JsonNode::at(std::size_t i) const {
  if (!j_->is_array()) fail(std::string("expected an array, got ") + type_name(*j_));
  if (i >= j_->size()) fail("index " + std::to_string(i) + " out of range");
  return JsonNode((*j_)[i], file_, path_ + "/" + std::to_string(i));
}

std::size_t JsonNode::size() const {
  if (!j_->is_array()) fail(std::string("expected an array, got ") + type_name(*j_));
  return j_->size();
}

std::vector<JsonNode> JsonNode::array(const std::string& key, std::size_t min_len) const {
  JsonNode a = child(key);
  const std::size_t n = a.size();
  if (n < min_len)
    a.fail("expected at least " + std::to_string(min_len) + " entries, got " + std::to_string(n));
  std::vector<JsonNode> out;
  for (std::size_t i = 0; i < n; ++i)
    out.push_back(a.at(i));
  return out;
}

double JsonNode::as_number(Range r) const {
  if (!j_->is_number()) fail(std::string("expected a number, got ") + type_name(*j_));
  const double v = j_->get<double>();
  if (!r.contains(v)) fail("value " + fmt_g(v, 8) + " out of range; allowed: " + r.describe());
  return v;
}

double JsonNode::number(const std::string& key, Range r) const {
  return child(key).as_number(r);
}

double JsonNode::number(const std::string& key, Range r, double fallback) const {
  return has(key) ? child(key).as_number(r) : fallback;
}

long long JsonNode::integer(const std::string& key, long long lo, long long hi) const {
  JsonNode c = child(key);
  if (!c.raw().is_number_integer())
    c.fail(std::string("expected an integer, got ") + type_name(c.raw()));
  const long long v = c.raw().get<long long>();
  if (v < lo || v > hi)
    c.fail("value " + std::to_string(v) + " out of range; allowed: [" + std::to_string(lo) + ", " +
           std::to_string(hi) + "]");
  return v;
}

long long JsonNode::integer(const std::string& key, long long lo, long long hi,
                            long long fallback) const {
  return has(key) ? integer(key, lo, hi) : fallback;
}

bool JsonNode::boolean(const std::string& key, bool fallback) const {
  if (!has(key)) return fallback;
  JsonNode c = child(key);
  if (!c.raw().is_boolean())
    c.fail(std::string("expected true or false, got ") + type_name(c.raw()));
  return c.raw().get<bool>();
}

std::string JsonNode::string(const std::string& key) const {
  JsonNode c = child(key);
  if (!c.raw().is_string()) c.fail(std::string("expected a string, got ") + type_name(c.raw()));
  return c.raw().get<std::string>();
}

std::string JsonNode::string(const std::string& key, const std::string& fallback) const {
  return has(key) ? string(key) : fallback;
}

std::string JsonNode::choice(const std::string& key, std::initializer_list<const char*> allowed,
                             const std::string& fallback) const {
  if (!has(key)) return fallback;
  const std::string v = string(key);
  std::string list;
  for (const char* a : allowed) {
    if (v == a) return v;
    list += (list.empty() ? "" : ", ") + std::string(a);
  }
  child(key).fail("\"" + v + "\" is not one of: " + list);
}

std::array<double, 3> JsonNode::vec3(const std::string& key) const {
  JsonNode c = child(key);
  if (!c.raw().is_array() || c.raw().size() != 3)
    c.fail("expected an array of 3 numbers [x, y, z]");
  std::array<double, 3> v{};
  for (std::size_t i = 0; i < 3; ++i)
    v[i] = c.at(i).as_number(Range::any());
  return v;
}

std::array<double, 3> JsonNode::vec3(const std::string& key, std::array<double, 3> fallback) const {
  return has(key) ? vec3(key) : fallback;
}

} // namespace demcal
