#pragma once
// The calibration problem: measured targets, the models that predict them and the factor box,
// with the relative-error objectives of Pantaleev et al. (2017), Eq. 18 (docs/optimizer.md).
#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "demcal/optimizer/response_model.hpp"

namespace demcal::optimizer {

/// One measured quantity (a flow energy at one tip speed, a point of a curve, a bulk density...)
/// and the model that predicts it. The model is not owned and must outlive the Problem.
struct Target {
  std::string name;
  double measured = 0.0;                ///< E_i, non-zero (the error is relative to it)
  double weight = 1.0;                  ///< relative importance, > 0; normalised over targets
  const ResponseModel* model = nullptr; ///< m_i(x)
};

/// Which function of the relative residuals r_i(x) = (E_i - m_i(x)) / E_i is minimised. Weights
/// are normalised, w_i = weight_i / sum_j weight_j, so both read as a (mean) relative error.
enum class ObjectiveKind {
  /// f = sum_i w_i |r_i| : Eq. 18 for one target, the figure a calibration reports. Non-smooth
  /// where a residual vanishes; gradient methods minimise it in epigraph form (docs/optimizer.md).
  absolute_relative,
  /// f = sum_i w_i r_i^2 : smooth, with exact gradient and Hessian.
  squared_relative,
};

/// "absolute" or "squared".
const char* to_string(ObjectiveKind kind);
/// Inverse of to_string; InputError listing the allowed names otherwise.
ObjectiveKind objective_kind_from_string(const std::string& name);

/// Eq. 18 error of one target at a point.
struct TargetError {
  std::string name;
  double measured = 0.0;
  double predicted = 0.0;     ///< m_i(x)
  double error_percent = 0.0; ///< 100 |E_i - m_i(x)| / |E_i|
};

class Problem {
public:
  /// Box defaults to the coded design space [-1,1]^k.
  explicit Problem(std::vector<Target> targets);
  /// Any box: lower < upper componentwise, finite, of length k. Throws InputError otherwise, or
  /// when the targets are invalid (none, null model, models of different dimension, zero or
  /// non-finite measurement, non-positive or non-finite weight, empty or repeated name).
  Problem(std::vector<Target> targets, Eigen::VectorXd lower, Eigen::VectorXd upper);

  std::size_t dim() const { return dim_; }
  std::size_t num_targets() const { return targets_.size(); }
  const std::vector<Target>& targets() const { return targets_; }
  const Eigen::VectorXd& lower() const { return lower_; }
  const Eigen::VectorXd& upper() const { return upper_; }
  /// w_i = weight_i / sum_j weight_j.
  const Eigen::VectorXd& weights() const { return weights_; }
  /// True when every model provides a Hessian.
  bool has_hessian() const;
  bool contains(const Eigen::VectorXd& x) const;

  /// r_i(x) = (E_i - m_i(x)) / E_i, the signed Eq. 18 residuals.
  Eigen::VectorXd residuals(const Eigen::VectorXd& x) const;
  /// The objective of the given kind.
  double objective(const Eigen::VectorXd& x, ObjectiveKind kind) const;
  /// The relative error that the in-tolerance tolerance is compared with: the objective itself
  /// for absolute_relative, its square root (the weighted RMS relative error) for
  /// squared_relative. For one target both are |r_1|, Eq. 18.
  double error_measure(const Eigen::VectorXd& x, ObjectiveKind kind) const;
  /// Gradient of the squared objective: 2 sum_i w_i (m_i - E_i) / E_i^2 g_i.
  Eigen::VectorXd squared_gradient(const Eigen::VectorXd& x) const;
  /// Hessian of the squared objective: 2 sum_i w_i / E_i^2 (g_i g_i^T + (m_i - E_i) H_i).
  /// Requires has_hessian().
  Eigen::MatrixXd squared_hessian(const Eigen::VectorXd& x) const;
  /// Weighted relative Jacobian J_ij = sqrt(w_i) dr_i/dx_j (num_targets x k); J^T J is half the
  /// Gauss-Newton Hessian of the squared objective.
  Eigen::MatrixXd weighted_jacobian(const Eigen::VectorXd& x) const;
  /// Per-target Eq. 18 errors.
  std::vector<TargetError> target_errors(const Eigen::VectorXd& x) const;

private:
  void check_point(const Eigen::VectorXd& x) const;

  std::vector<Target> targets_;
  std::size_t dim_ = 0;
  Eigen::VectorXd lower_;
  Eigen::VectorXd upper_;
  Eigen::VectorXd weights_;
};

} // namespace demcal::optimizer
