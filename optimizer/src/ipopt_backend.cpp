// Ipopt 3.11 backend: a Formulation exposed as a TNLP with dense first and second derivatives.
// The problems are small (k <= a few tens of factors), so dense storage costs nothing and keeps the
// sparsity bookkeeping trivial.
#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <cmath>
#include <exception>
#include <string>
#include <vector>

#include "backends.hpp"
#include "demcal/util/error.hpp"

namespace demcal::optimizer::detail {

namespace {

using Ipopt::Index;
using Ipopt::Number;

/// Ipopt reads any bound at or beyond +-1e19 (nlp_*_bound_inf) as absent.
constexpr Number kIpoptInfinity = 1e20;

Number ipopt_bound(double b) {
  if (std::isinf(b)) return b > 0 ? kIpoptInfinity : -kIpoptInfinity;
  return b;
}

const char* status_name(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
  case Ipopt::Solve_Succeeded:
    return "Solve_Succeeded";
  case Ipopt::Solved_To_Acceptable_Level:
    return "Solved_To_Acceptable_Level";
  case Ipopt::Infeasible_Problem_Detected:
    return "Infeasible_Problem_Detected";
  case Ipopt::Search_Direction_Becomes_Too_Small:
    return "Search_Direction_Becomes_Too_Small";
  case Ipopt::Diverging_Iterates:
    return "Diverging_Iterates";
  case Ipopt::User_Requested_Stop:
    return "User_Requested_Stop";
  case Ipopt::Feasible_Point_Found:
    return "Feasible_Point_Found";
  case Ipopt::Maximum_Iterations_Exceeded:
    return "Maximum_Iterations_Exceeded";
  case Ipopt::Restoration_Failed:
    return "Restoration_Failed";
  case Ipopt::Error_In_Step_Computation:
    return "Error_In_Step_Computation";
  case Ipopt::Maximum_CpuTime_Exceeded:
    return "Maximum_CpuTime_Exceeded";
  case Ipopt::Not_Enough_Degrees_Of_Freedom:
    return "Not_Enough_Degrees_Of_Freedom";
  case Ipopt::Invalid_Problem_Definition:
    return "Invalid_Problem_Definition";
  case Ipopt::Invalid_Option:
    return "Invalid_Option";
  case Ipopt::Invalid_Number_Detected:
    return "Invalid_Number_Detected";
  case Ipopt::Unrecoverable_Exception:
    return "Unrecoverable_Exception";
  case Ipopt::NonIpopt_Exception_Thrown:
    return "NonIpopt_Exception_Thrown";
  case Ipopt::Insufficient_Memory:
    return "Insufficient_Memory";
  case Ipopt::Internal_Error:
    return "Internal_Error";
  }
  return "unknown Ipopt status";
}

/// Normal ends: converged, converged loosely, or stopped at a point that is still a valid iterate
/// (tiny step: the usual end on a degenerate minimiser manifold; iteration limit).
bool usable_status(Ipopt::ApplicationReturnStatus s) {
  return s == Ipopt::Solve_Succeeded || s == Ipopt::Solved_To_Acceptable_Level ||
         s == Ipopt::Search_Direction_Becomes_Too_Small || s == Ipopt::Feasible_Point_Found ||
         s == Ipopt::Maximum_Iterations_Exceeded;
}

/// min phi(z) s.t. c(z) <= 0 (g_l = -inf, g_u = 0), lower <= z <= upper.
/// Every method catches everything: an exception must not unwind through Ipopt's C++ frames
/// (Ipopt would swallow it as NonIpopt_Exception_Thrown and lose its type). The first one is kept,
/// every later call fails fast, and intermediate_callback ends the run at the next iteration.
class FormulationTnlp final : public Ipopt::TNLP {
public:
  FormulationTnlp(const Formulation& form, const Eigen::VectorXd& z0)
      : form_(form), z0_(z0), n_(static_cast<Index>(form.n())), m_(static_cast<Index>(form.m())) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = n_;
    m = m_;
    nnz_jac_g = n_ * m_;           // dense m x n
    nnz_h_lag = n_ * (n_ + 1) / 2; // dense lower triangle
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                       Number* g_u) override {
    return guarded([&] {
      DEMCAL_ASSERT(n == n_ && m == m_, "Ipopt asked for bounds of another size");
      for (Index i = 0; i < n; ++i) {
        x_l[i] = ipopt_bound(form_.lower()[i]);
        x_u[i] = ipopt_bound(form_.upper()[i]);
      }
      for (Index j = 0; j < m; ++j) {
        g_l[j] = -kIpoptInfinity;
        g_u[j] = 0.0;
      }
    });
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number*, Number*, Index,
                          bool init_lambda, Number*) override {
    return guarded([&] {
      // Only the primal start is ours; Ipopt initialises the multipliers itself (its defaults).
      DEMCAL_ASSERT(init_x && !init_z && !init_lambda, "Ipopt asked for a warm start");
      for (Index i = 0; i < n; ++i)
        x[i] = z0_[i];
    });
  }

