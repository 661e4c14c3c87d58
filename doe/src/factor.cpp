#include "demcal/doe/factor.hpp"

#include <cmath>
#include <limits>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::doe {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Characters that would make a factor name ambiguous in a term name ("e*mu_pp", "e^2"), in a CSV
// header or in a JSON key path. Everything else (including UTF-8 letters such as "Δγ") is allowed.
std::optional<std::string> name_problem(const std::string& name) {
  if (name.empty()) return "a factor name must not be empty";
  for (char c : name) {
    const auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u == 0x7f) return "factor name \"" + name + "\" contains whitespace";
    if (c == '*' || c == '^' || c == ',' || c == '"' || c == '/')
      return "factor name \"" + name + "\" contains '" + std::string(1, c) +
             "' (not allowed: * ^ , \" / and whitespace)";
  }
  // "1" is the intercept's term name and "run" the first column of a design CSV.
  if (name == "1" || name == "run") return "factor name \"" + name + "\" is reserved";
  return std::nullopt;
}

double log10_checked(double v, const Factor& f) {
  if (!(v > 0.0))
    throw InputError("factor \"" + f.name + "\" is on a log scale: value " + fmt_g(v, 8) +
                     " is not positive");
  return std::log10(v);
}

} // namespace

const char* to_string(Scale s) {
  return s == Scale::log ? "log" : "linear";
}

double Factor::encode(double natural) const {
  // 2 (v - lo) / (hi - lo) - 1 is exactly -1 and +1 at the bounds, unlike (2 v - (hi + lo)) / (hi -
  // lo), so natural design points at the bounds code back to the design's levels.
  if (scale == Scale::log) {
    const double a = std::log10(low), b = std::log10(high);
    return 2.0 * (log10_checked(natural, *this) - a) / (b - a) - 1.0;
  }
  return 2.0 * (natural - low) / (high - low) - 1.0;
}

double Factor::decode(double coded) const {
  // ((1 - x) lo + (1 + x) hi) / 2 reproduces lo and hi exactly at x = -1, +1, which
  // lo + (x + 1) / 2 (hi - lo) does not; design levels at the bounds must print as the user's
  // bounds.
  if (scale == Scale::log) {
    if (coded == -1.0) return low;
    if (coded == 1.0) return high;
    const double a = std::log10(low), b = std::log10(high);
    return std::pow(10.0, 0.5 * ((1.0 - coded) * a + (1.0 + coded) * b));
  }
  return 0.5 * ((1.0 - coded) * low + (1.0 + coded) * high);
}

double DerivedQuantity::evaluate(double a, double b) const {
  switch (kind) {
  case DerivedKind::product:
    return a * b;
  }
  DEMCAL_ASSERT(false, "unhandled DerivedKind");
}

bool operator==(const Factor& a, const Factor& b) {
  return a.name == b.name && a.low == b.low && a.high == b.high && a.scale == b.scale;
}

bool operator==(const DerivedQuantity& a, const DerivedQuantity& b) {
  return a.name == b.name && a.kind == b.kind && a.operands == b.operands &&
         a.ratio_max == b.ratio_max;
}

bool operator==(const FactorSpace& a, const FactorSpace& b) {
  return a.factors_ == b.factors_ && a.derived_ == b.derived_;
}

FactorSpace::FactorSpace(std::vector<Factor> factors, std::vector<DerivedQuantity> derived)
    : factors_(std::move(factors)), derived_(std::move(derived)) {
  for (std::size_t i = 0; i < factors_.size(); ++i) {
    const Factor& f = factors_[i];
    if (auto p = name_problem(f.name)) throw InputError(*p);
    for (std::size_t j = 0; j < i; ++j)
      if (factors_[j].name == f.name) throw InputError("duplicate factor name \"" + f.name + "\"");
    if (!std::isfinite(f.low) || !std::isfinite(f.high) || !(f.low < f.high))
      throw InputError("factor \"" + f.name +
                       "\": bounds must be finite with low < high (got low " + fmt_g(f.low, 8) +
                       ", high " + fmt_g(f.high, 8) + ")");
    if (f.scale == Scale::log && !(f.low > 0.0))
      throw InputError("factor \"" + f.name + "\": a log-scale factor needs low > 0 (got " +
                       fmt_g(f.low, 8) + ")");
  }
  for (std::size_t i = 0; i < derived_.size(); ++i) {
    const DerivedQuantity& d = derived_[i];
    if (auto p = name_problem(d.name)) throw InputError("derived quantity: " + *p);
    if (find(d.name)) throw InputError("derived quantity \"" + d.name + "\" has a factor's name");
    for (std::size_t j = 0; j < i; ++j)
      if (derived_[j].name == d.name)
        throw InputError("duplicate derived quantity \"" + d.name + "\"");
    for (const auto& op : d.operands)
      if (!find(op))
        throw InputError("derived quantity \"" + d.name + "\": operand \"" + op +
                         "\" is not a factor");
    if (d.ratio_max) {
      if (!std::isfinite(*d.ratio_max) || !(*d.ratio_max > 0.0))
        throw InputError("derived quantity \"" + d.name + "\": ratio_max must be > 0");
      const Factor& r = factors_[*find(d.operands[0])];
      if (r.low < 0.0 || r.high > *d.ratio_max)
        throw InputError("derived quantity \"" + d.name + "\": factor \"" + r.name +
                         "\" is the ratio " + d.name + "/" + d.operands[1] +
                         " and must lie within [0, " + fmt_g(*d.ratio_max, 8) + "] (got [" +
                         fmt_g(r.low, 8) + ", " + fmt_g(r.high, 8) + "])");
    }
  }
}

