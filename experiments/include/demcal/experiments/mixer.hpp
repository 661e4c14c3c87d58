#pragma once
// The MLH12 paddle mixer as a virtual experiment (docs/mixer.md; seed section 6; NOTES.md
// section 5). Options and two powders in, MixerResult out (Ceres style):
//   lateral fill by rainfall (powder A in x < 0, B in x > 0) -> settle (KE < 1e-5 J) -> sample
//   at t = 0 -> for each stop: rotate the agitator at the set rpm until the stop's mixing time ->
//   hold until KE < 1e-5 J -> sample.
// Each powder has its own parameter set (a calibration or a material's default); the contact
// between the two uses a cross-material rule (default: the average of the two sets, as the seed
// did). EEPA between particles, Hertz-Mindlin at the stainless-steel vessel and agitator
// (friction psi mu_pp of each powder, seed Table 4a). Observables at every stop
// (mixer_observables.hpp): the lattice RSD (Eq. 19) over the whole mixer and the central region,
// at the surface and over the whole depth; the 8 scoop samples with their CIELAB colour, chroma
// (Eq. 20) and chroma RSD (Eq. 21); coarse-grained concentration planes and axial profiles; while
// turning: the kinetic pressure (Eqs. 23-24) along the axis and per paddle, time-averaged, and
// the shaft torque.
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "demcal/engine/simulation.hpp"
#include "demcal/experiments/effect_set.hpp"
#include "demcal/experiments/ft4_parameters.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/experiments/mixer_geometry.hpp"
#include "demcal/experiments/mixer_observables.hpp"

