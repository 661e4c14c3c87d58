#pragma once
// The simulator interface of the calibration loop (docs/calibration.md, "Simulators").
//
// A Simulator turns named physical parameter values and a seed into named responses: the FT4
// flow-energy test of experiments/ (the seed workflow, Pantaleev et al. 2017), the analytic
// response family of analytic_simulator.hpp, or any other virtual lab test. The loop knows nothing
// else about it, so a new experiment is one class and one row in a registration table.
//
// Identity: the run store identifies a run by the hash of
//   {experiment: configuration(), experiment_kind: kind(), fidelity: fidelity(),
//    material: material(), parameters, seed}
// (db::RunSpec::config), so configuration() must hold everything besides the parameters and the
// seed that changes a result (geometry, particle count, time step, fixed material properties),
// and nothing that does not (thread counts, log paths, artificial delays): the first would make
// two different computations share a stored result, the second would keep identical ones from
// being reused.
#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace demcal {
class JsonNode;
} // namespace demcal

namespace demcal::calibration {

/// Named physical values, e.g. {"e": 0.4, "mu_pp": 0.5, "mu_pg": 0.25, ...}: the factors of the
/// campaign's FactorSpace in natural units plus its derived quantities (FactorSpace::physical).
using Parameters = std::map<std::string, double>;

/// A curve response: points (x, y), e.g. cumulative flow energy against blade height.
using Curve = std::vector<std::pair<double, double>>;

/// What one simulation returned. A numerical failure (blow-up, lost particles, a response that
/// cannot be measured) is a result with a reason, recorded as a failed run; it is not an
/// exception.
struct SimulationResult {
  enum class Status { done, failed };
  Status status = Status::done;
  std::string reason;                    ///< why it failed; empty when done
  std::map<std::string, double> scalars; ///< e.g. "E_T" (mJ), "bulk_density" (kg/m^3)
  std::map<std::string, Curve> curves;   ///< optional
  double wall_time_s = 0.0;              ///< as the simulator measured it

  static SimulationResult failure(std::string reason, double wall_time_s = 0.0);
};

class Simulator {
public:
  Simulator() = default;
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;
  virtual ~Simulator();

  /// Experiment kind stored with every run (runs.experiment), e.g. "analytic", "ft4".
  virtual std::string kind() const = 0;
  /// Fidelity level name stored with every run, e.g. "coarse", "exact".
  virtual std::string fidelity() const = 0;
  /// Material name stored with every run, for filtering (`runs list --material`).
  virtual std::string material() const = 0;
  /// The full resolved configuration (see the file comment for what belongs in it). Must be
  /// JSON without NaN or infinity and the same for every call.
  virtual nlohmann::json configuration() const = 0;
  /// Names of the scalar responses every done run returns; campaign targets must name one.
  virtual std::vector<std::string> responses() const = 0;
  /// Throws InputError when these parameters cannot drive the simulator (a parameter it needs is
  /// missing, a value lies outside what the model accepts). The campaign calls it for every point
  /// of its plan before anything is written or run, and for every later point before it runs.
  virtual void validate(const Parameters& parameters) const = 0;
  /// Runs one simulation. Must be thread-safe: with --jobs N the loop calls it concurrently from
  /// N worker threads, each call with its own arguments. The same arguments must give the same
  /// result (a cached run must equal a recomputed one), so all randomness derives from `seed`.
  /// InputError for invalid input; any exception aborts the campaign, the run being marked
  /// interrupted so that a rerun computes it again.
  virtual SimulationResult run(const Parameters& parameters, std::int64_t seed) const = 0;
  /// Re-measures a done run whose configuration differs from this simulator's only in how the
  /// responses are measured (the same particle motion: another scoop depth, another colour
  /// model): the result run(parameters, seed) would return, computed from that run's stored
  /// scalars and curves without simulating. The caller vouches for the same motion (a
  /// measurement-only effect, experiments/effects.hpp). nullopt when this simulator cannot (the
  /// default) or the stored run lacks what the measurement needs; the caller then simulates.
  virtual std::optional<SimulationResult>
  remeasure(const Parameters& parameters, const std::map<std::string, double>& scalars,
            const std::map<std::string, Curve>& curves) const;
};

/// One row of the simulator registration table (one table per extension point, as LAMMPS does
/// for its styles): the name a campaign file gives as "simulator": {"kind": NAME, ...}.
struct SimulatorKind {
  const char* name;
  const char* summary;
  /// Builds the simulator from the "simulator" object of a campaign file ("kind" included).
  /// Throws InputError naming the file, the JSON path and the allowed range for bad input.
  std::unique_ptr<Simulator> (*make)(const JsonNode& node);
};

/// The kinds this library implements: "analytic" (analytic_simulator.hpp).
std::span<const SimulatorKind> builtin_simulator_kinds();

/// The registration tables a program knows, looked up by name. The CLI builds one from
/// builtin_simulator_kinds() and the table of experiments/ (docs/calibration.md, "How to add a
/// simulator"); calibration/ cannot list experiment kinds itself, since experiments/ depends on
/// it and not the other way round.
class SimulatorRegistry {
public:
  /// builtin_simulator_kinds() only.
  SimulatorRegistry();
  /// The tables in order. A name that appears twice is an InvariantError: the second row would
  /// be unreachable.
  explicit SimulatorRegistry(std::vector<std::span<const SimulatorKind>> tables);

  const SimulatorKind* find(std::string_view name) const;
  /// Every registered name, in table order.
  std::vector<std::string> names() const;
  const std::vector<SimulatorKind>& kinds() const { return kinds_; }
  /// Reads node's "kind" and builds that simulator; InputError listing the registered kinds
  /// when the kind is unknown.
  std::unique_ptr<Simulator> make(const JsonNode& node) const;

private:
  std::vector<SimulatorKind> kinds_;
};

} // namespace demcal::calibration
