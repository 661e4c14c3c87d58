// JSON form of a fitted response surface. Numbers are written by nlohmann::json with the shortest
// representation that parses back to the same double, so a reloaded surface predicts bit for bit
// what the original did. JSON has no NaN or infinity; those are written as the strings "nan",
// "inf", "-inf" (a diagnostic that does not exist for the design is NaN, see the header).
#include <cmath>
#include <limits>

#include "demcal/surrogate/response_surface.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::surrogate {

namespace {

constexpr const char* kFormat = "demcal-response-surface";
constexpr int kVersion = 1;

nlohmann::json num(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}

double read_num(const JsonNode& n) {
  const nlohmann::json& j = n.raw();
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "nan") return std::numeric_limits<double>::quiet_NaN();
    if (s == "inf") return std::numeric_limits<double>::infinity();
    if (s == "-inf") return -std::numeric_limits<double>::infinity();
    n.fail("expected a number or \"nan\", \"inf\", \"-inf\", got \"" + s + "\"");
  }
  return n.as_number(Range::any());
}

double read_num(const JsonNode& n, const std::string& key) {
  return read_num(n.child(key));
}

nlohmann::json vec(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i)
    a.push_back(num(v(i)));
  return a;
}

Eigen::VectorXd read_vec(const JsonNode& n, const std::string& key, std::size_t len) {
  const JsonNode a = n.child(key);
  if (a.size() != len)
    a.fail("expected " + std::to_string(len) + " entries, got " + std::to_string(a.size()));
  Eigen::VectorXd v(static_cast<Eigen::Index>(len));
  for (std::size_t i = 0; i < len; ++i)
    v(static_cast<Eigen::Index>(i)) = read_num(a.at(i));
  return v;
}

std::size_t read_count(const JsonNode& n, const std::string& key) {
  return static_cast<std::size_t>(n.integer(key, 0, 100000000));
}

} // namespace

nlohmann::json ResponseSurface::to_json() const {
  nlohmann::json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["response"] = response_;
  j["model"] = to_string(kind());
  j["space"] = space_.to_json();
  j["terms"] = term_names();
  j["coefficients"] = vec(coef_);
  nlohmann::json cov = nlohmann::json::array();
  for (Eigen::Index r = 0; r < xtx_inv_.rows(); ++r)
    cov.push_back(vec(xtx_inv_.row(r).transpose()));
  j["unscaled_covariance"] = cov;
  j["sigma2"] = num(sigma2_);

  const Diagnostics& d = diag_;
  nlohmann::json dj = {{"runs", d.runs},
                       {"terms", d.terms},
                       {"df_residual", d.df_residual},
                       {"sse", num(d.sse)},
                       {"sst", num(d.sst)},
                       {"r2", num(d.r2)},
                       {"r2_adj", num(d.r2_adj)},
                       {"rmse", num(d.rmse)},
                       {"residual_std_error", num(d.residual_std_error)},
                       {"press", num(d.press)},
                       {"q2", num(d.q2)},
                       {"residuals", vec(d.residuals)},
                       {"leverage", vec(d.leverage)}};
  nlohmann::json table = nlohmann::json::array();
  for (const Coefficient& c : d.coefficients)
    table.push_back({{"term", c.term},
                     {"estimate", num(c.estimate)},
                     {"std_error", num(c.std_error)},
                     {"t", num(c.t_value)},
                     {"p", num(c.p_value)}});
  dj["coefficients"] = table;
  if (d.lack_of_fit) {
    const LackOfFit& l = *d.lack_of_fit;
    dj["lack_of_fit"] = {{"distinct_points", l.distinct_points},
                         {"df_lack", l.df_lack},
                         {"df_pure", l.df_pure},
                         {"ss_lack", num(l.ss_lack)},
                         {"ss_pure", num(l.ss_pure)},
                         {"f", num(l.f)},
                         {"p", num(l.p_value)}};
  }
  j["diagnostics"] = dj;
  return j;
}

