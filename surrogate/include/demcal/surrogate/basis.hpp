#pragma once
// Polynomial bases of the response-surface models, in coded factors x_1..x_k.
//   linear      y = b0 + sum_i b_i x_i                               (seed Eq. 17)
//   interaction linear + sum_{i<j} b_ij x_i x_j                      (two-factor interactions)
//   quadratic   interaction + sum_i b_ii x_i^2                       (full second-order model)
// Terms are ordered: intercept "1"; main effects in factor order; interactions "a*b" for i < j in
// lexicographic order; squares "a^2" in factor order.
#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

namespace demcal::surrogate {

enum class ModelKind { linear, interaction, quadratic };

/// "linear", "interaction", "quadratic".
const char* to_string(ModelKind kind);
/// Inverse of to_string; InputError listing the allowed names otherwise.
ModelKind parse_model_kind(const std::string& name);
/// Number of terms (with the intercept) of the model in k factors: 1 + k, + k(k-1)/2, + k.
std::size_t term_count(ModelKind kind, std::size_t k);

/// One term: the product of factors i and j (coded). i = j = -1 is the intercept, j = -1 a main
/// effect, i < j an interaction, i = j a square.
struct Term {
  int i = -1;
  int j = -1;
};

class Basis {
public:
  Basis() = default;
  Basis(ModelKind kind, std::vector<std::string> factor_names);

  ModelKind kind() const { return kind_; }
  std::size_t factors() const { return names_.size(); }
  std::size_t size() const { return terms_.size(); }
  const std::vector<Term>& terms() const { return terms_; }
  const std::vector<std::string>& term_names() const { return term_names_; }

  /// f(x): the terms evaluated at one coded point.
  Eigen::VectorXd row(const Eigen::VectorXd& x) const;
  /// Model matrix: row r is f(x_r)^T for the coded points in the rows of `x`.
  Eigen::MatrixXd matrix(const Eigen::MatrixXd& x) const;
  /// y(x) = b . f(x), its gradient and Hessian with respect to the coded factors (analytic).
  double value(const Eigen::VectorXd& b, const Eigen::VectorXd& x) const;
  Eigen::VectorXd gradient(const Eigen::VectorXd& b, const Eigen::VectorXd& x) const;
  Eigen::MatrixXd hessian(const Eigen::VectorXd& b) const;

private:
  ModelKind kind_ = ModelKind::linear;
  std::vector<std::string> names_;
  std::vector<Term> terms_;
  std::vector<std::string> term_names_;
};

} // namespace demcal::surrogate
