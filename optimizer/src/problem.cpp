#include "demcal/optimizer/problem.hpp"

#include <cmath>
#include <set>
#include <string>
#include <utility>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::optimizer {

const char* to_string(ObjectiveKind kind) {
  switch (kind) {
  case ObjectiveKind::absolute_relative:
    return "absolute";
  case ObjectiveKind::squared_relative:
    return "squared";
  }
  DEMCAL_ASSERT(false, "unhandled ObjectiveKind");
  return "";
}

ObjectiveKind objective_kind_from_string(const std::string& name) {
  if (name == "absolute") return ObjectiveKind::absolute_relative;
  if (name == "squared") return ObjectiveKind::squared_relative;
  throw InputError("unknown objective '" + name + "'; allowed: absolute, squared");
}

namespace {

std::vector<Target> validated(std::vector<Target> targets) {
  if (targets.empty()) throw InputError("optimizer: at least one target is required");
  std::set<std::string> names;
  const ResponseModel* first = nullptr;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const Target& t = targets[i];
    const std::string where = "optimizer: target " + std::to_string(i) + " ('" + t.name + "')";
    if (t.name.empty()) throw InputError("optimizer: target " + std::to_string(i) + " has no name");
    if (!names.insert(t.name).second) throw InputError(where + ": name is used twice");
    if (t.model == nullptr) throw InputError(where + ": no model");
    // Eq. 18 divides by the measurement: zero makes the relative error undefined.
    if (!std::isfinite(t.measured) || t.measured == 0.0)
      throw InputError(where + ": measured value must be finite and non-zero, got " +
                       fmt_g(t.measured));
    if (!std::isfinite(t.weight) || t.weight <= 0.0)
      throw InputError(where + ": weight must be finite and > 0, got " + fmt_g(t.weight));
    if (t.model->dim() == 0) throw InputError(where + ": model has no factors");
    if (first == nullptr) {
      first = t.model;
    } else if (t.model->dim() != first->dim()) {
      throw InputError(where + ": model has " + std::to_string(t.model->dim()) +
                       " factors, target 0 has " + std::to_string(first->dim()));
    }
  }
  return targets;
}

} // namespace

Problem::Problem(std::vector<Target> targets)
    : targets_(validated(std::move(targets))), dim_(targets_.front().model->dim()),
      lower_(Eigen::VectorXd::Constant(static_cast<Eigen::Index>(dim_), -1.0)),
      upper_(Eigen::VectorXd::Constant(static_cast<Eigen::Index>(dim_), 1.0)) {
  Eigen::VectorXd w(static_cast<Eigen::Index>(targets_.size()));
  for (std::size_t i = 0; i < targets_.size(); ++i)
    w[static_cast<Eigen::Index>(i)] = targets_[i].weight;
  weights_ = w / w.sum();
}

Problem::Problem(std::vector<Target> targets, Eigen::VectorXd lower, Eigen::VectorXd upper)
    : Problem(std::move(targets)) {
  const auto k = static_cast<Eigen::Index>(dim_);
  if (lower.size() != k || upper.size() != k)
    throw InputError("optimizer: bounds must have " + std::to_string(dim_) +
                     " components (one per factor), got " + std::to_string(lower.size()) + " and " +
                     std::to_string(upper.size()));
  for (Eigen::Index j = 0; j < k; ++j) {
    if (!std::isfinite(lower[j]) || !std::isfinite(upper[j]) || !(lower[j] < upper[j]))
      throw InputError("optimizer: factor " + std::to_string(j) +
                       " needs finite bounds with lower < upper, got [" + fmt_g(lower[j]) + ", " +
                       fmt_g(upper[j]) + "]");
  }
  lower_ = std::move(lower);
  upper_ = std::move(upper);
}

bool Problem::has_hessian() const {
  for (const Target& t : targets_)
    if (!t.model->has_hessian()) return false;
  return true;
}

