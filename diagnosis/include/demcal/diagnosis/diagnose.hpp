#pragma once
// `demcal diagnose`, part 1 (docs/diagnosis.md, "The diagnose command"): where a calibrated model
// misses the measurements, measured against a validation uncertainty. Options in, result out:
//   dataset -> observations (measured values and their scatter) -> the holdout split ->
//   calibrated parameter sets (a stored calibration, given files, or a calibration run now) ->
//   predictions of every observation (replicas at several seeds, each run stored) ->
//   u_val = (u_meas, u_seed, u_input, u_num) -> per-group gaps, the global chi-square test and
//   Holm-corrected group flags (statistics.hpp) -> diagnosis.json, report.md with SVG plots.
#include <cstdint>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "demcal/calibration/executor.hpp"
#include "demcal/calibration/simulator.hpp"
#include "demcal/diagnosis/observations.hpp"
#include "demcal/diagnosis/statistics.hpp"

namespace demcal::diagnosis {

struct DiagnoseOptions {
  std::string data;                   // --data FILE|DIR
  std::vector<std::string> materials; // --material (empty: every material of the dataset)
  /// --calibration ID[,ID...]: stored calibrations (db calibrations table), at most one per
  /// material; each serves the material it calibrates. One id alone on data of several
  /// materials needs --material; materials without a calibration or a parameter file are
  /// calibrated now.
  std::vector<std::int64_t> calibrations;
  /// --parameters MATERIAL=FILE: calibrated sets given as parameter files (no calibration run).
  std::map<std::string, std::string> parameter_files;
  std::string holdout; // --holdout SPEC ("" = default)
  /// --effects FILE: effects the model carries ({effect: {param: value}}, docs/effects.md "In
  /// files"), e.g. a diagnosis's DIR/model/effects.json; every prediction simulates with them
  /// and part 2 does not search them. Empty: none.
  std::string effects_file;
  std::string fidelity = "quick";
  int jobs = 1;
  /// Where the runs are computed (the worker ranks of an MPI job, cli/execution.hpp); empty, or a
  /// factory that returns null: `jobs` threads in this process. The stored results are the same.
  calibration::ExecutorFactory executors;
  std::string db = "demcal.sqlite";
  std::string out = "diagnosis";
  int replicas = 2; // seeds per predicted condition (u_seed)
  /// Seeds per point of part 2's search (--search-replicas N, 1..replicas): each point is
  /// simulated at seeds 1..N and its change taken against the mean of the predictions at the
  /// same seeds (common random numbers, the pairwise scatter averaged N times). More than 1 where
  /// one run's scatter is as large as the effect's change (a mixer at the micro preset).
  int search_replicas = 1;
  /// Parameter sets drawn from the calibration's in-tolerance set and simulated (u_input); 0, or
  /// no calibration campaign to draw from: u_input is not estimated (the report says so).
  int input_samples = 2;
  /// Relative discretisation error of the preset (u_num); negative: the preset's documented
  /// value (docs/diagnosis.md, "u_num").
  double u_num = -1.0;
  /// Part 2's candidate effects (--candidates; empty: none, part 2 not run); nullopt: every
  /// candidate effect of the library acting on an experiment of the data. Part 2 runs only when
  /// part 1 finds a significant gap.
  std::optional<std::vector<std::string>> candidates;
  /// Part 2's split of the held-out data (--test-split, holdout.hpp's parse_part2_split); empty:
  /// leave one group out.
  std::string test_split;
  /// Part 2 refits the base factors each candidate interacts with (EffectDefinition::
  /// interacts_with) together with its own parameters (--no-base-refit: false).
  bool refit_base = true;
  /// Part 2's screening (effect_search.hpp, Eq. 9; --screen N): with more candidates than N,
  /// only the N best by their sensitivity signature, and the measurement-only ones, get the full
  /// star design; 0: every candidate in full.
  int screen = 3;
  double segment_mm = 10.0; // depth segments of E_f
  /// FT4 test stroke [mm]; must be the data's (70 mm for the instrument; shorter only for quick
  /// looks and tests on data synthesised with the same stroke).
  double stroke_mm = 70.0;
  // Calibration when none is given (as `demcal calibrate`).
  std::string design = "pb12";
  int refine = 3;
  double tolerance_percent = 3.0;
};

struct DiagnoseProgress {
  std::string message;
};

struct DiagnoseResult {
  nlohmann::json diagnosis; // what DIR/diagnosis.json holds
  std::string report;       // DIR/report.md
  GapSummary gap;
  std::vector<Observation> observations;
  std::vector<std::string> summary; // lines for the terminal
  double wall_time = 0.0;
};

/// The preset's documented u_num relative to |S| for one kind of observable (docs/diagnosis.md,
/// "u_num"): at micro from the FT4 and mixer convergence tables (micro against quick with the same
/// parameters), elsewhere estimates.
double preset_u_num(const std::string& fidelity, Observable kind);

/// Checks everything that can be checked before a simulation (InputError, exit status 2): the
/// dataset, a material named without data, no held-out data, a calibration of another material
/// or fidelity, parameter files.
void validate(const DiagnoseOptions& options);

/// Runs the diagnosis and writes DIR/diagnosis.json, DIR/report.md and the SVG plots.
DiagnoseResult diagnose(const DiagnoseOptions& options,
                        const calibration::SimulatorRegistry& registry,
                        const std::function<void(const DiagnoseProgress&)>& progress = {});

} // namespace demcal::diagnosis
