#pragma once
// The optimiser's view of a model: a scalar response m(x) of k factors, in coded units
// x in [-1,1]^k (docs/optimizer.md). The optimiser depends on nothing else; a surrogate or any
// other predictor is adapted to this interface by its owner.
#include <Eigen/Core>
#include <cstddef>

namespace demcal::optimizer {

/// A smooth scalar response of k coded factors.
///
/// value() and gradient() are required: every algorithm evaluates value(), the gradient-based ones
/// (SLSQP, Ipopt, the constrained sub-problems) also gradient(). hessian() is optional: a model
/// that provides it overrides both hessian() and has_hessian(); without it Ipopt falls back to its
/// limited-memory quasi-Newton approximation and nothing else changes.
///
/// Implementations may throw from any method; the optimiser catches the exception inside the
/// solver callback, stops the solver and rethrows it unchanged from solve().
struct ResponseModel {
  ResponseModel() = default;
  ResponseModel(const ResponseModel&) = default;
  ResponseModel& operator=(const ResponseModel&) = default;
  ResponseModel(ResponseModel&&) = default;
  ResponseModel& operator=(ResponseModel&&) = default;
  virtual ~ResponseModel();

  /// Number of factors k (>= 1).
  virtual std::size_t dim() const = 0;
  /// m(x).
  virtual double value(const Eigen::VectorXd& x) const = 0;
  /// dm/dx, length k.
  virtual Eigen::VectorXd gradient(const Eigen::VectorXd& x) const = 0;
  /// d2m/dx2, k x k symmetric. Only called when has_hessian() is true; the default throws
  /// InvariantError because calling it otherwise is a bug in the caller.
  virtual Eigen::MatrixXd hessian(const Eigen::VectorXd& x) const;
  /// Whether hessian() is implemented.
  virtual bool has_hessian() const { return false; }
};

/// The full second-order polynomial m(x) = c + b^T x + 1/2 x^T A x (A symmetric), the response
/// surface form of a central composite or Box-Behnken design. With A = 0 it is a linear model.
class QuadraticResponse final : public ResponseModel {
public:
  /// Linear model c + b^T x.
  QuadraticResponse(double c, Eigen::VectorXd b);
  /// Throws InputError when A is not square of size b.size(), not symmetric (to 1e-12 relative),
  /// or any coefficient is not finite.
  QuadraticResponse(double c, Eigen::VectorXd b, Eigen::MatrixXd a);

  std::size_t dim() const override { return static_cast<std::size_t>(b_.size()); }
  double value(const Eigen::VectorXd& x) const override;
  Eigen::VectorXd gradient(const Eigen::VectorXd& x) const override;
  Eigen::MatrixXd hessian(const Eigen::VectorXd& x) const override;
  bool has_hessian() const override { return true; }

private:
  double c_;
  Eigen::VectorXd b_;
  Eigen::MatrixXd a_;
};

} // namespace demcal::optimizer