namespace demcal::experiments {

/// Fidelity preset of the mixer (docs/mixer.md, "Presets"): the particle size, the stiffness,
/// the time step and the default schedule chosen together; the coarse-graining width and grids
/// follow the particle size.
struct MixerPreset {
  std::string name;
  double particle_radius = 0.0; // sphere radius of a pair [m]
  double shear_modulus = 0.0;   // [Pa]
  double rayleigh_fraction = 0.07;
  std::vector<double> stops;  // default cumulative mixing times of the stops [s]
  double cg_width = 0.0;      // Gaussian width [m]
  double field_spacing = 0.0; // grid of the 3-D fields and planes [m]
  double axial_bin = 0.0;     // spacing of the axial profile [m]
  std::string purpose;
};
/// micro, quick, standard, paper.
const std::vector<MixerPreset>& mixer_presets();
/// InputError naming the allowed presets when unknown.
const MixerPreset& mixer_preset(const std::string& name);

/// Parameters of the contact between the two powders (seed section 6.1: the averaged values):
///  - average: arithmetic mean of every contact parameter of the two sets (e, mu_pp, f0,
///    surface_energy, lambda_p, K_tm, x, mu_r; the seed);
///  - geometric: geometric means (f0 = -sqrt(f0_A f0_B), surface energy sqrt(g_A g_B): the
///    Berthelot / Girifalco-Good combining rule for the work of adhesion between unlike
///    surfaces), arithmetic for lambda_p, K_tm and x;
///  - first, second: one powder's set for the cross contact.
enum class CrossRule { average, geometric, first, second };
CrossRule parse_cross_rule(const std::string& name);
const char* to_string(CrossRule r);
/// The cross contact's set (rho_s and the Poisson ratio stay with each powder's material).
Ft4Parameters cross_parameters(const Ft4Parameters& a, const Ft4Parameters& b, CrossRule rule);

/// One powder of the fill.
struct MixerPowder {
  std::string name; // material name or the file it came from
  Ft4Parameters parameters;
  double mass = 0.6; // [kg] (seed: 600 g of each)
  Lab colour;        // CIELAB of the pure powder
  std::string colour_source;
};

/// Colour of a material file: facts.colour_cielab, as {"L", "a", "b", "source"} or
/// {"value": {"L", "a", "b"} | [L, a, b], "source"}; else the documented illustrative default for
/// facts.colour ("pink", "white", "blue"; docs/mixer.md); else nullopt. InputError naming the
/// file and JSON path for a malformed colour (L* outside [0, 100], a*, b* outside [-200, 200]).
std::optional<std::pair<Lab, std::string>> material_colour(const MaterialFile& m);
/// The documented default colour of a colour name ("pink", "white", "blue"), or nullopt.
std::optional<Lab> default_colour(const std::string& name);

struct MixerOptions {
  std::string preset = "quick";
  MixerGeometry geometry;
  std::string agitator_stl;  // a user's agitator as one mesh (metres, shaft axis x); "" procedural
  double rpm = 40.0;         // shaft speed [rev/min] [choice: not published; docs/mixer.md]
  std::vector<double> stops; // cumulative mixing times [s], ascending; empty: the preset's
  CrossRule cross_rule = CrossRule::average;
  double aspect_ratio = 1.25;          // paired particles (seed)
  double settle_kinetic_energy = 1e-5; // [J] (seed)
  double settle_max_time = 3.0;        // [s] per hold
  std::uint64_t seed = 1;
  int threads = 0;
  double time_step_fraction = 0.0; // dt / T_R; 0: the preset's
  bool blank = false;              // no powder: the agitator's kinematics and torque alone (tests)
  /// Effects of the library (effects.hpp) applied before the run; they set the knobs below and
  /// the measurement options.
  EffectSet effects;
  WallAdhesion steel_adhesion;        // powder-steel adhesion (wall_adhesion)
  double cross_cohesion_factor = 1.0; // cross-contact f0 and surface energy x (cross_material)
  double cross_friction_factor = 1.0; // cross-contact friction x (cross_material)
  /// Particle radius as a multiple of the preset's (particle_size), in [0.5, 1.5].
  double radius_scale = 1.0;
  /// Each pair's radius uniform in r (1 -+ spread) (particle_size), in [0, 0.45].
  double radius_spread = 0.0;
  // Observables.
  int lattice_nx = 28, lattice_ny = 28;           // plan-view lattice (seed Fig. 12)
  double surface_depth = 0.020;                   // RSD sampling depth [m] (seed)
  double full_depth = 0.110;                      // "whole bed" depth [m] (seed Figs. 19-20)
  std::vector<double> sampling_points;            // axial positions [m]; empty: 8 equal sections
  double sampling_y = 0.0;                        // plan-view y of the scoops [m] (under the shaft)
  std::vector<int> central_points = {3, 4, 5, 6}; // 1-based (seed Fig. 16)
  Scoop scoop;
  ColourMixing colour_mixing = ColourMixing::linear_lab;
  double colour_exponent = 1.0;
  double cg_width = 0.0;  // [m]; 0: the preset's
  double cg_cutoff = 3.0; // kernel support in widths
  MeanField mean_field = MeanField::local_mean;
  double field_spacing = 0.0;      // [m]; 0: the preset's
  double axial_bin = 0.0;          // [m]; 0: the preset's
  double field_interval = 0.05;    // [s] between kinetic-pressure samples while turning
  double profile_interval = 0.25;  // [s] between axial profiles while turning
  double torque_interval = 0.02;   // [s] window of the torque trace
  double min_solid_fraction = 0.1; // field points with less solid are outside the bed
  // Output only.
  std::string vtk_dir;
  double vtk_interval = 0.1; // [s]
};

/// InputError naming the option and its allowed range, before anything is simulated: geometry
/// (overlapping paddles ...), rpm in (0, 300], stops positive and ascending, masses > 0, a fill
/// whose loosest bulk volume (solid fraction 0.35) exceeds the free volume of the vessel,
/// observable settings, parameter sets (after rescaling) in their physical ranges.
void validate(const MixerOptions& options, const MixerPowder& a, const MixerPowder& b);
/// Everything that changes a result besides the powders and the seed.
nlohmann::json configuration(const MixerOptions& options);
/// The preset with the particle radius the options ask for (radius_scale, the particle_size
/// effect).
MixerPreset effective_mixer_preset(const MixerOptions& options);
/// The cross contact as simulated: the rule's set with the cross_material factors.
Ft4Parameters simulated_cross_parameters(const MixerOptions& options, const Ft4Parameters& a,
                                         const Ft4Parameters& b);
/// The stops with the preset's default resolved.
std::vector<double> mixer_stops(const MixerOptions& options);

/// The parameter set rescaled from the particle size of its (FT4) preset to the mixer preset's
/// (f0 ~ L^2, surface_energy ~ L; ft4_parameters.hpp, NOTES.md section 2); *warning receives the
/// message (empty when the radii agree).
Ft4Parameters rescaled_to_mixer(const Ft4Parameters& p, const MixerPreset& to,
                                std::string* warning);

/// The engine setup of the mixer: materials, interactions, vessel walls (cylinder "vessel", planes
/// "end_left" and "end_right"), meshes ("shaft" and "paddle_1".. or one "agitator" from an STL),
/// and the lateral rainfall (unless blank). Parameter sets as simulated (already rescaled).
/// InputError when the fill cannot be rained in.
struct MixerBuild {
  engine::SimulationSetup setup;
  std::vector<std::string> mesh_names;
  long particles_a = 0, particles_b = 0;
  double mass_a = 0.0, mass_b = 0.0; // [kg] as placed
  double rayleigh_time = 0.0;
  double bound = 0.0; // bounding radius of a particle [m]
};
MixerBuild build_mixer(const MixerOptions& options, const Ft4Parameters& a, double mass_a,
                       const Ft4Parameters& b, double mass_b);
/// The agitator's motion: rotation at omega [rad/s] about +x through the origin from t0 for
/// duration, starting at angle0 (omega 0: at rest at angle0).
engine::Motion agitator_motion(double omega, double t0, double angle0, double duration);
/// rpm -> rad/s.
inline double rpm_to_rad_s(double rpm) {
  return rpm * 2.0 * 3.141592653589793 / 60.0;
}
/// The bodies as observable particles (powder = material index 0 or 1).
std::vector<MixParticle> mix_particles(const engine::Simulation& sim);

/// Fill level (% of the vessel's volume pi R^2 L) of a settled bed: the bed surface is the median
/// over the plan-view lattice's occupied columns of the highest particle centre plus top_offset
/// (particles resting on the shaft ignored), and the bed the circular segment below it along the
/// whole length, A = R^2 acos(-z_s / R) + z_s sqrt(R^2 - z_s^2), fill = A / (pi R^2). Use
/// columns of about two particle lengths (run_mixer does) so that every column under the bed
/// holds a particle.
double fill_level_percent(const std::vector<MixParticle>& particles, const PlanLattice& lattice,
                          double vessel_radius, double vessel_length, double top_offset,
                          const SurfaceRule& rule);

struct MixerPhase {
  std::string name;
  double sim_time = 0.0;  // [s]
  double wall_time = 0.0; // [s]
  std::string detail;
};

struct MixerStop {
  double t_s = 0.0; // cumulative mixing (rotation) time
  LatticeRsd whole, central, whole_full_depth, central_full_depth;
  std::vector<ScoopSample> samples;
  double rsd_chroma = kNaN;
  std::string settle; // how the hold ended
  double kinetic_energy = 0.0;
};

struct MixerProfileRow {
  double t_s = 0.0;
  bool stop = false;
  AxialProfile profile;
};

struct MixerTorqueRow {
  double t_s = 0.0;            // mixing time at the window's end
  double angle = 0.0;          // agitator angle [rad]
  double shaft_Nm = 0.0;       // torque the motor supplies (all meshes), window mean
  std::vector<double> mesh_Nm; // per mesh, same sign convention
};

struct MixerPlaneRow {
  double t_s = 0.0;
  int paddle = 0; // 1-based
  double x = 0.0;
  std::vector<double> y, z, concentration, solid_fraction;
};

struct MixerResult {
  bool ok = true;
  std::string reason;
  std::vector<MixerPhase> phases;
  std::vector<MixerStop> stops;
  std::vector<MixerProfileRow> profiles;
  std::vector<MixerTorqueRow> torque;
  std::vector<MixerPlaneRow> planes;
  // Time-averaged kinetic pressure (Eqs. 23-24) while turning.
  std::vector<double> pk_x, pk_axial; // along the axis [m], [Pa]
  std::vector<long> pk_axial_points;
  std::vector<double> pk_paddle; // per paddle [Pa]
  std::vector<long> pk_paddle_points;
  long pk_samples = 0;
  double fill_level_percent = 0.0;
  long particles_a = 0, particles_b = 0;
  double mass_a = 0.0, mass_b = 0.0;
  double dt = 0.0, rayleigh_time = 0.0;
  double omega = 0.0;
  long steps = 0;
  double wall_time = 0.0;
  std::vector<std::string> mesh_names;
  Ft4Parameters parameters_a, parameters_b, parameters_cross; // as simulated
  std::vector<std::string> warnings;
};

struct MixerProgress {
  std::string phase;
  double phase_fraction = 0.0;
  double sim_time = 0.0;
  double wall_time = 0.0;
};
using MixerProgressFn = std::function<void(const MixerProgress&)>;

/// Runs the experiment. The powders' parameter sets are rescaled to the preset; InputError for
/// invalid input (before simulating); a numerical failure gives ok = false and the reason.
MixerResult run_mixer(const MixerOptions& options, const MixerPowder& a, const MixerPowder& b,
                      const MixerProgressFn& progress = {});

/// Measured RSD points to draw with the simulation (a CSV with header t_s,rsd and optionally
/// rsd_central).
struct MeasuredRsd {
  double t_s = 0.0;
  double rsd = kNaN;
  double rsd_central = kNaN;
};
std::vector<MeasuredRsd> read_measured_rsd(const std::string& path);

/// DIR/rsd.csv (t_s,rsd_whole,rsd_central,rsd_chroma), DIR/samples.csv
/// (t_s,point,x_mm,concentration,L,a,b,chroma), DIR/axial_profile.csv, DIR/kinetic_pressure.csv,
/// DIR/kinetic_pressure_paddles.csv, DIR/planes.csv, DIR/torque.csv, DIR/summary.json and the SVG
/// plots rsd.svg, axial_map.svg, kinetic_pressure.svg, torque.svg.
void write_mixer_outputs(const MixerResult& result, const MixerOptions& options,
                         const MixerPowder& a, const MixerPowder& b, const std::string& dir,
                         const std::vector<MeasuredRsd>& measured = {});
nlohmann::json mixer_summary_json(const MixerResult& result, const MixerOptions& options,
                                  const MixerPowder& a, const MixerPowder& b);

} // namespace demcal::experiments
