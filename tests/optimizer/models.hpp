#pragma once
// Response models shared by the optimizer tests: exact polynomials with known optima, plus
// wrappers that count, throw or hide the Hessian to exercise the solver plumbing.
#include <Eigen/Core>
#include <cstddef>
#include <initializer_list>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "demcal/optimizer/optimizer.hpp"

namespace demcal::optimizer::test {

inline Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double x : v)
    out[i++] = x;
  return out;
}

/// c + b^T x.
inline QuadraticResponse linear(double c, std::initializer_list<double> b) {
  return QuadraticResponse(c, vec(b));
}

/// The exception type a failing model throws, so that a test can tell it apart from anything the
/// optimiser might throw itself.
struct ModelFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Forwards to a model and counts the calls; value() (or gradient()/hessian()) throws
/// ModelFailure on call number throw_at (0-based) when armed.
class FaultyModel final : public ResponseModel {
public:
  enum class Where { value, gradient, hessian };
  explicit FaultyModel(const ResponseModel& inner, Where where = Where::value,
                       std::size_t throw_at = std::numeric_limits<std::size_t>::max())
      : inner_(inner), where_(where), throw_at_(throw_at) {}

  std::size_t dim() const override { return inner_.dim(); }
  double value(const Eigen::VectorXd& x) const override {
    maybe_throw(Where::value, value_calls_++);
    return inner_.value(x);
  }
  Eigen::VectorXd gradient(const Eigen::VectorXd& x) const override {
    maybe_throw(Where::gradient, gradient_calls_++);
    return inner_.gradient(x);
  }
  Eigen::MatrixXd hessian(const Eigen::VectorXd& x) const override {
    maybe_throw(Where::hessian, hessian_calls_++);
    return inner_.hessian(x);
  }
  bool has_hessian() const override { return inner_.has_hessian(); }

  std::size_t calls(Where w) const {
    return w == Where::value      ? value_calls_
           : w == Where::gradient ? gradient_calls_
                                  : hessian_calls_;
  }

private:
  void maybe_throw(Where w, std::size_t call) const {
    if (w == where_ && call == throw_at_)
      throw ModelFailure("model failure at call " + std::to_string(call));
  }
  const ResponseModel& inner_;
  Where where_;
  std::size_t throw_at_;
  mutable std::size_t value_calls_ = 0;
  mutable std::size_t gradient_calls_ = 0;
  mutable std::size_t hessian_calls_ = 0;
};

/// The same model without its Hessian (a surrogate that offers only first derivatives).
class NoHessian final : public ResponseModel {
public:
  explicit NoHessian(const ResponseModel& inner) : inner_(inner) {}
  std::size_t dim() const override { return inner_.dim(); }
  double value(const Eigen::VectorXd& x) const override { return inner_.value(x); }
  Eigen::VectorXd gradient(const Eigen::VectorXd& x) const override { return inner_.gradient(x); }

private:
  const ResponseModel& inner_;
};

/// NaN everywhere: a broken model that must end in Status::failed, not in an exception.
class NanModel final : public ResponseModel {
public:
  explicit NanModel(std::size_t k) : k_(k) {}
  std::size_t dim() const override { return k_; }
  double value(const Eigen::VectorXd&) const override {
    return std::numeric_limits<double>::quiet_NaN();
  }
  Eigen::VectorXd gradient(const Eigen::VectorXd&) const override {
    return Eigen::VectorXd::Constant(static_cast<Eigen::Index>(k_),
                                     std::numeric_limits<double>::quiet_NaN());
  }

private:
  std::size_t k_;
};

inline Options options_for(const std::string& algorithm) {
  Options o;
  o.algorithm = algorithm;
  return o;
}

} // namespace demcal::optimizer::test
