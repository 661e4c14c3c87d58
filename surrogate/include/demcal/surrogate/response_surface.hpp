#pragma once
// Least-squares response surfaces on coded factors, with the diagnostics an RSM user reads.
//
// Fit: y = F b + e, F the model matrix of the basis (basis.hpp) at the coded design points. b is
// solved by Householder QR with column pivoting, F P = Q R; a model whose F is rank deficient
// (|r_jj| <= 1e-10 max |r_ii|) or has fewer runs than terms is refused with an InputError naming a
// design that supports it. With p terms, n runs, s^2 = SSE / (n - p):
//   R^2 = 1 - SSE/SST, adjusted R^2 = 1 - (SSE/(n-p)) / (SST/(n-1)), RMSE = sqrt(SSE/n),
//   leverages h_ii = diag(F (F^T F)^-1 F^T) = squared row norms of the thin Q,
//   PRESS = sum (e_i / (1 - h_ii))^2 (leave-one-out residuals without refitting), Q^2 = 1 -
//   PRESS/SST, cov(b) = s^2 (F^T F)^-1, (F^T F)^-1 = P R^-1 R^-T P^T, t_j = b_j / se(b_j),
//   prediction standard error se(y0) = sqrt(s^2 f0^T (F^T F)^-1 f0),
//   lack of fit (runs repeated at identical coded points give pure error): SS_pe = sum over groups
//   of sum (y - group mean)^2 with n - m degrees of freedom (m distinct points), SS_lof = SSE -
//   SS_pe with m - p, F = (SS_lof/(m-p)) / (SS_pe/(n-m)) against F(m - p, n - m).
// Quantities that do not exist for a design are NaN: s^2, standard errors, t and adjusted R^2 when
// n = p; PRESS and Q^2 when a run has leverage 1 (the model cannot predict it without itself);
// R^2 when all responses are equal.
#include <Eigen/Core>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "demcal/doe/factor.hpp"
#include "demcal/surrogate/basis.hpp"

namespace demcal::surrogate {

struct Coefficient {
  std::string term;
  double estimate = 0.0;
  double std_error = 0.0; // NaN without residual degrees of freedom
  double t_value = 0.0;
  double p_value = 0.0; // two-sided, Student t with n - p degrees of freedom
};

struct LackOfFit {
  std::size_t distinct_points = 0;
  std::size_t df_lack = 0; // m - p
  std::size_t df_pure = 0; // n - m
  double ss_lack = 0.0;
  double ss_pure = 0.0;
  /// +inf when the replicates agree exactly but the model misses them; NaN when both SS are 0.
  double f = 0.0;
  double p_value = 0.0;
};

struct Diagnostics {
  std::size_t runs = 0;
  std::size_t terms = 0;
  std::size_t df_residual = 0;
  double sse = 0.0;
  double sst = 0.0;
  double r2 = 0.0;
  double r2_adj = 0.0;
  double rmse = 0.0;               // sqrt(SSE / n)
  double residual_std_error = 0.0; // s = sqrt(SSE / (n - p))
  double press = 0.0;
  double q2 = 0.0;
  Eigen::VectorXd residuals; // y - y_hat, in the order of the fitted rows
  Eigen::VectorXd leverage;  // h_ii
  std::vector<Coefficient> coefficients;
  /// Present when some coded point is repeated (n > m) and the model leaves m - p > 0 degrees of
  /// freedom for lack of fit.
  std::optional<LackOfFit> lack_of_fit;
};

struct Prediction {
  double value = 0.0;
  double std_error = 0.0; // NaN without residual degrees of freedom
};

/// Canonical analysis of a quadratic surface y = b0 + b^T x + x^T B x (B_ii = b_ii, B_ij = b_ij/2):
/// stationary point x_s = -B^-1 b / 2 and the eigenvalues of B (Box and Wilson 1951).
struct CanonicalAnalysis {
  enum class Nature { maximum, minimum, saddle, ridge };
  Nature nature = Nature::ridge;
  Eigen::VectorXd eigenvalues;  // ascending
  Eigen::MatrixXd eigenvectors; // columns, matching eigenvalues
  /// Coded stationary point and the response there; absent for a ridge (B singular).
  std::optional<Eigen::VectorXd> stationary_point;
  double stationary_response = 0.0;
};
const char* to_string(CanonicalAnalysis::Nature n);

/// Every model here is at most second order, so it is exactly m(x) = c + b^T x + x^T A x / 2 with
/// c = m(0), b = grad m(0) and A the (constant) Hessian: the form optimizer::QuadraticResponse
/// takes.
struct QuadraticForm {
  double c = 0.0;
  Eigen::VectorXd b;
  Eigen::MatrixXd a;
};

class ResponseSurface {
public:
  /// Fits `kind` to responses y at coded points (rows of `coded`, one column per factor of
  /// `space`). InputError when the sizes disagree, a response is not finite, or the design cannot
  /// support the model.
  static ResponseSurface fit(ModelKind kind, doe::FactorSpace space, const Eigen::MatrixXd& coded,
                             const Eigen::VectorXd& y, std::string response = "y");
  /// The same from natural-unit points (encoded through `space`).
  static ResponseSurface fit_natural(ModelKind kind, doe::FactorSpace space,
                                     const Eigen::MatrixXd& natural, const Eigen::VectorXd& y,
                                     std::string response = "y");

