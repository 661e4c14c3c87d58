#include "demcal/surrogate/basis.hpp"

#include "demcal/util/error.hpp"

namespace demcal::surrogate {

const char* to_string(ModelKind kind) {
  switch (kind) {
  case ModelKind::linear:
    return "linear";
  case ModelKind::interaction:
    return "interaction";
  case ModelKind::quadratic:
    return "quadratic";
  }
  DEMCAL_ASSERT(false, "unhandled ModelKind");
}

ModelKind parse_model_kind(const std::string& name) {
  for (ModelKind k : {ModelKind::linear, ModelKind::interaction, ModelKind::quadratic})
    if (name == to_string(k)) return k;
  throw InputError("unknown response-surface model \"" + name +
                   "\" (allowed: linear, interaction, quadratic)");
}

std::size_t term_count(ModelKind kind, std::size_t k) {
  std::size_t p = 1 + k;
  if (kind != ModelKind::linear) p += k * (k - 1) / 2;
  if (kind == ModelKind::quadratic) p += k;
  return p;
}

Basis::Basis(ModelKind kind, std::vector<std::string> factor_names)
    : kind_(kind), names_(std::move(factor_names)) {
  DEMCAL_ASSERT(!names_.empty(), "a response surface needs at least one factor");
  const int k = static_cast<int>(names_.size());
  const auto name = [&](int i) { return names_[static_cast<std::size_t>(i)]; };
  terms_.push_back({-1, -1});
  term_names_.push_back("1");
  for (int i = 0; i < k; ++i) {
    terms_.push_back({i, -1});
    term_names_.push_back(name(i));
  }
  if (kind != ModelKind::linear)
    for (int i = 0; i < k; ++i)
      for (int j = i + 1; j < k; ++j) {
        terms_.push_back({i, j});
        term_names_.push_back(name(i) + "*" + name(j));
      }
  if (kind == ModelKind::quadratic)
    for (int i = 0; i < k; ++i) {
      terms_.push_back({i, i});
      term_names_.push_back(name(i) + "^2");
    }
  DEMCAL_ASSERT(terms_.size() == term_count(kind, names_.size()), "term count");
}

Eigen::VectorXd Basis::row(const Eigen::VectorXd& x) const {
  DEMCAL_ASSERT(static_cast<std::size_t>(x.size()) == factors(), "point size != factor count");
  Eigen::VectorXd f(static_cast<Eigen::Index>(terms_.size()));
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    const Term& term = terms_[t];
    const double xi = term.i < 0 ? 1.0 : x(term.i);
    const double xj = term.j < 0 ? 1.0 : x(term.j);
    f(static_cast<Eigen::Index>(t)) = xi * xj;
  }
  return f;
}

Eigen::MatrixXd Basis::matrix(const Eigen::MatrixXd& x) const {
  DEMCAL_ASSERT(static_cast<std::size_t>(x.cols()) == factors(), "columns != factor count");
  Eigen::MatrixXd m(x.rows(), static_cast<Eigen::Index>(terms_.size()));
  for (Eigen::Index r = 0; r < x.rows(); ++r)
    m.row(r) = row(x.row(r).transpose()).transpose();
  return m;
}

double Basis::value(const Eigen::VectorXd& b, const Eigen::VectorXd& x) const {
  DEMCAL_ASSERT(static_cast<std::size_t>(b.size()) == size(), "coefficient count != term count");
  return b.dot(row(x));
}

Eigen::VectorXd Basis::gradient(const Eigen::VectorXd& b, const Eigen::VectorXd& x) const {
  DEMCAL_ASSERT(static_cast<std::size_t>(b.size()) == size(), "coefficient count != term count");
  DEMCAL_ASSERT(static_cast<std::size_t>(x.size()) == factors(), "point size != factor count");
  Eigen::VectorXd g = Eigen::VectorXd::Zero(x.size());
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    const Term& term = terms_[t];
    const double c = b(static_cast<Eigen::Index>(t));
    if (term.i < 0) continue; // intercept
    if (term.j < 0)
      g(term.i) += c; // b_i x_i
    else if (term.i == term.j)
      g(term.i) += 2.0 * c * x(term.i); // b_ii x_i^2
    else {                              // b_ij x_i x_j
      g(term.i) += c * x(term.j);
      g(term.j) += c * x(term.i);
    }
  }
  return g;
}

Eigen::MatrixXd Basis::hessian(const Eigen::VectorXd& b) const {
  DEMCAL_ASSERT(static_cast<std::size_t>(b.size()) == size(), "coefficient count != term count");
  const auto k = static_cast<Eigen::Index>(factors());
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(k, k);
  // Second-order polynomials have a constant Hessian: 2 b_ii on the diagonal, b_ij off it.
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    const Term& term = terms_[t];
    if (term.i < 0 || term.j < 0) continue;
    const double c = b(static_cast<Eigen::Index>(t));
    if (term.i == term.j)
      h(term.i, term.i) += 2.0 * c;
    else {
      h(term.i, term.j) += c;
      h(term.j, term.i) += c;
    }
  }
  return h;
}

} // namespace demcal::surrogate
