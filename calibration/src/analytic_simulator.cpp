#include "demcal/calibration/analytic_simulator.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <set>
#include <stdexcept>
#include <thread>

#include "demcal/db/hash.hpp"
#include "demcal/doe/random.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::calibration {

namespace {

using json = nlohmann::json;

constexpr const char* kWho = "analytic simulator: ";

/// A standard normal deviate that depends only on `key`: the first 64 bits of SHA-256(key) seed
/// a std::mt19937_64 (whose sequence the standard fixes), mapped by Box-Muller through
/// doe::uniform01 (demcal's own mapping) so that every platform draws the same number.
double normal_deviate(const std::string& key) {
  const std::string h = db::sha256_hex(key);
  std::mt19937_64 rng(std::stoull(h.substr(0, 16), nullptr, 16));
  const double u1 = doe::uniform01(rng), u2 = doe::uniform01(rng);
  // 1 - u1 lies in (0, 1], so the logarithm is finite.
  return std::sqrt(-2.0 * std::log(1.0 - u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

/// Every parameter name the configuration refers to, with where it is used (for messages).
std::map<std::string, std::string> referenced_names(const AnalyticConfig& c) {
  std::map<std::string, std::string> used;
  for (const AnalyticResponse& r : c.responses)
    for (const AnalyticTerm& t : r.terms)
      for (const std::string& n : t.of)
        used.emplace(n, "response \"" + r.name + "\"");
  for (const auto& [n, v] : c.offsets)
    used.emplace(n, "offsets");
  for (const auto& [n, v] : c.scales)
    used.emplace(n, "scales");
  for (const AnalyticFailure& f : c.failures)
    for (const auto& [n, range] : f.where)
      used.emplace(n, "a failure region");
  return used;
}

} // namespace

AnalyticSimulator::AnalyticSimulator(AnalyticConfig config) : config_(std::move(config)) {
  if (config_.fidelity.empty()) throw InputError(std::string(kWho) + "empty fidelity name");
  if (config_.material.empty()) throw InputError(std::string(kWho) + "empty material name");
  if (config_.responses.empty()) throw InputError(std::string(kWho) + "no response defined");
  std::set<std::string> names;
  for (const AnalyticResponse& r : config_.responses) {
    if (r.name.empty()) throw InputError(std::string(kWho) + "a response has an empty name");
    if (!names.insert(r.name).second)
      throw InputError(std::string(kWho) + "response \"" + r.name + "\" defined twice");
    if (!std::isfinite(r.constant) || !std::isfinite(r.noise_sd) || r.noise_sd < 0.0)
      throw InputError(std::string(kWho) + "response \"" + r.name +
                       "\": constant must be finite and noise_sd finite and >= 0");
    for (const AnalyticTerm& t : r.terms) {
      if (t.of.empty())
        throw InputError(std::string(kWho) + "response \"" + r.name + "\" has an empty term");
      if (!std::isfinite(t.coefficient))
        throw InputError(std::string(kWho) + "response \"" + r.name +
                         "\" has a non-finite coefficient");
    }
  }
  for (const auto& [n, v] : config_.offsets)
    if (!std::isfinite(v))
      throw InputError(std::string(kWho) + "offset of \"" + n + "\" not finite");
  for (const auto& [n, v] : config_.scales)
    if (!std::isfinite(v) || v == 0.0)
      throw InputError(std::string(kWho) + "scale of \"" + n + "\" must be finite and non-zero");
  for (const AnalyticFailure& f : config_.failures) {
    if (f.where.empty() || f.reason.empty())
      throw InputError(std::string(kWho) + "a failure region needs parameters and a reason");
    for (const auto& [n, range] : f.where)
      if (!(range.first <= range.second) || !std::isfinite(range.first) ||
          !std::isfinite(range.second))
        throw InputError(std::string(kWho) + "failure interval of \"" + n +
                         "\" must be finite with lo <= hi");
  }
  std::set<std::string> curve_names;
  for (const AnalyticCurve& c : config_.curves) {
    if (c.name.empty() || !curve_names.insert(c.name).second || names.count(c.name) != 0)
      throw InputError(std::string(kWho) +
                       "curve names must be non-empty, unique and differ "
                       "from the scalar responses (\"" +
                       c.name + "\")");
    if (names.count(c.response) == 0)
      throw InputError(std::string(kWho) + "curve \"" + c.name + "\" scales unknown response \"" +
                       c.response + "\"");
    if (c.points < 2)
      throw InputError(std::string(kWho) + "curve \"" + c.name + "\" needs >= 2 points");
  }
  if (!std::isfinite(config_.sleep_s) || config_.sleep_s < 0.0)
    throw InputError(std::string(kWho) + "sleep_s must be finite and >= 0");
}

std::unique_ptr<Simulator> AnalyticSimulator::from_json(const JsonNode& node) {
  node.allow_keys({"kind", "fidelity", "material", "offsets", "scales", "responses", "fail",
                   "curves", "sleep_s", "trace_file"});
  AnalyticConfig c;
  auto non_empty = [&](const char* key, const std::string& fallback) {
    const std::string v = node.string(key, fallback);
    if (v.empty()) node.child(key).fail("must not be empty");
    return v;
  };
  c.fidelity = non_empty("fidelity", c.fidelity);
  c.material = non_empty("material", c.material);
  auto name_map = [&](const char* key, Range range, bool nonzero) {
    std::map<std::string, double> out;
    if (!node.has(key)) return out;
    const JsonNode m = node.child(key);
    m.require_object();
    for (const auto& item : m.raw().items()) {
      const double v = m.number(item.key(), range);
      if (nonzero && v == 0.0) m.child(item.key()).fail("must not be 0");
      out[item.key()] = v;
    }
    return out;
  };
  c.offsets = name_map("offsets", Range::any(), false);
  c.scales = name_map("scales", Range::any(), true);

  const JsonNode responses = node.child("responses");
  responses.require_object();
  if (responses.raw().empty()) responses.fail("expected at least one response");
  for (const auto& item : responses.raw().items()) {
    const JsonNode r = responses.child(item.key());
    r.allow_keys({"constant", "terms", "noise_sd"});
    AnalyticResponse out;
    out.name = item.key();
    if (out.name.empty()) r.fail("a response needs a non-empty name");
    out.constant = r.number("constant", Range::any(), 0.0);
    out.noise_sd = r.number("noise_sd", Range::non_negative(), 0.0);
    if (r.has("terms"))
      for (const JsonNode& t : r.array("terms")) {
        t.allow_keys({"of", "coefficient"});
        AnalyticTerm term;
        for (const JsonNode& n : t.array("of", 1)) {
          if (!n.raw().is_string() || n.raw().get<std::string>().empty())
            n.fail("expected a parameter name");
          term.of.push_back(n.raw().get<std::string>());
        }
        term.coefficient = t.number("coefficient", Range::any());
        out.terms.push_back(std::move(term));
      }
    c.responses.push_back(std::move(out));
  }

  if (node.has("fail"))
    for (const JsonNode& f : node.array("fail")) {
      f.allow_keys({"where", "reason"});
      AnalyticFailure out;
      const JsonNode where = f.child("where");
      where.require_object();
      if (where.raw().empty()) where.fail("expected at least one parameter interval");
      for (const auto& item : where.raw().items()) {
        const JsonNode iv = where.child(item.key());
        if (iv.size() != 2) iv.fail("expected an interval [lo, hi]");
        const double lo = iv.at(0).as_number(Range::any());
        const double hi = iv.at(1).as_number(Range{lo, std::numeric_limits<double>::infinity()});
        out.where[item.key()] = {lo, hi};
      }
      out.reason = f.string("reason");
      if (out.reason.empty()) f.child("reason").fail("must not be empty");
      c.failures.push_back(std::move(out));
    }

  if (node.has("curves"))
    for (const JsonNode& cv : node.array("curves")) {
      cv.allow_keys({"name", "response", "points"});
      AnalyticCurve out;
      out.name = cv.string("name");
      out.response = cv.string("response");
      bool known = false;
      for (const AnalyticResponse& r : c.responses)
        known = known || r.name == out.response;
      if (!known) cv.child("response").fail("\"" + out.response + "\" is not a response above");
      out.points = static_cast<int>(cv.integer("points", 2, 10000, 11));
      c.curves.push_back(std::move(out));
    }
  c.sleep_s = node.number("sleep_s", Range::closed(0.0, 3600.0), 0.0);
  c.trace_file = node.string("trace_file", "");
  try {
    return std::make_unique<AnalyticSimulator>(std::move(c));
  } catch (const InputError& e) {
    node.fail(e.what()); // what the path checks above cannot see (duplicate curve names, ...)
  }
}

nlohmann::json AnalyticSimulator::configuration() const {
  // Everything that changes a result, nothing that does not: sleep_s and trace_file are left
  // out so that a slow test run and a fast one share their stored runs.
  json responses = json::object();
  for (const AnalyticResponse& r : config_.responses) {
    json terms = json::array();
    for (const AnalyticTerm& t : r.terms)
      terms.push_back({{"of", t.of}, {"coefficient", t.coefficient}});
    responses[r.name] = {{"constant", r.constant}, {"terms", terms}, {"noise_sd", r.noise_sd}};
  }
  json fail = json::array();
  for (const AnalyticFailure& f : config_.failures) {
    json where = json::object();
    for (const auto& [n, range] : f.where)
      where[n] = {range.first, range.second};
    fail.push_back({{"where", where}, {"reason", f.reason}});
  }
  json curves = json::array();
  for (const AnalyticCurve& c : config_.curves)
    curves.push_back({{"name", c.name}, {"response", c.response}, {"points", c.points}});
  return {{"kind", kind()},
          {"fidelity", config_.fidelity},
          {"material", config_.material},
          {"offsets", config_.offsets},
          {"scales", config_.scales},
          {"responses", responses},
          {"fail", fail},
          {"curves", curves}};
}

std::vector<std::string> AnalyticSimulator::responses() const {
  std::vector<std::string> out;
  for (const AnalyticResponse& r : config_.responses)
    out.push_back(r.name);
  return out;
}

void AnalyticSimulator::validate(const Parameters& parameters) const {
  for (const auto& [name, where] : referenced_names(config_)) {
    const auto it = parameters.find(name);
    if (it == parameters.end()) {
      std::string list;
      for (const auto& [n, v] : parameters)
        list += (list.empty() ? "" : ", ") + n;
      throw InputError(std::string(kWho) + "parameter \"" + name + "\" used by " + where +
                       " is not among the campaign's parameters (" + list + ")");
    }
    if (!std::isfinite(it->second))
      throw InputError(std::string(kWho) + "parameter \"" + name + "\" is not finite");
  }
}

double AnalyticSimulator::scaled(const std::string& name, const Parameters& parameters) const {
  const auto it = parameters.find(name);
  if (it == parameters.end())
    throw InputError(std::string(kWho) + "missing parameter \"" + name + "\"");
  const auto o = config_.offsets.find(name);
  const auto s = config_.scales.find(name);
  return (it->second - (o == config_.offsets.end() ? 0.0 : o->second)) /
         (s == config_.scales.end() ? 1.0 : s->second);
}

double AnalyticSimulator::exact(const std::string& response, const Parameters& parameters) const {
  for (const AnalyticResponse& r : config_.responses) {
    if (r.name != response) continue;
    double y = r.constant;
    for (const AnalyticTerm& t : r.terms) {
      double m = t.coefficient;
      for (const std::string& n : t.of)
        m *= scaled(n, parameters);
      y += m;
    }
    return y;
  }
  throw InputError(std::string(kWho) + "unknown response \"" + response + "\"");
}

SimulationResult AnalyticSimulator::run(const Parameters& parameters, std::int64_t seed) const {
  const auto start = std::chrono::steady_clock::now();
  validate(parameters);
  const json identity = {{"parameters", parameters}, {"seed", seed}};
  if (!config_.trace_file.empty()) {
    // Written when the run starts, so that a run killed mid-way is counted too. One write() of
    // one short line on an O_APPEND descriptor: lines of concurrent workers never interleave.
    const std::string line = db::canonical_hash(identity).substr(0, 16) + "\n";
    const int fd = ::open(config_.trace_file.c_str(), O_WRONLY | O_APPEND | O_CREAT, 0644);
    if (fd < 0)
      throw std::runtime_error(std::string(kWho) + "cannot append to trace file " +
                               config_.trace_file);
    const auto written = ::write(fd, line.data(), line.size());
    ::close(fd);
    if (written != static_cast<ssize_t>(line.size()))
      throw std::runtime_error(std::string(kWho) + "cannot write trace file " + config_.trace_file);
  }
  if (config_.sleep_s > 0.0)
    std::this_thread::sleep_for(std::chrono::duration<double>(config_.sleep_s));
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };

  for (const AnalyticFailure& f : config_.failures) {
    bool inside = true;
    for (const auto& [n, range] : f.where) {
      const double v = parameters.at(n);
      inside = inside && v >= range.first && v <= range.second;
    }
    if (inside) return SimulationResult::failure(f.reason, elapsed());
  }

  SimulationResult out;
  for (const AnalyticResponse& r : config_.responses) {
    double y = exact(r.name, parameters);
    if (r.noise_sd > 0.0)
      y += r.noise_sd * normal_deviate(db::canonical_json(
                            {{"parameters", parameters}, {"response", r.name}, {"seed", seed}}));
    if (!std::isfinite(y))
      return SimulationResult::failure(
          "response \"" + r.name + "\" is not finite (" + fmt_g(y, 6) + ")", elapsed());
    out.scalars[r.name] = y;
  }
  for (const AnalyticCurve& c : config_.curves) {
    Curve curve;
    const double y = out.scalars.at(c.response);
    for (int k = 0; k < c.points; ++k) {
      const double x = static_cast<double>(k) / static_cast<double>(c.points - 1);
      curve.emplace_back(x, x * y);
    }
    out.curves[c.name] = std::move(curve);
  }
  out.wall_time_s = elapsed();
  return out;
}

} // namespace demcal::calibration
