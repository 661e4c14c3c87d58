#pragma once
// The FT4 powder rheometer's Basic Flow Energy test as a virtual experiment (docs/ft4.md; seed
// sections 2 and 4; NOTES.md section 4). Options in, Ft4Result out (Ceres style):
//   fill by rainfall -> settle (KE < 1e-5 J) -> split at 80 mm (delete above, or sweep the upper
//   vessel) -> settle -> for each test: [conditioning: down clockwise slicing, up] -> approach ->
//   test stroke (anti-clockwise, 5 deg helix, 70 mm into the bed) -> retract.
// Measurement: F = vertical force of the powder on the vessel (base and wall), tared when the
// blade reaches the bed surface; T = shaft torque; both sampled at 20 Hz as 50 ms window means;
// E_f = (F + T / (R tan alpha)) dz, E_c(z) cumulative, E_T = E_c at 70 mm (ft4_measure.hpp).
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "demcal/experiments/effect_set.hpp"
#include "demcal/experiments/ft4_blade.hpp"
#include "demcal/experiments/ft4_parameters.hpp"

namespace demcal::experiments {

struct Ft4Options {
  std::string preset = "quick";
  double tip_speed = 0.1;       // blade tip speed of the test [m/s]
  std::vector<double> sequence; // tip speeds of consecutive tests on one bed; empty: tip_speed
  bool conditioning = false;    // a conditioning cycle before each test
  double conditioning_tip_speed = 0.06; // [m/s] (the instrument's 60 mm/s)
  double helix_angle_deg = 5.0;
  double vessel_radius = 0.025; // 50 mm vessel [m]
  double split_height = 0.08;   // bed height after the split [m]
  double stroke = 0.07;         // travel into the bed [m]
  std::string split;            // "delete" or "sweep"; empty: the preset's choice
  double sweep_speed = 0.05;    // upper vessel speed reached [m/s] (seed)
  double sweep_ramp = 1.0;      // time to reach it [s] (seed), then the same back
  long fill_pairs = 0;          // particles rained in; 0: the preset's count
  double fill_mass = 0.0;       // [kg]; > 0 fills by mass instead of by count
  std::string shape = "pair";   // "pair" or "sphere"
  double aspect_ratio = 1.25;
  double settle_kinetic_energy = 1e-5; // [J] (seed)
  double settle_max_time = 4.0;        // [s]
  double sample_rate = 20.0;           // [Hz]
  BladeGeometry blade;
  /// Mesh the blade no finer than half a particle radius (faces much smaller than a particle
  /// only cost contact tests; the contact sees the same surface), at most the blade's defaults.
  bool blade_resolution_from_preset = true;
  std::string blade_stl; // a user's blade instead of the procedural one (axis z, mid-plane z = 0)
  std::uint64_t seed = 1;
  int threads = 0;
  double time_step_fraction = 0.0; // dt / T_R; 0: the preset's
  bool blank = false; // the instrument's blank check: the whole protocol with an empty vessel
  /// Effects of the library (effects.hpp) applied before the run; they set the knobs below.
  EffectSet effects;
  WallAdhesion steel_adhesion; // powder-blade adhesion (wall_adhesion)
  /// Particle radius as a multiple of the preset's (particle_size: the parameter set is
  /// rescaled to the resulting size), in [0.5, 1.5].
  double radius_scale = 1.0;
  /// Each pair's radius uniform in r (1 -+ spread) (particle_size), in [0, 0.45].
  double radius_spread = 0.0;
  // Output only (not part of the result's identity).
  std::string vtk_dir;
  double vtk_interval = 0.25; // [s] of simulated time
};

/// InputError naming the option and its allowed range, before anything is simulated.
void validate(const Ft4Options& options, const Ft4Parameters& params);
/// Everything that changes a result besides the parameters and the seed (the run store's
/// identity; calibration/simulator.hpp).
nlohmann::json configuration(const Ft4Options& options);

/// One 20 Hz sample of a test stroke.
struct Ft4Sample {
  double t_s = 0.0;        // window centre, from the start of the stroke
  double depth_mm = 0.0;   // blade tip below the bed surface at the window centre
  double F_N = 0.0;        // tared vertical force on the vessel
  double T_Nm = 0.0;       // shaft torque
  double Ef_mJ = 0.0;      // flow-energy increment of the window
  double Ec_mJ = 0.0;      // cumulative flow energy
  double blade_Fz_N = 0.0; // axial force of the powder on the blade (cross-check)
};

struct Ft4Test {
  double tip_speed = 0.0;     // [m/s]
  double v_z = 0.0;           // [m/s]
  double omega = 0.0;         // [rad/s]
  double tare_N = 0.0;        // vessel force subtracted (the bed's weight on the load cell)
  double E_T_mJ = 0.0;        // total flow energy at the end of the stroke
  double blade_work_mJ = 0.0; // integral of the blade's axial force over the stroke
  std::vector<Ft4Sample> curve;
};

struct Ft4Phase {
  std::string name;
  double sim_time = 0.0;  // [s]
  double wall_time = 0.0; // [s]
  std::string detail;
};

struct Ft4Result {
  bool ok = true;
  std::string reason; // why the run failed (a numerical failure or a bed too low)
  std::vector<Ft4Test> tests;
  std::vector<Ft4Phase> phases;
  double bed_mass_kg = 0.0;
  double bulk_density = 0.0;  // bed mass / vessel volume below the split [kg/m^3]
  double bed_height_mm = 0.0; // highest particle top before the split
  long bed_particles = 0;     // after the split
  long filled_particles = 0;
  double dt = 0.0;
  double rayleigh_time = 0.0;
  long steps = 0;
  double wall_time = 0.0;
  Ft4Parameters parameters; // as simulated (after any rescaling)
  std::string rescale_warning;
};

struct Ft4Progress {
  std::string phase;
  double phase_fraction = 0.0; // of the current phase, 0..1 (for timed phases)
  double sim_time = 0.0;
  double wall_time = 0.0;
};
using Ft4ProgressFn = std::function<void(const Ft4Progress&)>;

/// Runs the test. InputError for invalid input (before simulating); a numerical failure gives a
/// result with ok = false and the reason.
Ft4Result run_ft4(const Ft4Options& options, const Ft4Parameters& params,
                  const Ft4ProgressFn& progress = {});

/// DIR/curve.csv (depth_mm,F_N,T_Nm,Ef_mJ,Ec_mJ; the last test when several), DIR/summary.json;
/// with several tests also DIR/curve_<k>.csv per test.
void write_ft4_outputs(const Ft4Result& result, const Ft4Options& options, const std::string& dir);
nlohmann::json summary_json(const Ft4Result& result, const Ft4Options& options);

/// The paper's 11-run sequence: 8 x 100 mm/s, then 70, 40, 10 mm/s [m/s].
std::vector<double> paper_sequence();

} // namespace demcal::experiments
