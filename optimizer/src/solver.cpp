// solve(): the four stages described in solver.hpp and docs/optimizer.md.
#include "demcal/optimizer/solver.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "backends.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "formulation.hpp"

namespace demcal::optimizer {

namespace {

using detail::Formulation;
using detail::NloptMethod;
using detail::RunResult;

enum class Algorithm { cobyla, bobyqa, slsqp, direct, crs2, ipopt };

Algorithm parse_algorithm(const std::string& name) {
  const auto& names = algorithm_names();
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<Algorithm>(i);
  std::string allowed;
  for (const std::string& n : names)
    allowed += (allowed.empty() ? "" : ", ") + n;
  throw InputError("unknown optimizer algorithm '" + name + "'; allowed: " + allowed);
}

/// Uniform double in [0, 1) from the top 53 bits of one 64-bit draw. Spelled out because the
/// mapping inside std::uniform_real_distribution is implementation-defined: with it the same seed
/// would give different starts on another standard library.
double uniform01(std::mt19937_64& gen) {
  return static_cast<double>(gen() >> 11) * 0x1.0p-53;
}

/// Appends x unless an equal point (to 1e-12 in every coordinate) is already there.
void append_unique(std::vector<Eigen::VectorXd>& points, const Eigen::VectorXd& x) {
  for (const Eigen::VectorXd& p : points)
    if ((p - x).lpNorm<Eigen::Infinity>() <= 1e-12) return;
  points.push_back(x);
}

/// Right singular vectors of the weighted relative Jacobian (O8). For fewer targets than factors
/// the missing singular values are exactly zero: those directions do not change any residual to
/// first order.
std::vector<Direction> directions_at(const Problem& p, const Eigen::VectorXd& x, double tol) {
  const Eigen::MatrixXd j = p.weighted_jacobian(x);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(j, Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();
  const Eigen::MatrixXd& v = svd.matrixV();
  const Eigen::VectorXd width = p.upper() - p.lower();
  std::vector<Direction> out;
  for (Eigen::Index c = 0; c < v.cols(); ++c) {
    Direction d;
    d.vector = v.col(c);
    // A singular vector is defined up to sign; fix it so that reports are reproducible: the
    // largest-magnitude component is positive, the first one when magnitudes tie to rounding
    // (e.g. (1, -1)/sqrt(2)), so that one ulp of noise cannot flip the choice.
    const double biggest = d.vector.cwiseAbs().maxCoeff();
    Eigen::Index lead = 0;
    while (std::abs(d.vector[lead]) < biggest * (1.0 - 1e-9))
      ++lead;
    if (d.vector[lead] < 0.0) d.vector = -d.vector;
    d.singular_value = c < sv.size() ? sv[c] : 0.0;
    // Range of the combination v.x over the box, max - min = sum_j |v_j| (upper_j - lower_j):
    // sigma times it bounds the first-order error change this combination can cause.
    const double span = d.vector.cwiseAbs().dot(width);
    d.unconstrained = d.singular_value * span <= tol;
    out.push_back(std::move(d));
  }
  return out;
}

class Calibration {
public:
  Calibration(const Problem& problem, const Options& options)
      : p_(problem), o_(options), alg_(parse_algorithm(options.algorithm)),
        kind_(options.objective) {
    settings_.x_tolerance = o_.x_tolerance;
    settings_.f_tolerance = o_.f_tolerance;
    settings_.kkt_tolerance = o_.kkt_tolerance;
    settings_.constraint_tolerance = o_.constraint_tolerance;
    settings_.max_evaluations = o_.max_evaluations;
    const auto k = static_cast<Eigen::Index>(p_.dim());
    centre_ = o_.centre ? *o_.centre : Eigen::VectorXd::Zero(k);
    if (alg_ == Algorithm::ipopt) ipopt_ = std::make_unique<detail::IpoptRunner>(settings_);
  }

  Summary execute() {
    s_.algorithm = o_.algorithm;
    s_.objective_kind = kind_;
    s_.tolerance = o_.tolerance;

    minimise_all();
    const StartResult* best = nullptr;
    for (const StartResult& r : s_.starts)
      if (r.usable && (best == nullptr || r.objective < best->objective)) best = &r;
    if (best == nullptr) return failed();

    s_.x_min = best->x;
    s_.min_objective = best->objective;
    const double e_min = p_.error_measure(s_.x_min, kind_);
    if (e_min <= o_.tolerance) {
      s_.status = Status::in_tolerance;
      s_.x = nearest_centre();
      if (o_.compute_intervals) intervals();
      s_.message = "smallest error " + fmt_g(100.0 * e_min, 4) + "% is within the tolerance " +
                   fmt_g(100.0 * o_.tolerance, 4) +
                   "%; reported the in-tolerance point nearest the centre (distance " +
                   fmt_g((s_.x - centre_).norm(), 6) + ")";
    } else {
      s_.status = Status::tolerance_not_reached;
      s_.x = s_.x_min;
      s_.message = "tolerance not reached: smallest error " + fmt_g(100.0 * e_min, 4) +
                   "% exceeds " + fmt_g(100.0 * o_.tolerance, 4) +
                   "%; reported the minimiser of the objective";
    }
    finish_at(s_.x);
    return std::move(s_);
  }

private:
  bool feasible(const Eigen::VectorXd& x) const {
    return p_.contains(x) && p_.error_measure(x, kind_) <= o_.tolerance + o_.constraint_tolerance;
  }

  void account(const RunResult& r) {
    s_.evaluations += r.evaluations;
    s_.iterations += r.iterations;
    if (r.hit_limit) ++limited_runs_;
  }

  /// Stage 1: the starts, then one minimisation from each.
  void minimise_all() {
    const auto k = static_cast<Eigen::Index>(p_.dim());
    std::mt19937_64 gen(o_.seed);
    // A second stream for CRS2, so that the start points do not depend on the algorithm.
    std::mt19937_64 crs2_gen(o_.seed ^ 0x9E3779B97F4A7C15ULL);
    // DIRECT-L is deterministic and ignores its start: more runs would repeat the first.
    const int runs = alg_ == Algorithm::direct ? 1 : o_.multistart;
    for (int i = 0; i < runs; ++i) {
      Eigen::VectorXd start(k);
      if (i == 0) {
        start = o_.x0 ? *o_.x0 : centre_.cwiseMax(p_.lower()).cwiseMin(p_.upper());
      } else {
        for (Eigen::Index j = 0; j < k; ++j)
          start[j] = p_.lower()[j] + uniform01(gen) * (p_.upper()[j] - p_.lower()[j]);
      }
      s_.starts.push_back(minimise_from(start, static_cast<unsigned long>(crs2_gen())));
    }
  }

  StartResult minimise_from(const Eigen::VectorXd& start, unsigned long rng_seed) {
    StartResult out;
    out.start = start;
    // The solvers that take constraints get the smooth forms (O3, O7): gradient methods need
    // them, and COBYLA's linear models stall on the kinks of |r_i| when several targets compete.
    // BOBYQA (bounds only) and the global searches take the objective as it is.
    const Formulation smooth = Formulation::minimise_error(p_, kind_, /*epigraph=*/true);
    RunResult r;
    switch (alg_) {
    case Algorithm::cobyla:
      r = run_nlopt(smooth, NloptMethod::cobyla, smooth.lift(start), settings_, rng_seed);
      out.x = smooth.factors(r.z);
      break;
    case Algorithm::bobyqa: {
      const Formulation direct = Formulation::minimise_error(p_, kind_, /*epigraph=*/false);
      r = run_nlopt(direct, NloptMethod::bobyqa, direct.lift(start), settings_, rng_seed);
      out.x = direct.factors(r.z);
      break;
    }
    case Algorithm::slsqp:
      r = run_nlopt(smooth, NloptMethod::slsqp, smooth.lift(start), settings_, rng_seed);
      out.x = smooth.factors(r.z);
      break;
    case Algorithm::ipopt:
      r = ipopt_->run(smooth, smooth.lift(start));
      out.x = smooth.factors(r.z);
      break;
    case Algorithm::direct:
    case Algorithm::crs2: {
      // A global search locates the basin; it converges slowly at the end, so SLSQP polishes the
      // result to the local tolerances.
      const Formulation global = Formulation::minimise_error(p_, kind_, /*epigraph=*/false);
      const auto method = alg_ == Algorithm::direct ? NloptMethod::direct_l : NloptMethod::crs2;
      RunResult g = run_nlopt(global, method, global.lift(start), settings_, rng_seed);
      g.hit_limit = false; // a global search always ends on its evaluation budget
      account(g);
      const Eigen::VectorXd xg = global.factors(g.z);
      r = run_nlopt(smooth, NloptMethod::slsqp, smooth.lift(xg), settings_, rng_seed);
      const Eigen::VectorXd xp = smooth.factors(r.z);
      const bool take_polish = r.usable && p_.objective(xp, kind_) <= p_.objective(xg, kind_);
      out.x = take_polish ? xp : xg;
      r.status = g.status + ", polish " + r.status;
      r.usable = take_polish || g.usable;
      break;
    }
    }
    account(r);
    out.objective = p_.objective(out.x, kind_);
    out.solver_status = r.status;
    out.usable = r.usable && std::isfinite(out.objective);
    return out;
  }

  /// One constrained sub-problem (stages 2 and 3) with the solver family of the chosen
  /// algorithm: Ipopt for "ipopt", COBYLA for "cobyla" (stays derivative-free), SLSQP otherwise
  /// (BOBYQA, DIRECT and CRS2 take bounds only).
  RunResult constrained(const Formulation& f, const Eigen::VectorXd& x0) {
    RunResult r;
    if (alg_ == Algorithm::ipopt)
      r = ipopt_->run(f, f.lift(x0));
    else
      r = run_nlopt(f, alg_ == Algorithm::cobyla ? NloptMethod::cobyla : NloptMethod::slsqp,
                    f.lift(x0), settings_, 0);
    account(r);
    return r;
  }

  /// The in-tolerance end points of stage 1, x_min first: the starts of the sub-problems, so that
  /// on a non-convex in-tolerance set every basin found by the multistart is searched.
  std::vector<Eigen::VectorXd> feasible_seeds() const {
    std::vector<Eigen::VectorXd> seeds{s_.x_min};
    for (const StartResult& r : s_.starts)
      if (r.usable && feasible(r.x)) append_unique(seeds, r.x);
    return seeds;
  }

  /// Stage 2 (O5): min ||x - c||^2 subject to error(x) <= tol. Every candidate is verified
  /// against the tolerance here; x_min is feasible, so a feasible answer always exists.
  Eigen::VectorXd nearest_centre() {
    const Formulation f = Formulation::nearest_centre(p_, kind_, o_.tolerance, centre_);
    std::vector<Eigen::VectorXd> seeds{centre_.cwiseMax(p_.lower()).cwiseMin(p_.upper())};
    for (const Eigen::VectorXd& x : feasible_seeds())
      append_unique(seeds, x);
    Eigen::VectorXd best;
    double best_d = std::numeric_limits<double>::infinity();
    auto consider = [&](const Eigen::VectorXd& x) {
      const double d = (x - centre_).squaredNorm();
      if (d < best_d && feasible(x)) {
        best = x;
        best_d = d;
      }
    };
    for (const Eigen::VectorXd& seed : seeds) {
      consider(seed);
      const RunResult r = constrained(f, seed);
      if (r.usable) consider(f.factors(r.z));
    }
    DEMCAL_ASSERT(best.size() > 0, "x_min is in tolerance, so a feasible point must exist");
    return best;
  }

  /// Stage 3 (O6): [min x_j, max x_j] over the in-tolerance set, from the reported optimum and the
  /// other in-tolerance points.
  void intervals() {
    std::vector<Eigen::VectorXd> seeds{s_.x};
    for (const Eigen::VectorXd& x : feasible_seeds())
      append_unique(seeds, x);
    for (std::size_t j = 0; j < p_.dim(); ++j) {
      const auto jj = static_cast<Eigen::Index>(j);
      FactorInterval iv{s_.x[jj], s_.x[jj], false};
      for (const Eigen::VectorXd& seed : seeds) {
        iv.lower = std::min(iv.lower, seed[jj]);
        iv.upper = std::max(iv.upper, seed[jj]);
      }
      bool lower_ok = false;
      bool upper_ok = false;
      for (const bool maximise : {false, true}) {
        const Formulation f = Formulation::factor_bound(p_, kind_, o_.tolerance, j, maximise);
        for (const Eigen::VectorXd& seed : seeds) {
          const RunResult r = constrained(f, seed);
          if (!r.usable) continue;
          const Eigen::VectorXd x = f.factors(r.z);
          if (!feasible(x)) continue;
          if (maximise) {
            iv.upper = std::max(iv.upper, x[jj]);
            upper_ok = true;
          } else {
            iv.lower = std::min(iv.lower, x[jj]);
            lower_ok = true;
          }
        }
      }
      iv.converged = lower_ok && upper_ok;
      s_.intervals.push_back(iv);
    }
  }

  /// Stage 4 and the figures at the reported point.
  void finish_at(const Eigen::VectorXd& x) {
    s_.objective = p_.objective(x, kind_);
    s_.error = p_.error_measure(x, kind_);
    s_.targets = p_.target_errors(x);
    s_.directions = directions_at(p_, x, o_.tolerance);
    if (limited_runs_ > 0)
      s_.message +=
          "; " + std::to_string(limited_runs_) + " solver run(s) stopped at max_evaluations";
  }

  Summary failed() {
    s_.status = Status::failed;
    const StartResult* best = &s_.starts.front();
    for (const StartResult& r : s_.starts)
      if (std::isfinite(r.objective) && !(r.objective >= best->objective)) best = &r;
    s_.x = best->x;
    s_.x_min = best->x;
    s_.min_objective = best->objective;
    s_.message = "no solver run ended usably (first: " + s_.starts.front().solver_status + ")";
    if (s_.x.allFinite() && std::isfinite(best->objective)) {
      finish_at(s_.x);
    } else {
      s_.objective = best->objective;
      s_.error = std::numeric_limits<double>::quiet_NaN();
    }
    return std::move(s_);
  }

  const Problem& p_;
  const Options& o_;
  Algorithm alg_;
  ObjectiveKind kind_;
  detail::RunSettings settings_;
  Eigen::VectorXd centre_;
  std::unique_ptr<detail::IpoptRunner> ipopt_;
  std::size_t limited_runs_ = 0;
  Summary s_;
};

} // namespace

const std::vector<std::string>& algorithm_names() {
  // Order matches enum Algorithm.
  static const std::vector<std::string> names{"cobyla", "bobyqa", "slsqp",
                                              "direct", "crs2",   "ipopt"};
  return names;
}

void validate(const Options& o, const Problem& p) {
  parse_algorithm(o.algorithm);
  auto positive = [](double v, const char* name) {
    if (!std::isfinite(v) || v <= 0.0)
      throw InputError(std::string("optimizer options: ") + name + " must be finite and > 0, got " +
                       fmt_g(v));
  };
  positive(o.tolerance, "tolerance");
  positive(o.x_tolerance, "x_tolerance");
  positive(o.kkt_tolerance, "kkt_tolerance");
  positive(o.constraint_tolerance, "constraint_tolerance");
  if (!std::isfinite(o.f_tolerance) || o.f_tolerance < 0.0)
    throw InputError("optimizer options: f_tolerance must be finite and >= 0, got " +
                     fmt_g(o.f_tolerance));
  if (o.max_evaluations < 1)
    throw InputError("optimizer options: max_evaluations must be >= 1, got " +
                     std::to_string(o.max_evaluations));
  if (o.multistart < 1)
    throw InputError("optimizer options: multistart must be >= 1, got " +
                     std::to_string(o.multistart));
  const auto k = static_cast<Eigen::Index>(p.dim());
  if (o.x0) {
    if (o.x0->size() != k || !o.x0->allFinite())
      throw InputError("optimizer options: x0 must have " + std::to_string(k) +
                       " finite components");
    if (!p.contains(*o.x0)) throw InputError("optimizer options: x0 lies outside the factor box");
  }
  if (o.centre && (o.centre->size() != k || !o.centre->allFinite()))
    throw InputError("optimizer options: centre must have " + std::to_string(k) +
                     " finite components");
}

Summary solve(const Problem& problem, const Options& options) {
  validate(options, problem);
  return Calibration(problem, options).execute();
}

} // namespace demcal::optimizer
