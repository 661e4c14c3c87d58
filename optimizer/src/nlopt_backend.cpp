// NLopt backend (C API, nlopt.h). Algorithms: COBYLA, BOBYQA, SLSQP, DIRECT-L, CRS2-LM.
#include <cmath>
#include <exception>
#include <memory>
#include <nlopt.h>
#include <string>
#include <type_traits>
#include <vector>

#include "backends.hpp"
#include "demcal/util/error.hpp"

namespace demcal::optimizer::detail {

namespace {

struct OptDeleter {
  void operator()(nlopt_opt opt) const { nlopt_destroy(opt); }
};
using OptPtr = std::unique_ptr<std::remove_pointer_t<nlopt_opt>, OptDeleter>;

/// State shared with the C callbacks through their void* argument.
struct Context {
  const Formulation* form = nullptr;
  nlopt_opt opt = nullptr;
  std::exception_ptr error;
  std::size_t evaluations = 0;
  Eigen::VectorXd z; // scratch copy of the C array, so Formulation works on Eigen vectors
};

/// Records the exception in flight and asks NLopt to stop at its next check. The value returned
/// to NLopt afterwards is +inf, which no algorithm accepts as an improvement.
void capture(Context& ctx) {
  if (!ctx.error) ctx.error = std::current_exception();
  nlopt_force_stop(ctx.opt);
}

double objective_cb(unsigned n, const double* x, double* grad, void* data) {
  auto& ctx = *static_cast<Context*>(data);
  if (ctx.error) return HUGE_VAL; // already stopping; do not call the model again
  try {
    ++ctx.evaluations;
    ctx.z = Eigen::Map<const Eigen::VectorXd>(x, static_cast<Eigen::Index>(n));
    return ctx.form->objective(ctx.z, grad);
  } catch (...) {
    capture(ctx);
    return HUGE_VAL;
  }
}

void constraints_cb(unsigned m, double* result, unsigned n, const double* x, double* grad,
                    void* data) {
  auto& ctx = *static_cast<Context*>(data);
  auto fail = [&] {
    for (unsigned i = 0; i < m; ++i)
      result[i] = HUGE_VAL;
  };
  if (ctx.error) return fail();
  try {
    ctx.z = Eigen::Map<const Eigen::VectorXd>(x, static_cast<Eigen::Index>(n));
    ctx.form->constraints(ctx.z, result, grad);
  } catch (...) {
    capture(ctx);
    fail();
  }
}

nlopt_algorithm to_nlopt(NloptMethod method) {
  switch (method) {
  case NloptMethod::cobyla:
    return NLOPT_LN_COBYLA;
  case NloptMethod::bobyqa:
    return NLOPT_LN_BOBYQA;
  case NloptMethod::slsqp:
    return NLOPT_LD_SLSQP;
  case NloptMethod::direct_l:
    return NLOPT_GN_DIRECT_L;
  case NloptMethod::crs2:
    return NLOPT_GN_CRS2_LM;
  }
  DEMCAL_ASSERT(false, "unhandled NLopt method");
  return NLOPT_LN_COBYLA;
}

bool uses_gradient(NloptMethod method) {
  return method == NloptMethod::slsqp;
}
bool supports_constraints(NloptMethod method) {
  return method == NloptMethod::cobyla || method == NloptMethod::slsqp;
}

void check(nlopt_result r, const char* what) {
  DEMCAL_ASSERT(r > 0, std::string("NLopt rejected ") + what + ": " + nlopt_result_to_string(r));
}

} // namespace

RunResult run_nlopt(const Formulation& form, NloptMethod method, const Eigen::VectorXd& z0,
                    const RunSettings& settings, unsigned long rng_seed) {
  DEMCAL_ASSERT(z0.size() == static_cast<Eigen::Index>(form.n()), "start of the wrong dimension");
  DEMCAL_ASSERT(!uses_gradient(method) || form.smooth(),
                "gradient method on a non-smooth objective");
  DEMCAL_ASSERT(form.m() == 0 || supports_constraints(method),
                "NLopt method without nonlinear constraints given a constrained problem");
  const auto n = static_cast<unsigned>(form.n());
  OptPtr opt(nlopt_create(to_nlopt(method), n));
  DEMCAL_ASSERT(opt != nullptr, "nlopt_create failed");

  Context ctx;
  ctx.form = &form;
  ctx.opt = opt.get();
  check(nlopt_set_lower_bounds(opt.get(), form.lower().data()), "the lower bounds");
  check(nlopt_set_upper_bounds(opt.get(), form.upper().data()), "the upper bounds");
  check(nlopt_set_min_objective(opt.get(), objective_cb, &ctx), "the objective");
  if (form.m() > 0) {
    // A tenth of the acceptance threshold of solve(), as for Ipopt's constr_viol_tol.
    const std::vector<double> tol(form.m(), 0.1 * settings.constraint_tolerance);
    check(nlopt_add_inequality_mconstraint(opt.get(), static_cast<unsigned>(form.m()),
                                           constraints_cb, &ctx, tol.data()),
          "the constraints");
  }
  check(nlopt_set_xtol_rel(opt.get(), settings.x_tolerance), "xtol_rel");
  check(nlopt_set_xtol_abs1(opt.get(), settings.x_tolerance), "xtol_abs");
  check(nlopt_set_ftol_abs(opt.get(), settings.f_tolerance), "ftol_abs");
  check(nlopt_set_maxeval(opt.get(), settings.max_evaluations), "maxeval");
  // CRS2 is the only stochastic method here; its generator is NLopt's global one, so reseeding
  // right before the run makes the run a function of the seed (not thread-safe across
  // concurrent CRS2 runs, which demcal does not do).
  if (method == NloptMethod::crs2) nlopt_srand(rng_seed);

  std::vector<double> z(z0.data(), z0.data() + z0.size());
  double f = HUGE_VAL;
  const nlopt_result r = nlopt_optimize(opt.get(), z.data(), &f);
  if (ctx.error) std::rethrow_exception(ctx.error);

  RunResult out;
  out.z = Eigen::Map<const Eigen::VectorXd>(z.data(), z0.size());
  out.f = f;
  out.status = nlopt_result_to_string(r);
  // Positive codes are normal ends (a tolerance or a limit). ROUNDOFF_LIMITED means the
  // algorithm could not make progress at machine precision, which for these well-scaled problems
  // is convergence; the point is still checked by the caller.
  out.usable = (r > 0 || r == NLOPT_ROUNDOFF_LIMITED) && std::isfinite(f) && out.z.allFinite();
  out.hit_limit = r == NLOPT_MAXEVAL_REACHED;
  out.evaluations = ctx.evaluations;
  out.iterations = ctx.evaluations; // NLopt exposes no iteration count
  return out;
}

} // namespace demcal::optimizer::detail
