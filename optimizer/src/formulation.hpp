#pragma once
// Internal: the nonlinear programmes the solvers see (docs/optimizer.md, "Formulations").
//
// Every stage of solve() is one instance of
//     minimise phi(z)  subject to  c(z) <= 0,  lower <= z <= upper,
// where z = x (the k coded factors) or z = (x, t) with one epigraph slack t_i per target. Both
// backends (NLopt, Ipopt) solve exactly this form, so a new stage or a new backend only has to
// know this class.
#include <Eigen/Core>
#include <cstddef>

#include "demcal/optimizer/problem.hpp"

namespace demcal::optimizer::detail {

class Formulation {
public:
  /// Stage 1. squared: phi = sum w r^2 (O3). absolute with epigraph = false: phi = sum w |r| (O2),
  /// non-smooth, for derivative-free solvers only. absolute with epigraph = true: phi = sum w t
  /// subject to -t_i <= r_i <= t_i (O7), smooth and equivalent.
  static Formulation minimise_error(const Problem& problem, ObjectiveKind kind, bool epigraph);
  /// Stage 2 (O5): phi = ||x - centre||^2 over the in-tolerance set (O4).
  static Formulation nearest_centre(const Problem& problem, ObjectiveKind kind, double tolerance,
                                    const Eigen::VectorXd& centre);
  /// Stage 3 (O6): phi = x_j (maximise = false) or -x_j over the in-tolerance set (O4).
  static Formulation factor_bound(const Problem& problem, ObjectiveKind kind, double tolerance,
                                  std::size_t factor, bool maximise);

  std::size_t n() const { return static_cast<std::size_t>(lower_.size()); }
  std::size_t m() const { return m_; }
  const Eigen::VectorXd& lower() const { return lower_; }
  const Eigen::VectorXd& upper() const { return upper_; }
  /// Whether phi and c are differentiable (false only for the direct absolute objective).
  bool smooth() const { return objective_ != Objective::absolute_error; }
  /// Whether lagrangian_hessian() is available (smooth and every model has a Hessian).
  bool has_hessian() const;

  /// phi(z); when grad is non-null (smooth() only) it receives dphi/dz (length n).
  double objective(const Eigen::VectorXd& z, double* grad) const;
  /// c(z) into values (length m); when jac is non-null it receives dc/dz, m x n row-major.
  void constraints(const Eigen::VectorXd& z, double* values, double* jac) const;
  /// sigma * d2phi/dz2 + sum_j lambda_j d2c_j/dz2 (n x n, symmetric).
  Eigen::MatrixXd lagrangian_hessian(const Eigen::VectorXd& z, double sigma,
                                     const double* lambda) const;

  /// A starting z for a point x: the slacks, if any, are set to t_i = |r_i(x)| so that the
  /// epigraph constraints hold at the start.
  Eigen::VectorXd lift(const Eigen::VectorXd& x) const;
  /// The factor part x of z, clipped to the factor box (guards against solvers that relax bounds).
  Eigen::VectorXd factors(const Eigen::VectorXd& z) const;

private:
  enum class Objective { squared_error, absolute_error, slack_sum, distance, coordinate };
  enum class Constraints {
    none,
    single_target,  ///< -tol <= r_1 <= tol, as two constraints (one target, either kind)
    rms,            ///< (sum w r^2 - tol^2) / (2 tol) <= 0 (squared kind, several targets)
    epigraph,       ///< r_i - t_i <= 0 and -r_i - t_i <= 0 for every target
    epigraph_budget ///< epigraph plus sum w t - tol <= 0 (absolute kind, several targets)
  };

  Formulation(const Problem& problem, Objective objective, Constraints constraints);
  static Formulation constrained(const Problem& problem, ObjectiveKind kind, double tolerance,
                                 Objective objective);
  bool has_slacks() const {
    return constraints_ == Constraints::epigraph || constraints_ == Constraints::epigraph_budget;
  }
  Eigen::Index k() const { return static_cast<Eigen::Index>(problem_->dim()); }
  Eigen::Index targets() const { return static_cast<Eigen::Index>(problem_->num_targets()); }

  const Problem* problem_;
  Objective objective_;
  Constraints constraints_;
  std::size_t m_ = 0;
  double tolerance_ = 0.0;
  Eigen::VectorXd centre_;
  Eigen::Index factor_ = 0;
  double sign_ = 1.0;
  Eigen::VectorXd lower_;
  Eigen::VectorXd upper_;
};

} // namespace demcal::optimizer::detail
