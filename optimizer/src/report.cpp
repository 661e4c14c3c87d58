// Text reports of a Summary (Ceres-style BriefReport / FullReport).
#include <string>

#include "demcal/optimizer/solver.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::optimizer {

const char* to_string(Status status) {
  switch (status) {
  case Status::in_tolerance:
    return "in_tolerance";
  case Status::tolerance_not_reached:
    return "tolerance_not_reached";
  case Status::failed:
    return "failed";
  }
  DEMCAL_ASSERT(false, "unhandled Status");
  return "";
}

namespace {

std::string vec(const Eigen::VectorXd& v) {
  std::string s = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i)
    s += (i ? ", " : "") + fmt_g(v[i], 8);
  return s + "]";
}

} // namespace

std::string Summary::brief_report() const {
  return std::string(to_string(status)) + ": " + algorithm + " (" + to_string(objective_kind) +
         " objective) " + fmt_g(objective, 8) + ", error " + fmt_g(100.0 * error, 6) +
         "% (tolerance " + fmt_g(100.0 * tolerance, 6) + "%), " + std::to_string(starts.size()) +
         " start(s), " + std::to_string(evaluations) + " evaluations";
}

std::string Summary::full_report() const {
  std::string s = brief_report() + "\n" + message + "\n";
  s += "optimum x = " + vec(x) + "\n";
  s += "minimiser x_min = " + vec(x_min) + ", objective " + fmt_g(min_objective, 8) + "\n";
  s += "targets (Eq. 18 error):\n";
  for (const TargetError& t : targets)
    s += "  " + t.name + ": measured " + fmt_g(t.measured, 8) + ", predicted " +
         fmt_g(t.predicted, 8) + ", error " + fmt_g(t.error_percent, 6) + "%\n";
  if (!intervals.empty()) {
    s += "factor intervals over the in-tolerance set:\n";
    for (std::size_t j = 0; j < intervals.size(); ++j)
      s += "  x" + std::to_string(j) + ": [" + fmt_g(intervals[j].lower, 8) + ", " +
           fmt_g(intervals[j].upper, 8) + "]" + (intervals[j].converged ? "" : " (inner bound)") +
           "\n";
  }
  s += "directions (singular value, vector):\n";
  for (const Direction& d : directions)
    s += "  " + fmt_g(d.singular_value, 6) + " " + vec(d.vector) +
         (d.unconstrained ? " unconstrained" : "") + "\n";
  s += "starts:\n";
  for (const StartResult& r : starts)
    s += "  " + vec(r.start) + " -> " + vec(r.x) + " objective " + fmt_g(r.objective, 8) + " (" +
         r.solver_status + (r.usable ? "" : ", not usable") + ")\n";
  return s;
}

} // namespace demcal::optimizer
