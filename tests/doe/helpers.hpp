#pragma once
// Test helpers for design properties, written independently of the surrogate library so that the
// doe tests do not depend on it.
#include <Eigen/Core>
#include <Eigen/QR>
#include <vector>

namespace demcal::doe::test {

/// Full second-order model row [1, x_i, x_i x_j (i < j), x_i^2] of one coded point.
inline std::vector<double> quadratic_terms(const Eigen::RowVectorXd& x) {
  const Eigen::Index k = x.size();
  std::vector<double> f{1.0};
  for (Eigen::Index i = 0; i < k; ++i)
    f.push_back(x(i));
  for (Eigen::Index i = 0; i < k; ++i)
    for (Eigen::Index j = i + 1; j < k; ++j)
      f.push_back(x(i) * x(j));
  for (Eigen::Index i = 0; i < k; ++i)
    f.push_back(x(i) * x(i));
  return f;
}

/// Full second-order model matrix of coded points (rows).
inline Eigen::MatrixXd quadratic_model_matrix(const Eigen::MatrixXd& x) {
  const Eigen::Index k = x.cols();
  Eigen::MatrixXd m(x.rows(), 1 + k + k * (k - 1) / 2 + k);
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    const std::vector<double> f = quadratic_terms(x.row(r));
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      m(r, c) = f[static_cast<std::size_t>(c)];
  }
  return m;
}

/// Numerical rank by column-pivoting QR with a relative threshold.
inline Eigen::Index rank(const Eigen::MatrixXd& m) {
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(m);
  qr.setThreshold(1e-10);
  return qr.rank();
}

} // namespace demcal::doe::test
