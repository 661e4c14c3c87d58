#include "demcal/surrogate/response_surface.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <set>

#include "demcal/surrogate/distributions.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::surrogate {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Relative pivot threshold of the rank decision: |r_jj| <= kRankTol max |r_ii| counts as zero.
constexpr double kRankTol = 1e-10;
// Leverages this close to 1 make the leave-one-out residual undefined.
constexpr double kLeverageOne = 1e-10;
// Coded points closer than this in every coordinate are the same design point (replicates).
constexpr double kSamePoint = 1e-9;

std::string supporting_design(ModelKind kind) {
  switch (kind) {
  case ModelKind::linear:
    return "linear needs a two-level design with more runs than factors such as pb12, pb20, pb24 "
           "or "
           "ff";
  case ModelKind::interaction:
    return "interaction needs a design that separates two-factor interactions from main effects "
           "such as ff or ccd (a Plackett-Burman design aliases them)";
  case ModelKind::quadratic:
    return "quadratic needs a design with 3 levels such as bbd or ccd (with at least one centre "
           "point)";
  }
  DEMCAL_ASSERT(false, "unhandled ModelKind");
}

std::size_t distinct_levels(const Eigen::VectorXd& col) {
  std::vector<double> v(col.data(), col.data() + col.size());
  std::sort(v.begin(), v.end());
  std::size_t n = v.empty() ? 0 : 1;
  for (std::size_t i = 1; i < v.size(); ++i)
    if (v[i] - v[i - 1] > kSamePoint) ++n;
  return n;
}

// Groups rows that are the same coded point; returns group ids 0..m-1 per row.
std::vector<std::size_t> group_points(const Eigen::MatrixXd& x, std::size_t& m) {
  const auto n = static_cast<std::size_t>(x.rows());
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  const auto less = [&](std::size_t a, std::size_t b) {
    for (Eigen::Index c = 0; c < x.cols(); ++c) {
      const double d = x(static_cast<Eigen::Index>(a), c) - x(static_cast<Eigen::Index>(b), c);
      if (d < -kSamePoint) return true;
      if (d > kSamePoint) return false;
    }
    return false;
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<std::size_t> group(n, 0);
  m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0 && less(order[i - 1], order[i])) ++m;
    group[order[i]] = m;
  }
  if (n > 0) ++m;
  return group;
}

// Estimability from the pivoted QR of the model matrix; lists the terms that fall beyond the rank.
Estimability estimability(ModelKind kind, const Basis& basis, const Eigen::MatrixXd& coded,
                          const Eigen::MatrixXd& f,
                          const Eigen::ColPivHouseholderQR<Eigen::MatrixXd>& qr) {
  Estimability e;
  e.terms = basis.size();
  const std::size_t n = static_cast<std::size_t>(f.rows());
  const std::string what = std::string(to_string(kind)) + " model (" + std::to_string(e.terms) +
                           " terms in " + std::to_string(basis.factors()) + " factors)";
  if (n < e.terms) {
    e.rank = std::min(n, e.terms);
    e.reason = what + " needs at least " + std::to_string(e.terms) + " runs, the design has " +
               std::to_string(n) + "; " + supporting_design(kind);
    return e;
  }
  if (kind == ModelKind::quadratic)
    for (Eigen::Index c = 0; c < coded.cols(); ++c) {
      const std::size_t levels = distinct_levels(coded.col(c));
      if (levels < 3) {
        e.rank = static_cast<std::size_t>(qr.rank());
        e.reason = what + " cannot be fitted: factor \"" +
                   basis.term_names()[static_cast<std::size_t>(c) + 1] + "\" takes only " +
                   std::to_string(levels) + " level" + (levels == 1 ? "" : "s") + "; " +
                   supporting_design(kind);
        return e;
      }
    }
  e.rank = static_cast<std::size_t>(qr.rank());
  if (e.rank < e.terms) {
    std::string aliased;
    for (Eigen::Index r = static_cast<Eigen::Index>(e.rank); r < f.cols(); ++r)
      aliased += (aliased.empty() ? "" : ", ") +
                 basis.term_names()[static_cast<std::size_t>(qr.colsPermutation().indices()(r))];
    e.reason = what + " is not estimable from this design (model matrix rank " +
               std::to_string(e.rank) + " < " + std::to_string(e.terms) +
               " terms; aliased: " + aliased + "); " + supporting_design(kind);
    return e;
  }
  e.estimable = true;
  return e;
}

Eigen::ColPivHouseholderQR<Eigen::MatrixXd> pivoted_qr(const Eigen::MatrixXd& f) {
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(f.rows(), f.cols());
  qr.setThreshold(kRankTol);
  qr.compute(f);
  return qr;
}

} // namespace

const char* to_string(CanonicalAnalysis::Nature n) {
  switch (n) {
  case CanonicalAnalysis::Nature::maximum:
    return "maximum";
  case CanonicalAnalysis::Nature::minimum:
    return "minimum";
  case CanonicalAnalysis::Nature::saddle:
    return "saddle";
  case CanonicalAnalysis::Nature::ridge:
    return "ridge";
  }
  DEMCAL_ASSERT(false, "unhandled Nature");
}