  ModelKind kind() const { return basis_.kind(); }
  const doe::FactorSpace& space() const { return space_; }
  const std::string& response() const { return response_; }
  const Basis& basis() const { return basis_; }
  const std::vector<std::string>& term_names() const { return basis_.term_names(); }
  /// Coefficients in term order, for coded factors.
  const Eigen::VectorXd& coefficients() const { return coef_; }
  const Diagnostics& diagnostics() const { return diag_; }
  /// s^2 (NaN without residual degrees of freedom) and the unscaled covariance (F^T F)^-1.
  double sigma2() const { return sigma2_; }
  const Eigen::MatrixXd& unscaled_covariance() const { return xtx_inv_; }

  /// Coded units.
  double predict(const Eigen::VectorXd& x) const;
  Eigen::VectorXd predict_rows(const Eigen::MatrixXd& x) const;
  Prediction predict_with_error(const Eigen::VectorXd& x) const;
  Eigen::VectorXd gradient(const Eigen::VectorXd& x) const;
  Eigen::MatrixXd hessian(const Eigen::VectorXd& x) const;
  /// Natural units (encoded through space()).
  double predict_natural(const Eigen::VectorXd& v) const;
  Prediction predict_natural_with_error(const Eigen::VectorXd& v) const;
  /// The surface as c + b^T x + x^T A x / 2 in coded units (exact for every kind).
  QuadraticForm quadratic_form() const;
  /// Quadratic models only (std::nullopt for linear and interaction models).
  std::optional<CanonicalAnalysis> canonical_analysis() const;

  /// Everything needed to predict (with errors) and report, including the factor coding.
  nlohmann::json to_json() const;
  /// Inverse of to_json; `source` names the file or record in InputError messages.
  static ResponseSurface from_json(const nlohmann::json& j, const std::string& source);

private:
  ResponseSurface() = default; // built only by fit() and from_json()

  doe::FactorSpace space_;
  std::string response_;
  Basis basis_;
  Eigen::VectorXd coef_;
  Eigen::MatrixXd xtx_inv_;
  double sigma2_ = 0.0;
  Diagnostics diag_;
};

/// Whether `kind` is estimable from coded design points (rank of the model matrix); `reason`
/// explains a refusal and names a design that supports the model.
struct Estimability {
  bool estimable = false;
  std::size_t rank = 0;
  std::size_t terms = 0;
  std::string reason;
};
Estimability check_estimable(ModelKind kind, const Eigen::MatrixXd& coded,
                             const std::vector<std::string>& factor_names);

} // namespace demcal::surrogate