  bool eval_f(Index n, const Number* x, bool, Number& obj_value) override {
    return guarded([&] {
      ++evaluations_;
      obj_value = form_.objective(point(n, x), nullptr);
    });
  }

  bool eval_grad_f(Index n, const Number* x, bool, Number* grad_f) override {
    return guarded([&] { form_.objective(point(n, x), grad_f); });
  }

  bool eval_g(Index n, const Number* x, bool, Index, Number* g) override {
    return guarded([&] { form_.constraints(point(n, x), g, nullptr); });
  }

  bool eval_jac_g(Index n, const Number* x, bool, Index, Index, Index* iRow, Index* jCol,
                  Number* values) override {
    return guarded([&] {
      if (values == nullptr) {
        for (Index j = 0, e = 0; j < m_; ++j)
          for (Index i = 0; i < n_; ++i, ++e) {
            iRow[e] = j;
            jCol[e] = i;
          }
        return;
      }
      // Formulation writes row-major m x n, exactly the element order declared above.
      std::vector<double> scratch(static_cast<std::size_t>(m_));
      form_.constraints(point(n, x), scratch.data(), values);
    });
  }

  bool eval_h(Index n, const Number* x, bool, Number obj_factor, Index, const Number* lambda, bool,
              Index, Index* iRow, Index* jCol, Number* values) override {
    return guarded([&] {
      if (values == nullptr) {
        for (Index i = 0, e = 0; i < n_; ++i)
          for (Index j = 0; j <= i; ++j, ++e) {
            iRow[e] = i;
            jCol[e] = j;
          }
        return;
      }
      const Eigen::MatrixXd h = form_.lagrangian_hessian(point(n, x), obj_factor, lambda);
      for (Index i = 0, e = 0; i < n_; ++i)
        for (Index j = 0; j <= i; ++j, ++e)
          values[e] = h(i, j);
    });
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*,
                         const Number*, Index, const Number*, const Number*, Number obj_value,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    guarded([&] {
      final_z_ = Eigen::Map<const Eigen::VectorXd>(x, n);
      final_f_ = obj_value;
    });
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number, Number, Number,
                             Number, Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = static_cast<std::size_t>(iter);
    return !error_; // false makes Ipopt end with User_Requested_Stop
  }

  std::exception_ptr error() const { return error_; }
  const Eigen::VectorXd& final_z() const { return final_z_; }
  double final_f() const { return final_f_; }
  std::size_t evaluations() const { return evaluations_; }
  std::size_t iterations() const { return iterations_; }

private:
  template <class F> bool guarded(F&& body) {
    if (error_) return false;
    try {
      body();
      return true;
    } catch (...) {
      error_ = std::current_exception();
      return false;
    }
  }

