#include "demcal/optimizer/response_model.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::optimizer {

ResponseModel::~ResponseModel() = default;

Eigen::MatrixXd ResponseModel::hessian(const Eigen::VectorXd&) const {
  DEMCAL_ASSERT(false, "hessian() called on a ResponseModel whose has_hessian() is false");
  return {};
}

QuadraticResponse::QuadraticResponse(double c, Eigen::VectorXd b)
    : QuadraticResponse(c, b, Eigen::MatrixXd::Zero(b.size(), b.size())) {}

QuadraticResponse::QuadraticResponse(double c, Eigen::VectorXd b, Eigen::MatrixXd a)
    : c_(c), b_(std::move(b)), a_(std::move(a)) {
  if (b_.size() == 0) throw InputError("QuadraticResponse: at least one factor is required");
  if (a_.rows() != b_.size() || a_.cols() != b_.size())
    throw InputError("QuadraticResponse: A must be " + std::to_string(b_.size()) + "x" +
                     std::to_string(b_.size()) + ", got " + std::to_string(a_.rows()) + "x" +
                     std::to_string(a_.cols()));
  if (!std::isfinite(c_) || !b_.allFinite() || !a_.allFinite())
    throw InputError("QuadraticResponse: coefficients must be finite");
  // 1/2 x^T A x only sees the symmetric part of A; a non-symmetric A would make hessian() disagree
  // with value(), so it is rejected rather than silently symmetrised.
  const double asym = (a_ - a_.transpose()).cwiseAbs().maxCoeff();
  const double scale = std::max(1.0, a_.cwiseAbs().maxCoeff());
  if (asym > 1e-12 * scale)
    throw InputError("QuadraticResponse: A must be symmetric (max |A - A^T| = " + fmt_g(asym) +
                     ")");
}

double QuadraticResponse::value(const Eigen::VectorXd& x) const {
  DEMCAL_ASSERT(x.size() == b_.size(), "point of the wrong dimension");
  return c_ + b_.dot(x) + 0.5 * x.dot(a_ * x);
}

Eigen::VectorXd QuadraticResponse::gradient(const Eigen::VectorXd& x) const {
  DEMCAL_ASSERT(x.size() == b_.size(), "point of the wrong dimension");
  return b_ + a_ * x;
}

Eigen::MatrixXd QuadraticResponse::hessian(const Eigen::VectorXd& x) const {
  DEMCAL_ASSERT(x.size() == b_.size(), "point of the wrong dimension");
  return a_;
}

} // namespace demcal::optimizer
