#pragma once
// The truth generator behind `demcal synth` (docs/truth.md): simulates what a lab measures with
// a richer model than the one a calibration uses (a truth file: parameter sets, effects of the
// library, noise) and writes a dataset in exactly the format of real data (docs/datasets.md),
// with no trace of the truth's parameters, effects or seeds. The diagnosis must find the withheld
// effect from such data alone.
//
// What is simulated: per powder, one FT4 bed per tip speed (default 100, 70, 40, 10 mm/s; the
// rate_dependence effect scales the cohesion per bed) and the split-bed bulk density; per mixing
// experiment, the paddle mixer from the experiment's lateral fill with its stops. What is added:
// the noise model of docs/truth.md (repeat scatter of the FT4, scoop-to-scoop scatter of the
// concentration, colorimeter noise), drawn from the truth seed. Simulation seeds are drawn from
// [2^40, 2^41), a range the calibration and the diagnosis never use (they seed from 1).
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "demcal/calibration/executor.hpp"
#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/effect_set.hpp"
#include "demcal/experiments/ft4_parameters.hpp"

namespace demcal::experiments {

inline constexpr const char* kTruthFormat = "demcal-truth";

/// The noise model (docs/truth.md, "Noise"); standard deviations.
struct TruthNoise {
  double ft4_cv_percent = 2.5;          // relative scatter of one BFE test's E_T (and its curve)
  double bulk_density_cv_percent = 0.5; // relative scatter of the split-bed bulk density
  double scoop_sd = 0.03;               // scoop-to-scoop scatter of the concentration (fraction)
  double colour_sd = 0.3;               // colorimeter noise on each of L*, a*, b*
  double fill_level_sd_percent = 0.5;   // absolute, in % of the vessel volume
};

struct TruthPowder {
  std::string material; // a bundled material name
  Ft4Parameters parameters;
};

struct TruthMixing {
  std::string experiment;     // bundled name or file of the experiment's description
  std::vector<double> stops;  // mixing times [s]; empty: the description's stop times
  MixingExperiment described; // as read
};

struct Truth {
  std::string file;
  std::string name;
  std::string description;
  std::string fidelity = "quick";
  std::uint64_t seed = 1;
  EffectSet effects; // switched on in every simulation of the truth
  std::vector<TruthPowder> powders;
  std::vector<double> tip_speeds_mm_s{100.0, 70.0, 40.0, 10.0};
  int repeats = 8;               // tests at 100 mm/s (the first speed)
  bool simulate_repeats = false; // one bed per repeat instead of the noise model
  double stroke_mm = 70.0;
  double curve_step_mm = 5.0; // spacing of the E_c(z) points written
  bool ft4 = true;            // FT4 data for every powder
  TruthNoise noise;
  std::vector<TruthMixing> mixing;
};

/// Reads and validates a truth file (format demcal-truth, schema_version 1): unknown keys,
/// unknown effects, effect parameters out of range, unknown materials and mixing experiments are
/// InputErrors naming the file and the JSON path, before anything is simulated.
Truth load_truth(const std::string& file);

struct SynthOptions {
  std::string fidelity;              // empty: the truth file's
  std::optional<std::uint64_t> seed; // empty: the truth file's
  int threads = 1;                   // threads inside each simulation
  int jobs = 1;                      // simulations at a time on the local executor
  /// Where the simulations run (the worker ranks of an MPI job, cli/execution.hpp); empty, or a
  /// factory that returns null: `jobs` threads in this process. The dataset is the same either
  /// way: every simulation has its own seed, and the noise is drawn after all of them, in order.
  calibration::ExecutorFactory executors;
  std::string source; // the "source" of every number written; empty: a default naming the file
  /// A run store (--db): every simulation is stored as it finishes, under a campaign named after
  /// the truth, so that an interrupted synth resumes and a rerun computes nothing; the dataset is
  /// the same (stored doubles are exact). Empty: nothing is stored.
  std::string db;
};

struct SynthProgress {
  std::string what; // e.g. "FT4 P_32 at 40 mm/s"
  int index = 0, count = 0;
  double wall_time = 0.0;
};

/// The generated dataset: one material document per powder, one mixing document per
/// experiment, each exactly as a standalone dataset file.
struct SynthDataset {
  std::vector<nlohmann::ordered_json> materials;
  std::vector<nlohmann::ordered_json> mixing;
  std::vector<std::string> log; // one line per simulation (what, wall time)
  std::size_t reused = 0;       // simulations served from the store (SynthOptions::db)
  double wall_time = 0.0;
};

/// The simulation seed of the k-th simulation of a truth seed, in [2^40, 2^41).
std::uint64_t synth_simulation_seed(std::uint64_t truth_seed, std::uint64_t k);

/// A simulation of the truth failed: numerically (blow-up, NaN, lost particles) or with a scoop
/// left empty at a stop (the mixer simulator's failure: a sparse preset has too few particles at
/// the surface to sample). Nothing was written; with SynthOptions::db the run is stored as
/// failed with its reason. Not an InputError: the truth was valid, its simulation was not.
class SynthFailure : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

/// Runs every simulation (runs of the registered ft4 and mixer simulators with the truth's
/// effects fixed) and applies the noise. SynthFailure naming the first simulation that failed,
/// after every simulation has run (the others are stored and reused by a rerun).
SynthDataset synthesize(const Truth& truth, const SynthOptions& options,
                        const std::function<void(const SynthProgress&)>& progress = {});

/// Writes the dataset: a path ending in .json receives the one document, or a bundle
/// {"format": "demcal-dataset", "schema_version": 1, "documents": [...]} when there are several
/// (load_dataset reads both); any other path is a directory that receives NAME.json per
/// document. Every file is written atomically.
void write_synth_dataset(const SynthDataset& dataset, const std::string& out);

/// Updates the files of a data directory (the layout of experiments/data: materials/NAME.json
/// and mixing/NAME.json) with the dataset: each material file's "measurements" are replaced
/// (its identity, DEM parameters and ranges kept), each mixing file is replaced. InputError
/// naming the file when a material of the dataset has no file there. Returns the files written.
std::vector<std::string> update_data_directory(const SynthDataset& dataset,
                                               const std::string& data_dir);

} // namespace demcal::experiments