  const Eigen::VectorXd& point(Index n, const Number* x) {
    DEMCAL_ASSERT(n == n_, "Ipopt passed a point of another size");
    scratch_z_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    return scratch_z_;
  }

  const Formulation& form_;
  Eigen::VectorXd z0_;
  Index n_;
  Index m_;
  Eigen::VectorXd scratch_z_;
  Eigen::VectorXd final_z_;
  double final_f_ = 0.0;
  std::exception_ptr error_;
  std::size_t evaluations_ = 0;
  std::size_t iterations_ = 0;
};

} // namespace

struct IpoptRunner::Impl {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
};

IpoptRunner::IpoptRunner(const RunSettings& settings) : impl_(std::make_unique<Impl>()) {
  // No console journal at all: a library must not write to stdout. print_level 0 and sb (skip the
  // banner) are set as well so that an output file opened later stays quiet too.
  impl_->app = new Ipopt::IpoptApplication(/*create_console_out=*/false);
  Ipopt::SmartPtr<Ipopt::OptionsList> opts = impl_->app->Options();
  bool ok = opts->SetIntegerValue("print_level", 0) && opts->SetStringValue("sb", "yes") &&
            opts->SetNumericValue("tol", settings.kkt_tolerance) &&
            // A tenth of the acceptance threshold, so that a converged point passes the
            // feasibility check of solve() (e <= tol + constraint_tolerance) with margin.
            opts->SetNumericValue("constr_viol_tol", 0.1 * settings.constraint_tolerance) &&
            opts->SetIntegerValue("max_iter", settings.max_evaluations) &&
            // By default Ipopt relaxes every bound, the constraint bound g_u = 0 included, by
            // 1e-8 relative; that would let the in-tolerance constraint be exceeded by 1e-8,
            // more than constraint_tolerance. The factor box is a hard limit as well (a
            // surrogate is not valid outside its design).
            opts->SetNumericValue("bound_relax_factor", 0.0) &&
            opts->SetStringValue("honor_original_bounds", "yes");
  DEMCAL_ASSERT(ok, "Ipopt rejected an option");
  // "" skips reading an ipopt.opt file from the working directory, which would otherwise let a
  // stray file change the solver's behaviour.
  const Ipopt::ApplicationReturnStatus init = impl_->app->Initialize("");
  DEMCAL_ASSERT(init == Ipopt::Solve_Succeeded,
                std::string("Ipopt initialisation failed: ") + status_name(init));
}

IpoptRunner::~IpoptRunner() = default;

RunResult IpoptRunner::run(const Formulation& form, const Eigen::VectorXd& z0) {
  DEMCAL_ASSERT(z0.size() == static_cast<Eigen::Index>(form.n()), "start of the wrong dimension");
  DEMCAL_ASSERT(form.smooth(), "Ipopt given a non-smooth objective");
  const bool ok = impl_->app->Options()->SetStringValue(
      "hessian_approximation", form.has_hessian() ? "exact" : "limited-memory");
  DEMCAL_ASSERT(ok, "Ipopt rejected hessian_approximation");

  auto* raw = new FormulationTnlp(form, z0);
  const Ipopt::SmartPtr<Ipopt::TNLP> tnlp = raw; // owns raw
  const Ipopt::ApplicationReturnStatus status = impl_->app->OptimizeTNLP(tnlp);
  if (raw->error()) std::rethrow_exception(raw->error());

  RunResult out;
  out.status = status_name(status);
  out.evaluations = raw->evaluations();
  out.iterations = raw->iterations();
  if (raw->final_z().size() == z0.size()) {
    out.z = raw->final_z();
    out.f = raw->final_f();
    out.usable = usable_status(status) && std::isfinite(out.f) && out.z.allFinite();
  } else {
    out.z = z0; // Ipopt stopped before producing an iterate
    out.f = HUGE_VAL;
  }
  out.hit_limit = status == Ipopt::Maximum_Iterations_Exceeded;
  return out;
}

} // namespace demcal::optimizer::detail
