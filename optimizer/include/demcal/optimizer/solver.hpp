#pragma once
// Ceres-style entry point: solve(problem, options) -> Summary (docs/optimizer.md).
//
// One solve() does, in order:
//  1. minimise the objective from options.multistart seeded starts with the chosen algorithm;
//  2. if the smallest error is within options.tolerance, report the in-tolerance point nearest the
//     design centre (min ||x - c||^2 subject to error(x) <= tol): unique whenever the in-tolerance
//     set is convex, whereas the minimiser of a 1-target, 7-factor problem is a whole manifold;
//     otherwise report the minimiser itself and say that the tolerance was not reached;
//  3. per factor, the interval [min x_j, max x_j] over the in-tolerance set;
//  4. the directions the targets do not constrain, from the SVD of the relative Jacobian.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "demcal/optimizer/problem.hpp"

namespace demcal::optimizer {

/// The algorithm names accepted by Options::algorithm, in documentation order:
/// cobyla, bobyqa, slsqp, direct, crs2, ipopt.
const std::vector<std::string>& algorithm_names();

struct Options {
  /// One of algorithm_names(). "direct" (DIRECT-L) and "crs2" (CRS2 with local mutation) are
  /// global searches polished by SLSQP; the others are local and benefit from multistart.
  std::string algorithm = "slsqp";
  ObjectiveKind objective = ObjectiveKind::squared_relative;
  /// In-tolerance threshold on the relative error (a fraction: 0.03 is 3%), compared with
  /// Problem::error_measure.
  double tolerance = 0.03;
  /// NLopt: absolute and relative step tolerance (xtol_abs, xtol_rel) of each local run.
  double x_tolerance = 1e-10;
  /// NLopt: absolute objective-change tolerance (ftol_abs) of each local run.
  double f_tolerance = 1e-15;
  /// Ipopt: convergence tolerance on the scaled KKT error ("tol").
  double kkt_tolerance = 1e-10;
  /// Feasibility tolerance of the constrained sub-problems, in relative-error units: a point is
  /// in tolerance when its error is <= tolerance + constraint_tolerance.
  double constraint_tolerance = 1e-9;
  /// Per solver run: NLopt maxeval, Ipopt max_iter.
  int max_evaluations = 20000;
  /// Number of starts: the first is x0 (or the design centre, clipped to the box), the others
  /// uniform in the box from a std::mt19937_64 seeded with seed. "direct" is deterministic and
  /// ignores its start, so it runs once whatever the count.
  int multistart = 1;
  std::uint64_t seed = 0;
  /// First start; must lie in the box. Default: the design centre clipped to the box.
  std::optional<Eigen::VectorXd> x0;
  /// Design centre in coded units for the nearest-centre optimum. Default: 0.
  std::optional<Eigen::VectorXd> centre;
  /// Compute the per-factor intervals of the in-tolerance set (2k constrained solves per start).
  bool compute_intervals = true;
};

enum class Status {
  in_tolerance,          ///< x is the in-tolerance point nearest the centre
  tolerance_not_reached, ///< the smallest error exceeds the tolerance; x is the minimiser
  failed,                ///< no solver run ended usably; x is the best finite point seen
};
const char* to_string(Status status);

/// One run of the minimisation stage.
struct StartResult {
  Eigen::VectorXd start;
  Eigen::VectorXd x;
  double objective = 0.0;
  std::string solver_status; ///< e.g. "XTOL_REACHED" (NLopt) or "Solve_Succeeded" (Ipopt)
  bool usable = false;       ///< the solver ended normally with a finite objective
};

/// Extent of one factor over the in-tolerance set.
struct FactorInterval {
  double lower = 0.0;
  double upper = 0.0;
  /// Both bounding sub-problems produced a feasible point; otherwise the missing end is the
  /// reported optimum's coordinate, so the interval is an inner bound.
  bool converged = false;
};

/// A right singular vector of the weighted relative Jacobian at the reported optimum (O8).
struct Direction {
  Eigen::VectorXd vector;      ///< unit length, largest-magnitude component positive
  double singular_value = 0.0; ///< first-order error change per unit coded step along vector
  /// Varying the combination vector.x over its whole range in the box changes the error by at
  /// most the tolerance to first order: singular_value * sum_j |v_j| (upper_j - lower_j) <= tol.
  bool unconstrained = false;
};

struct Summary {
  Status status = Status::failed;
  std::string message;
  std::string algorithm;
  ObjectiveKind objective_kind = ObjectiveKind::squared_relative;
  double tolerance = 0.0;
  /// Objective callback evaluations over all solver runs (minimisation and sub-problems).
  std::size_t evaluations = 0;
  /// Solver iterations: Ipopt's iteration count; NLopt exposes none, so for NLopt algorithms this
  /// counts evaluations as well.
  std::size_t iterations = 0;

  Eigen::VectorXd x;                ///< the reported optimum
  double objective = 0.0;           ///< objective at x
  double error = 0.0;               ///< Problem::error_measure at x (a fraction)
  std::vector<TargetError> targets; ///< Eq. 18 error of each target at x, in percent

  Eigen::VectorXd x_min;      ///< the best minimiser found by stage 1
  double min_objective = 0.0; ///< objective at x_min

  std::vector<FactorInterval> intervals; ///< per factor; empty unless in tolerance
  std::vector<Direction> directions;     ///< k directions, singular values descending
  std::vector<StartResult> starts;       ///< stage-1 runs, in start order

  /// One line: status, objective, error, evaluations.
  std::string brief_report() const;
  /// Multi-line report with the optimum, target errors, intervals and directions.
  std::string full_report() const;
};

/// Throws InputError when the options do not fit the problem (unknown algorithm, listing the
/// allowed names; non-positive tolerances or counts; x0/centre of the wrong size or x0 outside
/// the box).
void validate(const Options& options, const Problem& problem);

/// Runs the calibration. Throws InputError for invalid options; an exception thrown by a model is
/// rethrown unchanged after the solver has been stopped.
Summary solve(const Problem& problem, const Options& options);

} // namespace demcal::optimizer