FactorSpace FactorSpace::load(const std::string& file) {
  const nlohmann::json j = JsonNode::load_file(file);
  return from_json(j, file);
}

FactorSpace FactorSpace::from_json(const nlohmann::json& j, const std::string& file) {
  return from_json(JsonNode(j, file));
}

FactorSpace FactorSpace::from_json(const JsonNode& root) {
  root.allow_keys({"factors", "derived"});
  std::vector<Factor> factors;
  const auto list = root.array("factors", 1);
  for (std::size_t i = 0; i < list.size(); ++i) {
    const JsonNode& n = list[i];
    n.allow_keys({"name", "low", "high", "scale"});
    Factor f;
    f.name = n.string("name");
    if (auto p = name_problem(f.name)) n.child("name").fail(*p);
    for (std::size_t k = 0; k < factors.size(); ++k)
      if (factors[k].name == f.name)
        n.child("name").fail("duplicate factor name \"" + f.name + "\" (first at /factors/" +
                             std::to_string(k) + ")");
    f.scale = n.choice("scale", {"linear", "log"}, "linear") == "log" ? Scale::log : Scale::linear;
    // A log-scale factor codes log10 of its value, so its lower bound must be positive.
    f.low = n.number("low", f.scale == Scale::log ? Range::positive() : Range::any());
    f.high = n.number("high", Range{f.low, kInf, true, false});
    factors.push_back(f);
  }
  std::vector<DerivedQuantity> derived;
  if (root.has("derived")) {
    const auto dl = root.array("derived");
    for (std::size_t i = 0; i < dl.size(); ++i) {
      const JsonNode& n = dl[i];
      n.allow_keys({"name", "kind", "operands", "ratio_max"});
      DerivedQuantity d;
      d.name = n.string("name");
      if (auto p = name_problem(d.name)) n.child("name").fail(*p);
      for (const Factor& f : factors)
        if (f.name == d.name) n.child("name").fail("\"" + d.name + "\" is already a factor");
      for (const DerivedQuantity& e : derived)
        if (e.name == d.name) n.child("name").fail("duplicate derived quantity \"" + d.name + "\"");
      n.choice("kind", {"product"}, "product");
      d.kind = DerivedKind::product;
      const JsonNode ops = n.child("operands");
      if (!ops.raw().is_array() || ops.raw().size() != 2)
        ops.fail("expected an array of 2 factor names [ratio, base]");
      for (std::size_t k = 0; k < 2; ++k) {
        const JsonNode o = ops.at(k);
        if (!o.raw().is_string()) o.fail("expected a factor name");
        d.operands[k] = o.raw().get<std::string>();
        bool known = false;
        for (const Factor& f : factors)
          known = known || f.name == d.operands[k];
        if (!known) o.fail("\"" + d.operands[k] + "\" is not a factor of this file");
      }
      if (n.has("ratio_max")) {
        d.ratio_max = n.number("ratio_max", Range::positive());
        for (std::size_t k = 0; k < factors.size(); ++k) {
          const Factor& r = factors[k];
          if (r.name != d.operands[0]) continue;
          const std::string why = " (\"" + r.name + "\" is the ratio " + d.name + "/" +
                                  d.operands[1] + ", bounded by " + n.path() + "/ratio_max)";
          const JsonNode fn = root.child("factors").at(k);
          if (r.low < 0.0)
            fn.child("low").fail("value " + fmt_g(r.low, 8) + " out of range; allowed: >= 0" + why);
          if (r.high > *d.ratio_max)
            fn.child("high").fail("value " + fmt_g(r.high, 8) +
                                  " out of range; allowed: <= " + fmt_g(*d.ratio_max, 8) + why);
        }
      }
      derived.push_back(d);
    }
  }
  return FactorSpace(std::move(factors), std::move(derived));
}

nlohmann::json FactorSpace::to_json() const {
  nlohmann::json j;
  j["factors"] = nlohmann::json::array();
  for (const Factor& f : factors_)
    j["factors"].push_back(
        {{"name", f.name}, {"low", f.low}, {"high", f.high}, {"scale", to_string(f.scale)}});
  if (!derived_.empty()) {
    j["derived"] = nlohmann::json::array();
    for (const DerivedQuantity& d : derived_) {
      nlohmann::json e = {{"name", d.name}, {"kind", "product"}, {"operands", d.operands}};
      if (d.ratio_max) e["ratio_max"] = *d.ratio_max;
      j["derived"].push_back(e);
    }
  }
  return j;
}