bool Problem::contains(const Eigen::VectorXd& x) const {
  return x.size() == lower_.size() && (x.array() >= lower_.array()).all() &&
         (x.array() <= upper_.array()).all();
}

void Problem::check_point(const Eigen::VectorXd& x) const {
  DEMCAL_ASSERT(x.size() == static_cast<Eigen::Index>(dim_), "point of the wrong dimension");
}

Eigen::VectorXd Problem::residuals(const Eigen::VectorXd& x) const {
  check_point(x);
  Eigen::VectorXd r(static_cast<Eigen::Index>(targets_.size()));
  for (std::size_t i = 0; i < targets_.size(); ++i) {
    const Target& t = targets_[i];
    r[static_cast<Eigen::Index>(i)] = (t.measured - t.model->value(x)) / t.measured;
  }
  return r;
}

double Problem::objective(const Eigen::VectorXd& x, ObjectiveKind kind) const {
  const Eigen::VectorXd r = residuals(x);
  switch (kind) {
  case ObjectiveKind::absolute_relative:
    return weights_.dot(r.cwiseAbs());
  case ObjectiveKind::squared_relative:
    return weights_.dot(r.cwiseAbs2());
  }
  DEMCAL_ASSERT(false, "unhandled ObjectiveKind");
  return 0.0;
}

double Problem::error_measure(const Eigen::VectorXd& x, ObjectiveKind kind) const {
  const double f = objective(x, kind);
  return kind == ObjectiveKind::squared_relative ? std::sqrt(f) : f;
}

Eigen::VectorXd Problem::squared_gradient(const Eigen::VectorXd& x) const {
  check_point(x);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(dim_));
  for (std::size_t i = 0; i < targets_.size(); ++i) {
    const Target& t = targets_[i];
    const double w = weights_[static_cast<Eigen::Index>(i)];
    const double e2 = t.measured * t.measured;
    // d/dx w r^2 = 2 w r dr/dx with r = (E - m)/E, dr/dx = -g/E.
    g += (2.0 * w * (t.model->value(x) - t.measured) / e2) * t.model->gradient(x);
  }
  return g;
}

Eigen::MatrixXd Problem::squared_hessian(const Eigen::VectorXd& x) const {
  check_point(x);
  DEMCAL_ASSERT(has_hessian(), "squared_hessian() needs every model to provide a Hessian");
  const auto k = static_cast<Eigen::Index>(dim_);
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(k, k);
  for (std::size_t i = 0; i < targets_.size(); ++i) {
    const Target& t = targets_[i];
    const double w = weights_[static_cast<Eigen::Index>(i)];
    const double e2 = t.measured * t.measured;
    const Eigen::VectorXd g = t.model->gradient(x);
    // H = sum 2 w_i / E_i^2 (g_i g_i^T + (m_i - E_i) H_i)  (docs/optimizer.md, Eq. O3).
    h += (2.0 * w / e2) *
         (g * g.transpose() + (t.model->value(x) - t.measured) * t.model->hessian(x));
  }
  return h;
}

Eigen::MatrixXd Problem::weighted_jacobian(const Eigen::VectorXd& x) const {
  check_point(x);
  Eigen::MatrixXd j(static_cast<Eigen::Index>(targets_.size()), static_cast<Eigen::Index>(dim_));
  for (std::size_t i = 0; i < targets_.size(); ++i) {
    const Target& t = targets_[i];
    const auto row = static_cast<Eigen::Index>(i);
    j.row(row) = (-std::sqrt(weights_[row]) / t.measured) * t.model->gradient(x).transpose();
  }
  return j;
}

std::vector<TargetError> Problem::target_errors(const Eigen::VectorXd& x) const {
  check_point(x);
  std::vector<TargetError> out;
  out.reserve(targets_.size());
  for (const Target& t : targets_) {
    const double m = t.model->value(x);
    out.push_back({t.name, t.measured, m, 100.0 * std::abs((t.measured - m) / t.measured)});
  }
  return out;
}

} // namespace demcal::optimizer
