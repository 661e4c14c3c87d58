#pragma once
// Internal: one solver run on a Formulation. The backends own everything solver-specific (NLopt
// and Ipopt headers stay in their .cpp files) and honour one rule: no exception crosses a C or
// Ipopt callback. A model exception is caught in the callback, the solver is stopped, and the
// exception is rethrown from the run function once the solver has returned.
#include <Eigen/Core>
#include <cstddef>
#include <memory>
#include <string>

#include "formulation.hpp"

namespace demcal::optimizer::detail {

struct RunSettings {
  double x_tolerance = 1e-10;
  double f_tolerance = 1e-15;
  double kkt_tolerance = 1e-10;
  double constraint_tolerance = 1e-9;
  int max_evaluations = 20000;
};

struct RunResult {
  Eigen::VectorXd z;      ///< final point (the start when the solver produced nothing)
  double f = 0.0;         ///< phi(z) as reported by the solver
  bool usable = false;    ///< ended normally (converged or stopped by a limit) with finite f
  bool hit_limit = false; ///< stopped by max_evaluations rather than by convergence
  std::string status;     ///< the solver's own name for how it ended
  std::size_t evaluations = 0;
  std::size_t iterations = 0;
};

enum class NloptMethod { cobyla, bobyqa, slsqp, direct_l, crs2 };

/// One NLopt run. crs2 draws from NLopt's global generator, which is reseeded with rng_seed
/// immediately before the run so that the result depends on rng_seed only.
RunResult run_nlopt(const Formulation& form, NloptMethod method, const Eigen::VectorXd& z0,
                    const RunSettings& settings, unsigned long rng_seed);

/// Ipopt runs sharing one IpoptApplication (registering Ipopt's options is the costly part of a
/// small solve). Exact Hessian when the formulation has one, limited-memory BFGS otherwise.
class IpoptRunner {
public:
  explicit IpoptRunner(const RunSettings& settings);
  ~IpoptRunner();
  IpoptRunner(const IpoptRunner&) = delete;
  IpoptRunner& operator=(const IpoptRunner&) = delete;

  RunResult run(const Formulation& form, const Eigen::VectorXd& z0);

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace demcal::optimizer::detail