Estimability check_estimable(ModelKind kind, const Eigen::MatrixXd& coded,
                             const std::vector<std::string>& factor_names) {
  DEMCAL_ASSERT(static_cast<std::size_t>(coded.cols()) == factor_names.size(),
                "columns != factor count");
  const Basis basis(kind, factor_names);
  const Eigen::MatrixXd f = basis.matrix(coded);
  return estimability(kind, basis, coded, f, pivoted_qr(f));
}

ResponseSurface ResponseSurface::fit(ModelKind kind, doe::FactorSpace space,
                                     const Eigen::MatrixXd& coded, const Eigen::VectorXd& y,
                                     std::string response) {
  DEMCAL_ASSERT(static_cast<std::size_t>(coded.cols()) == space.size(),
                "design columns != factor count");
  if (coded.rows() != y.size())
    throw InputError("response \"" + response + "\": " + std::to_string(coded.rows()) +
                     " design runs but " + std::to_string(y.size()) + " responses");
  for (Eigen::Index r = 0; r < y.size(); ++r) {
    if (!std::isfinite(y(r)))
      throw InputError("response \"" + response + "\" of run " + std::to_string(r + 1) +
                       " is not a finite number (" + fmt_g(y(r), 6) +
                       "); drop failed runs before fitting");
    if (!coded.row(r).allFinite())
      throw InputError("design run " + std::to_string(r + 1) + " has a non-finite coordinate");
  }

  ResponseSurface s;
  s.space_ = std::move(space);
  s.response_ = std::move(response);
  s.basis_ = Basis(kind, s.space_.names());
  const Eigen::MatrixXd f = s.basis_.matrix(coded);
  const auto qr = pivoted_qr(f);
  const Estimability e = estimability(kind, s.basis_, coded, f, qr);
  if (!e.estimable) throw InputError(e.reason);

  const Eigen::Index n = f.rows(), p = f.cols();
  s.coef_ = qr.solve(y);
  const Eigen::VectorXd fitted = f * s.coef_;
  Diagnostics& d = s.diag_;
  d.runs = static_cast<std::size_t>(n);
  d.terms = static_cast<std::size_t>(p);
  d.df_residual = static_cast<std::size_t>(n - p);
  d.residuals = y - fitted;
  d.sse = d.residuals.squaredNorm();
  d.sst = (y.array() - y.mean()).matrix().squaredNorm();
  const double dn = static_cast<double>(n), df = static_cast<double>(d.df_residual);

  // (F^T F)^-1 = P R^-1 R^-T P^T from F P = Q R.
  const Eigen::MatrixXd r = qr.matrixR().topLeftCorner(p, p).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd r_inv =
      r.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p, p));
  const Eigen::MatrixXd perm = qr.colsPermutation();
  s.xtx_inv_ = perm * (r_inv * r_inv.transpose()) * perm.transpose();
  // Leverages: the hat matrix is Q1 Q1^T with Q1 the first p columns of Q.
  const Eigen::MatrixXd q1 = qr.householderQ() * Eigen::MatrixXd::Identity(n, p);
  d.leverage = q1.rowwise().squaredNorm();

  s.sigma2_ = d.df_residual > 0 ? d.sse / df : kNaN;
  d.residual_std_error = std::sqrt(s.sigma2_);
  d.rmse = std::sqrt(d.sse / dn);
  d.r2 = d.sst > 0.0 ? 1.0 - d.sse / d.sst : kNaN;
  d.r2_adj = d.sst > 0.0 && d.df_residual > 0 ? 1.0 - (d.sse / df) / (d.sst / (dn - 1.0)) : kNaN;
  bool loo = true;
  double press = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double one_minus_h = 1.0 - d.leverage(i);
    if (one_minus_h <= kLeverageOne) {
      loo = false;
      break;
    }
    press += std::pow(d.residuals(i) / one_minus_h, 2);
  }
  d.press = loo ? press : kNaN;
  d.q2 = loo && d.sst > 0.0 ? 1.0 - d.press / d.sst : kNaN;

  for (Eigen::Index j = 0; j < p; ++j) {
    Coefficient c;
    c.term = s.basis_.term_names()[static_cast<std::size_t>(j)];
    c.estimate = s.coef_(j);
    c.std_error = std::sqrt(s.sigma2_ * s.xtx_inv_(j, j));
    c.t_value = d.df_residual > 0 ? c.estimate / c.std_error : kNaN;
    c.p_value = d.df_residual > 0 ? student_t_two_sided_p(c.t_value, df) : kNaN;
    d.coefficients.push_back(c);
  }

  // Pure error from runs repeated at the same coded point.
  std::size_t m = 0;
  const std::vector<std::size_t> group = group_points(coded, m);
  const auto np = static_cast<std::size_t>(p), nn = static_cast<std::size_t>(n);
  if (m < nn && m > np) {
    std::vector<double> sum(m, 0.0), count(m, 0.0);
    for (std::size_t i = 0; i < nn; ++i) {
      sum[group[i]] += y(static_cast<Eigen::Index>(i));
      count[group[i]] += 1.0;
    }
    LackOfFit lof;
    lof.distinct_points = m;
    lof.df_pure = nn - m;
    lof.df_lack = m - np;
    for (std::size_t i = 0; i < nn; ++i)
      lof.ss_pure += std::pow(y(static_cast<Eigen::Index>(i)) - sum[group[i]] / count[group[i]], 2);
    // SSE = SS_pe + SS_lof exactly in exact arithmetic; clamp the rounding of a perfect fit.
    lof.ss_lack = std::max(0.0, d.sse - lof.ss_pure);
    const double ms_lack = lof.ss_lack / static_cast<double>(lof.df_lack);
    const double ms_pure = lof.ss_pure / static_cast<double>(lof.df_pure);
    if (ms_pure > 0.0) {
      lof.f = ms_lack / ms_pure;
      lof.p_value =
          f_upper_tail(lof.f, static_cast<double>(lof.df_lack), static_cast<double>(lof.df_pure));
    } else if (ms_lack > 0.0) {
      lof.f = std::numeric_limits<double>::infinity();
      lof.p_value = 0.0;
    } else {
      lof.f = kNaN;
      lof.p_value = kNaN;
    }
    d.lack_of_fit = lof;
  }
  return s;
}