ResponseSurface ResponseSurface::from_json(const nlohmann::json& j, const std::string& source) {
  const JsonNode root(j, source);
  root.allow_keys({"format", "version", "response", "model", "space", "terms", "coefficients",
                   "unscaled_covariance", "sigma2", "diagnostics"});
  if (root.string("format") != kFormat)
    root.child("format").fail(std::string("expected \"") + kFormat + "\"");
  root.integer("version", kVersion, kVersion);

  ResponseSurface s;
  s.response_ = root.string("response");
  const ModelKind kind = [&] {
    try {
      return parse_model_kind(root.string("model"));
    } catch (const InputError& e) {
      root.child("model").fail(e.what());
    }
  }();
  s.space_ = doe::FactorSpace::from_json(root.child("space"));
  if (s.space_.empty()) root.child("space").fail("a response surface needs at least one factor");
  s.basis_ = Basis(kind, s.space_.names());
  const std::size_t p = s.basis_.size();

  const JsonNode terms = root.child("terms");
  if (terms.size() != p)
    terms.fail("expected " + std::to_string(p) + " terms for a " + to_string(kind) + " model in " +
               std::to_string(s.space_.size()) + " factors, got " + std::to_string(terms.size()));
  for (std::size_t t = 0; t < p; ++t) {
    const JsonNode e = terms.at(t);
    if (!e.raw().is_string() || e.raw().get<std::string>() != s.basis_.term_names()[t])
      e.fail("expected term \"" + s.basis_.term_names()[t] + "\"");
  }
  s.coef_ = read_vec(root, "coefficients", p);
  const JsonNode cov = root.child("unscaled_covariance");
  if (cov.size() != p) cov.fail("expected " + std::to_string(p) + " rows");
  s.xtx_inv_.resize(static_cast<Eigen::Index>(p), static_cast<Eigen::Index>(p));
  for (std::size_t r = 0; r < p; ++r) {
    const JsonNode row = cov.at(r);
    if (row.size() != p) row.fail("expected " + std::to_string(p) + " entries");
    for (std::size_t c = 0; c < p; ++c)
      s.xtx_inv_(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = read_num(row.at(c));
  }
  s.sigma2_ = read_num(root, "sigma2");

  const JsonNode dj = root.child("diagnostics");
  dj.allow_keys({"runs", "terms", "df_residual", "sse", "sst", "r2", "r2_adj", "rmse",
                 "residual_std_error", "press", "q2", "residuals", "leverage", "coefficients",
                 "lack_of_fit"});
  Diagnostics& d = s.diag_;
  d.runs = read_count(dj, "runs");
  d.terms = read_count(dj, "terms");
  if (d.terms != p) dj.child("terms").fail("expected " + std::to_string(p));
  d.df_residual = read_count(dj, "df_residual");
  if (d.runs < p || d.df_residual != d.runs - p)
    dj.child("df_residual").fail("inconsistent with runs and terms");
  d.sse = read_num(dj, "sse");
  d.sst = read_num(dj, "sst");
  d.r2 = read_num(dj, "r2");
  d.r2_adj = read_num(dj, "r2_adj");
  d.rmse = read_num(dj, "rmse");
  d.residual_std_error = read_num(dj, "residual_std_error");
  d.press = read_num(dj, "press");
  d.q2 = read_num(dj, "q2");
  d.residuals = read_vec(dj, "residuals", d.runs);
  d.leverage = read_vec(dj, "leverage", d.runs);
  const JsonNode table = dj.child("coefficients");
  if (table.size() != p) table.fail("expected " + std::to_string(p) + " entries");
  for (std::size_t t = 0; t < p; ++t) {
    const JsonNode e = table.at(t);
    e.allow_keys({"term", "estimate", "std_error", "t", "p"});
    Coefficient c;
    c.term = e.string("term");
    if (c.term != s.basis_.term_names()[t])
      e.child("term").fail("expected \"" + s.basis_.term_names()[t] + "\"");
    c.estimate = read_num(e, "estimate");
    c.std_error = read_num(e, "std_error");
    c.t_value = read_num(e, "t");
    c.p_value = read_num(e, "p");
    d.coefficients.push_back(c);
  }
  if (dj.has("lack_of_fit")) {
    const JsonNode l = dj.child("lack_of_fit");
    l.allow_keys({"distinct_points", "df_lack", "df_pure", "ss_lack", "ss_pure", "f", "p"});
    LackOfFit lof;
    lof.distinct_points = read_count(l, "distinct_points");
    lof.df_lack = read_count(l, "df_lack");
    lof.df_pure = read_count(l, "df_pure");
    lof.ss_lack = read_num(l, "ss_lack");
    lof.ss_pure = read_num(l, "ss_pure");
    lof.f = read_num(l, "f");
    lof.p_value = read_num(l, "p");
    d.lack_of_fit = lof;
  }
  return s;
}

} // namespace demcal::surrogate