std::vector<std::string> FactorSpace::names() const {
  std::vector<std::string> out;
  for (const Factor& f : factors_)
    out.push_back(f.name);
  return out;
}

std::optional<std::size_t> FactorSpace::find(const std::string& name) const {
  for (std::size_t i = 0; i < factors_.size(); ++i)
    if (factors_[i].name == name) return i;
  return std::nullopt;
}

std::size_t FactorSpace::index(const std::string& name) const {
  if (auto i = find(name)) return *i;
  std::string list;
  for (const Factor& f : factors_)
    list += (list.empty() ? "" : ", ") + f.name;
  throw InputError("unknown factor \"" + name + "\" (factors: " + list + ")");
}

Eigen::VectorXd FactorSpace::encode(const Eigen::VectorXd& natural) const {
  DEMCAL_ASSERT(static_cast<std::size_t>(natural.size()) == size(), "point size != factor count");
  Eigen::VectorXd x(natural.size());
  for (Eigen::Index i = 0; i < natural.size(); ++i)
    x(i) = factors_[static_cast<std::size_t>(i)].encode(natural(i));
  return x;
}

Eigen::VectorXd FactorSpace::decode(const Eigen::VectorXd& coded) const {
  DEMCAL_ASSERT(static_cast<std::size_t>(coded.size()) == size(), "point size != factor count");
  Eigen::VectorXd v(coded.size());
  for (Eigen::Index i = 0; i < coded.size(); ++i)
    v(i) = factors_[static_cast<std::size_t>(i)].decode(coded(i));
  return v;
}

Eigen::MatrixXd FactorSpace::encode_rows(const Eigen::MatrixXd& natural) const {
  DEMCAL_ASSERT(static_cast<std::size_t>(natural.cols()) == size(), "columns != factor count");
  Eigen::MatrixXd x(natural.rows(), natural.cols());
  for (Eigen::Index r = 0; r < natural.rows(); ++r)
    for (Eigen::Index c = 0; c < natural.cols(); ++c)
      x(r, c) = factors_[static_cast<std::size_t>(c)].encode(natural(r, c));
  return x;
}

Eigen::MatrixXd FactorSpace::decode_rows(const Eigen::MatrixXd& coded) const {
  DEMCAL_ASSERT(static_cast<std::size_t>(coded.cols()) == size(), "columns != factor count");
  Eigen::MatrixXd v(coded.rows(), coded.cols());
  for (Eigen::Index r = 0; r < coded.rows(); ++r)
    for (Eigen::Index c = 0; c < coded.cols(); ++c)
      v(r, c) = factors_[static_cast<std::size_t>(c)].decode(coded(r, c));
  return v;
}

std::vector<std::string> FactorSpace::physical_names() const {
  std::vector<std::string> out = names();
  for (const DerivedQuantity& d : derived_)
    out.push_back(d.name);
  return out;
}

std::vector<double> FactorSpace::physical(const Eigen::VectorXd& natural) const {
  DEMCAL_ASSERT(static_cast<std::size_t>(natural.size()) == size(), "point size != factor count");
  std::vector<double> out(natural.data(), natural.data() + natural.size());
  for (const DerivedQuantity& d : derived_)
    out.push_back(d.evaluate(natural(static_cast<Eigen::Index>(index(d.operands[0]))),
                             natural(static_cast<Eigen::Index>(index(d.operands[1])))));
  return out;
}

void FactorSpace::check_points(const Eigen::MatrixXd& natural, const std::string& what) const {
  DEMCAL_ASSERT(static_cast<std::size_t>(natural.cols()) == size(), "columns != factor count");
  for (Eigen::Index r = 0; r < natural.rows(); ++r) {
    const std::string run = what + " run " + std::to_string(r + 1) + ": ";
    for (std::size_t c = 0; c < size(); ++c) {
      const double v = natural(r, static_cast<Eigen::Index>(c));
      if (factors_[c].scale == Scale::log && !(v > 0.0))
        throw InputError(run + "log-scale factor \"" + factors_[c].name + "\" = " + fmt_g(v, 8) +
                         " is not positive");
    }
    for (const DerivedQuantity& d : derived_) {
      if (!d.ratio_max) continue;
      const std::size_t c = index(d.operands[0]);
      const double v = natural(r, static_cast<Eigen::Index>(c));
      if (v < 0.0 || v > *d.ratio_max)
        throw InputError(run + "\"" + factors_[c].name + "\" = " + fmt_g(v, 8) + " leaves [0, " +
                         fmt_g(*d.ratio_max, 8) + "], the bound of the ratio " + d.name + "/" +
                         d.operands[1] +
                         "; choose a design that stays inside the factor box (e.g. ccd face or "
                         "inscribed) or narrow the factor's range");
    }
  }
}

} // namespace demcal::doe