ResponseSurface ResponseSurface::fit_natural(ModelKind kind, doe::FactorSpace space,
                                             const Eigen::MatrixXd& natural,
                                             const Eigen::VectorXd& y, std::string response) {
  const Eigen::MatrixXd coded = space.encode_rows(natural);
  return fit(kind, std::move(space), coded, y, std::move(response));
}

double ResponseSurface::predict(const Eigen::VectorXd& x) const {
  return basis_.value(coef_, x);
}

Eigen::VectorXd ResponseSurface::predict_rows(const Eigen::MatrixXd& x) const {
  return basis_.matrix(x) * coef_;
}

Prediction ResponseSurface::predict_with_error(const Eigen::VectorXd& x) const {
  const Eigen::VectorXd f = basis_.row(x);
  Prediction out;
  out.value = coef_.dot(f);
  out.std_error = std::sqrt(sigma2_ * f.dot(xtx_inv_ * f));
  return out;
}

Eigen::VectorXd ResponseSurface::gradient(const Eigen::VectorXd& x) const {
  return basis_.gradient(coef_, x);
}

Eigen::MatrixXd ResponseSurface::hessian(const Eigen::VectorXd& x) const {
  DEMCAL_ASSERT(static_cast<std::size_t>(x.size()) == basis_.factors(), "point size");
  return basis_.hessian(coef_);
}

double ResponseSurface::predict_natural(const Eigen::VectorXd& v) const {
  return predict(space_.encode(v));
}

Prediction ResponseSurface::predict_natural_with_error(const Eigen::VectorXd& v) const {
  return predict_with_error(space_.encode(v));
}

QuadraticForm ResponseSurface::quadratic_form() const {
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(basis_.factors()));
  return {predict(zero), gradient(zero), basis_.hessian(coef_)};
}

std::optional<CanonicalAnalysis> ResponseSurface::canonical_analysis() const {
  if (kind() != ModelKind::quadratic) return std::nullopt;
  const auto k = static_cast<Eigen::Index>(basis_.factors());
  const Eigen::MatrixXd b_mat = 0.5 * basis_.hessian(coef_); // B: y = b0 + b^T x + x^T B x
  const Eigen::VectorXd b_lin = coef_.segment(1, k);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(b_mat);
  CanonicalAnalysis c;
  c.eigenvalues = es.eigenvalues();
  c.eigenvectors = es.eigenvectors();
  // An eigenvalue negligible against the largest one (or against the linear terms when B ~ 0)
  // means the surface is flat along that direction: a ridge without a unique stationary point.
  const double scale = std::max(c.eigenvalues.cwiseAbs().maxCoeff(), b_lin.cwiseAbs().maxCoeff());
  const double tol = 1e-8 * (scale > 0.0 ? scale : 1.0);
  if ((c.eigenvalues.array().abs() <= tol).any()) {
    c.nature = CanonicalAnalysis::Nature::ridge;
    return c;
  }
  c.nature = (c.eigenvalues.array() < 0.0).all()   ? CanonicalAnalysis::Nature::maximum
             : (c.eigenvalues.array() > 0.0).all() ? CanonicalAnalysis::Nature::minimum
                                                   : CanonicalAnalysis::Nature::saddle;
  // grad = b + 2 B x = 0.
  const Eigen::VectorXd xs =
      es.eigenvectors() *
      (es.eigenvectors().transpose() * (-0.5 * b_lin)).cwiseQuotient(c.eigenvalues);
  c.stationary_point = xs;
  c.stationary_response = predict(xs);
  return c;
}

} // namespace demcal::surrogate
