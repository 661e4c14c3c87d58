#include "formulation.hpp"

#include <cmath>
#include <limits>

#include "demcal/util/error.hpp"

namespace demcal::optimizer::detail {

namespace {

/// The per-target quantities every formulation is built from, at one point x:
/// r_i = (E_i - m_i)/E_i (O1) and its gradient dr_i/dx = -g_i/E_i.
struct Residual {
  double r;
  Eigen::VectorXd dr;
};

Residual residual(const Target& t, const Eigen::VectorXd& x, bool with_gradient) {
  Residual out{(t.measured - t.model->value(x)) / t.measured, {}};
  if (with_gradient) out.dr = t.model->gradient(x) / -t.measured;
  return out;
}

/// d2r_i/dx2 = -H_i/E_i.
Eigen::MatrixXd residual_hessian(const Target& t, const Eigen::VectorXd& x) {
  return t.model->hessian(x) / -t.measured;
}

} // namespace

Formulation::Formulation(const Problem& problem, Objective objective, Constraints constraints)
    : problem_(&problem), objective_(objective), constraints_(constraints) {
  const Eigen::Index nk = k();
  const Eigen::Index nt = targets();
  switch (constraints_) {
  case Constraints::none:
    m_ = 0;
    break;
  case Constraints::single_target:
    m_ = 2;
    break;
  case Constraints::rms:
    m_ = 1;
    break;
  case Constraints::epigraph:
    m_ = static_cast<std::size_t>(2 * nt);
    break;
  case Constraints::epigraph_budget:
    m_ = static_cast<std::size_t>(2 * nt + 1);
    break;
  }
  const Eigen::Index n = has_slacks() ? nk + nt : nk;
  lower_.resize(n);
  upper_.resize(n);
  lower_.head(nk) = problem.lower();
  upper_.head(nk) = problem.upper();
  if (has_slacks()) {
    lower_.tail(nt).setZero();
    upper_.tail(nt).setConstant(std::numeric_limits<double>::infinity());
  }
}

Formulation Formulation::minimise_error(const Problem& problem, ObjectiveKind kind, bool epigraph) {
  if (kind == ObjectiveKind::squared_relative)
    return Formulation(problem, Objective::squared_error, Constraints::none);
  if (!epigraph) return Formulation(problem, Objective::absolute_error, Constraints::none);
  // (O7): min sum w t s.t. |r_i| <= t_i has the same minimisers as sum w |r_i| and is smooth.
  return Formulation(problem, Objective::slack_sum, Constraints::epigraph);
}

Formulation Formulation::constrained(const Problem& problem, ObjectiveKind kind, double tolerance,
                                     Objective objective) {
  DEMCAL_ASSERT(tolerance > 0.0, "the in-tolerance set needs a positive tolerance");
  Constraints c = Constraints::single_target;
  if (problem.num_targets() > 1)
    c = kind == ObjectiveKind::squared_relative ? Constraints::rms : Constraints::epigraph_budget;
  Formulation f(problem, objective, c);
  f.tolerance_ = tolerance;
  if (c == Constraints::epigraph_budget) {
    // sum_i w_i t_i <= tol with t >= 0 implies t_i <= tol / w_i: finite slack bounds that cut
    // nothing off and keep derivative-free solvers (COBYLA) on a bounded domain.
    const Eigen::Index nt = f.targets();
    f.upper_.tail(nt) = tolerance * problem.weights().cwiseInverse();
  }
  return f;
}

Formulation Formulation::nearest_centre(const Problem& problem, ObjectiveKind kind,
                                        double tolerance, const Eigen::VectorXd& centre) {
  DEMCAL_ASSERT(centre.size() == static_cast<Eigen::Index>(problem.dim()),
                "centre of the wrong dimension");
  Formulation f = constrained(problem, kind, tolerance, Objective::distance);
  f.centre_ = centre;
  return f;
}

Formulation Formulation::factor_bound(const Problem& problem, ObjectiveKind kind, double tolerance,
                                      std::size_t factor, bool maximise) {
  DEMCAL_ASSERT(factor < problem.dim(), "factor index out of range");
  Formulation f = constrained(problem, kind, tolerance, Objective::coordinate);
  f.factor_ = static_cast<Eigen::Index>(factor);
  f.sign_ = maximise ? -1.0 : 1.0;
  return f;
}

bool Formulation::has_hessian() const {
  return smooth() && problem_->has_hessian();
}

double Formulation::objective(const Eigen::VectorXd& z, double* grad) const {
  DEMCAL_ASSERT(z.size() == static_cast<Eigen::Index>(n()), "point of the wrong dimension");
  DEMCAL_ASSERT(grad == nullptr || smooth(), "gradient of the non-smooth absolute objective");
  const Eigen::Index nk = k();
  const Eigen::VectorXd x = z.head(nk);
  Eigen::Map<Eigen::VectorXd> g(grad, grad != nullptr ? z.size() : 0);
  if (grad != nullptr) g.setZero();
  const auto& ts = problem_->targets();
  const Eigen::VectorXd& w = problem_->weights();

  switch (objective_) {
  case Objective::squared_error: {
    // (O3): f = sum w r^2, df/dx = 2 sum w r dr/dx.
    double f = 0.0;
    for (Eigen::Index i = 0; i < targets(); ++i) {
      const Residual res = residual(ts[static_cast<std::size_t>(i)], x, grad != nullptr);
      f += w[i] * res.r * res.r;
      if (grad != nullptr) g.head(nk) += (2.0 * w[i] * res.r) * res.dr;
    }
    return f;
  }
  case Objective::absolute_error:
    return problem_->objective(x, ObjectiveKind::absolute_relative);
  case Objective::slack_sum: {
    const Eigen::Index nt = targets();
    if (grad != nullptr) g.tail(nt) = w;
    return w.dot(z.tail(nt));
  }
  case Objective::distance: {
    const Eigen::VectorXd d = x - centre_;
    if (grad != nullptr) g.head(nk) = 2.0 * d;
    return d.squaredNorm();
  }
  case Objective::coordinate:
    if (grad != nullptr) g[factor_] = sign_;
    return sign_ * x[factor_];
  }
  DEMCAL_ASSERT(false, "unhandled objective");
  return 0.0;
}

void Formulation::constraints(const Eigen::VectorXd& z, double* values, double* jac) const {
  DEMCAL_ASSERT(z.size() == static_cast<Eigen::Index>(n()), "point of the wrong dimension");
  if (m_ == 0) return;
  DEMCAL_ASSERT(values != nullptr, "no storage for the constraint values");
  const Eigen::Index nk = k();
  const Eigen::Index nt = targets();
  const auto mm = static_cast<Eigen::Index>(m_);
  const Eigen::VectorXd x = z.head(nk);
  Eigen::Map<Eigen::VectorXd> c(values, mm);
  // Row-major m x n, the layout NLopt's vector constraints use; Ipopt is fed from it as well.
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<RowMajor> dc(jac, jac != nullptr ? mm : 0, z.size());
  if (jac != nullptr) dc.setZero();
  const bool grad = jac != nullptr;
  const auto& ts = problem_->targets();
  const Eigen::VectorXd& w = problem_->weights();

  switch (constraints_) {
  case Constraints::none:
    return;
  case Constraints::single_target: {
    // (O4), one target: |r_1| <= tol as two smooth constraints. Unlike r_1^2 <= tol^2, their
    // gradients do not vanish where r_1 = 0, so a start at an exact fit is not a degenerate
    // point for the linearising solvers (SLSQP, COBYLA).
    const Residual res = residual(ts.front(), x, grad);
    c[0] = res.r - tolerance_;
    c[1] = -res.r - tolerance_;
    if (grad) {
      dc.row(0).head(nk) = res.dr.transpose();
      dc.row(1).head(nk) = -res.dr.transpose();
    }
    return;
  }
  case Constraints::rms: {
    // (O4), squared kind: sum w r^2 <= tol^2, scaled by 1/(2 tol) so that the value is, to first
    // order, the excess of the RMS error over tol: same units as constraint_tolerance.
    double s = 0.0;
    Eigen::VectorXd ds = Eigen::VectorXd::Zero(nk);
    for (Eigen::Index i = 0; i < nt; ++i) {
      const Residual res = residual(ts[static_cast<std::size_t>(i)], x, grad);
      s += w[i] * res.r * res.r;
      if (grad) ds += (2.0 * w[i] * res.r) * res.dr;
    }
    const double scale = 1.0 / (2.0 * tolerance_);
    c[0] = (s - tolerance_ * tolerance_) * scale;
    if (grad) dc.row(0).head(nk) = scale * ds.transpose();
    return;
  }
  case Constraints::epigraph:
  case Constraints::epigraph_budget: {
    // (O7): r_i - t_i <= 0 and -r_i - t_i <= 0, i.e. |r_i| <= t_i.
    for (Eigen::Index i = 0; i < nt; ++i) {
      const Residual res = residual(ts[static_cast<std::size_t>(i)], x, grad);
      const double t = z[nk + i];
      c[2 * i] = res.r - t;
      c[2 * i + 1] = -res.r - t;
      if (grad) {
        dc.row(2 * i).head(nk) = res.dr.transpose();
        dc(2 * i, nk + i) = -1.0;
        dc.row(2 * i + 1).head(nk) = -res.dr.transpose();
        dc(2 * i + 1, nk + i) = -1.0;
      }
    }
    if (constraints_ == Constraints::epigraph_budget) {
      // (O4), absolute kind: sum w t <= tol.
      c[2 * nt] = w.dot(z.tail(nt)) - tolerance_;
      if (grad) dc.row(2 * nt).tail(nt) = w.transpose();
    }
    return;
  }
  }
  DEMCAL_ASSERT(false, "unhandled constraint set");
}

Eigen::MatrixXd Formulation::lagrangian_hessian(const Eigen::VectorXd& z, double sigma,
                                                const double* lambda) const {
  DEMCAL_ASSERT(has_hessian(), "lagrangian_hessian() needs model Hessians");
  DEMCAL_ASSERT(z.size() == static_cast<Eigen::Index>(n()), "point of the wrong dimension");
  DEMCAL_ASSERT(m_ == 0 || lambda != nullptr, "no multipliers");
  const Eigen::Index nk = k();
  const Eigen::Index nt = targets();
  const Eigen::VectorXd x = z.head(nk);
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(z.size(), z.size());
  auto hx = h.topLeftCorner(nk, nk);
  const auto& ts = problem_->targets();

  switch (objective_) {
  case Objective::squared_error:
    hx += sigma * problem_->squared_hessian(x); // (O3)
    break;
  case Objective::distance:
    hx.diagonal().array() += 2.0 * sigma;
    break;
  case Objective::absolute_error: // excluded by has_hessian()
  case Objective::slack_sum:      // linear
  case Objective::coordinate:     // linear
    break;
  }

  switch (constraints_) {
  case Constraints::none:
    break;
  case Constraints::single_target:
    hx += (lambda[0] - lambda[1]) * residual_hessian(ts.front(), x);
    break;
  case Constraints::rms:
    hx += (lambda[0] / (2.0 * tolerance_)) * problem_->squared_hessian(x);
    break;
  case Constraints::epigraph:
  case Constraints::epigraph_budget:
    // The slack terms and the budget are linear; only +-r_i contribute curvature.
    for (Eigen::Index i = 0; i < nt; ++i) {
      const double l = lambda[2 * i] - lambda[2 * i + 1];
      if (l != 0.0) hx += l * residual_hessian(ts[static_cast<std::size_t>(i)], x);
    }
    break;
  }
  return h;
}

Eigen::VectorXd Formulation::lift(const Eigen::VectorXd& x) const {
  DEMCAL_ASSERT(x.size() == k(), "point of the wrong dimension");
  Eigen::VectorXd z(n());
  z.head(k()) = x.cwiseMax(lower_.head(k())).cwiseMin(upper_.head(k()));
  if (has_slacks()) {
    const Eigen::Index nt = targets();
    // Feasible for the epigraph constraints; clipped to the slack bounds, because every solver
    // requires a start inside its bounds (the budget form may then start infeasible, which
    // SLSQP, COBYLA and Ipopt all accept).
    z.tail(nt) = problem_->residuals(z.head(k()))
                     .cwiseAbs()
                     .cwiseMax(lower_.tail(nt))
                     .cwiseMin(upper_.tail(nt));
  }
  return z;
}

Eigen::VectorXd Formulation::factors(const Eigen::VectorXd& z) const {
  DEMCAL_ASSERT(z.size() == static_cast<Eigen::Index>(n()), "point of the wrong dimension");
  return z.head(k()).cwiseMax(lower_.head(k())).cwiseMin(upper_.head(k()));
}

} // namespace demcal::optimizer::detail
