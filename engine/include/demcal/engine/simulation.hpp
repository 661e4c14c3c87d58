#pragma once
// The DEM engine's entry point, Ceres-style: a SimulationSetup (options and initial state) goes in,
// a RunSummary comes out. Integration is velocity Verlet with gravity:
//   v(t + dt/2) = v(t) + dt/2 F(t)/m,   x(t + dt) = x(t) + dt v(t + dt/2),
//   F(t + dt) from x(t + dt) and v(t + dt/2),   v(t + dt) = v(t + dt/2) + dt/2 F(t + dt)/m,
// and the same for spin with torque / I. Forces are accumulated without floating-point atomics
// (per-pair buffer, then a fixed-order gather), so results are bit-identical for the same inputs,
// whatever the thread count.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "demcal/engine/material.hpp"
#include "demcal/engine/mesh_wall.hpp"
#include "demcal/engine/neighbor.hpp"
#include "demcal/engine/particles.hpp"
#include "demcal/engine/walls.hpp"

namespace demcal::engine {

struct Domain {
  Vec3 lo{-1.0, -1.0, -1.0};
  Vec3 hi{1.0, 1.0, 1.0};
  bool contains(const Vec3& x) const {
    return x.x >= lo.x && x.x <= hi.x && x.y >= lo.y && x.y <= hi.y && x.z >= lo.z && x.z <= hi.z;
  }
};

struct TimeStepOptions {
  double dt = 0.0;                    // [s]
  double max_rayleigh_fraction = 0.3; // dt / T_R allowed (seed Eq. 16)
  double max_contact_fraction = 0.1;  // dt / t_c allowed, t_c the shortest Hertz contact
  double reference_speed = 0.0;       // impact speed for t_c [m/s]; 0 = estimated
  bool force = false;                 // run even if a limit is exceeded
};

struct NeighborOptions {
  double skin = 0.0;   // [m]; 0 = 0.4 r_min
  bool reorder = true; // spatially sort particle slots at each rebuild
  // Sphere-mesh contacts from per-sphere near lists built with the pair list (docs/mesh.md, "Near
  // lists"); false queries the mesh grid for every sphere at every step instead. Both find the
  // same contacts on the same rebuild schedule, so the results are identical: the switch exists to
  // prove that (tests/engine/test_mesh.cpp) and to measure what the lists buy (bench/).
  bool mesh_near_lists = true;
};

struct FailureOptions {
  double blowup_factor = 100.0; // kinetic energy limit as a multiple of the energy scale
  long check_interval = 100;    // steps between checks (and always at the end)
};

struct SimulationSetup {
  std::vector<Material> materials;
  std::vector<Interaction> interactions;
  Particles particles;             // free spheres, initial state (use Particles::add)
  std::vector<PairParticle> pairs; // rigid two-sphere particles
  std::vector<Wall> walls;
  std::vector<MeshWall> meshes;
  Vec3 gravity{0.0, 0.0, -9.81};
  Domain domain;
  TimeStepOptions time_step;
  NeighborOptions neighbor;
  FailureOptions failure;
  int threads = 0; // 0 = all cores (OMP default)
  /// Book the energy budget (Energies: dissipation per mechanism, wall work) per contact. Off by
  /// default: it lowers the step rate by 20-30 % (bench/README.md), and without it the
  /// contact loop is exactly the one without bookkeeping.
  bool energy_budget = false;
};

/// The time step measured against the two limits.
struct TimeStepReport {
  double dt = 0.0;
  double rayleigh_time = 0.0; // T_R = pi r sqrt(rho/G) / (0.1631 nu + 0.8766), smallest particle
  double contact_time = 0.0;  // shortest Hertz contact at the reference speed
  double reference_speed = 0.0;
  double rayleigh_fraction = 0.0;
  double contact_fraction = 0.0;
  bool ok = true;
  std::string problem; // why it is refused, when !ok
};

enum class RunStatus { completed, nan, blowup, lost_particles };
const char* to_string(RunStatus s);

/// Energies of the system and its energy budget [J] (docs/physics.md, "Energy budget"). The first
/// four describe the current state; the dissipated terms and the wall work are totals since t = 0,
/// booked per contact in the force loop when SimulationSetup::energy_budget is set (budget; they
/// are 0 otherwise). The budget closes:
///   kinetic + rotational + elastic + potential + dissipated() = initial + wall_work + residual(),
/// gravity's work being the change of the potential term, and residual() is velocity Verlet's
/// integration error on the elastic (Hertz) springs, second order in dt: 4.3e-4 of dissipated()
/// for a frictional bed settling at dt = 0.033 t_c (tests/engine/test_energy_budget.cpp).
struct Energies {
  double kinetic = 0.0;            // sum (1/2) m v^2 [J]
  double rotational = 0.0;         // sum (1/2) I w^2 [J]
  double elastic = 0.0;            // stored in contact springs (EEPA: adhesive well included) [J]
  double potential = 0.0;          // gravitational, -sum m g . x [J]
  double normal_damping = 0.0;     // normal dashpots, sum (f_d . v_n) dt
  double tangential_damping = 0.0; // tangential dashpots while contacts stick, c_t |v_t|^2 dt
  double friction = 0.0;  // the rest of the tangential elements' loss: Coulomb slip (and the
                          // incremental spring's stiffness-change work)
  double rolling = 0.0;   // rolling resistance, -M_r . w_rel dt
  double plastic = 0.0;   // hysteresis of plastic normal springs (EEPA), bonds broken included
  double wall_work = 0.0; // work of moving walls and meshes on the particles
  double initial = 0.0;   // total() at t = 0
  double removed = 0.0;   // total() carried away by removed bodies (Simulation::remove_bodies)
  bool budget = false;    // the dissipated terms and wall_work were booked
  double total() const { return kinetic + rotational + elastic + potential; }
  double dissipated() const {
    return normal_damping + tangential_damping + friction + rolling + plastic;
  }
  /// What the budget fails to account for [J]:
  /// total() + dissipated() + removed - (initial + wall_work).
  double residual() const { return total() + dissipated() + removed - (initial + wall_work); }
};

struct RunSummary {
  RunStatus status = RunStatus::completed;
  std::string reason;
  long steps = 0;
  double time = 0.0;
  double wall_seconds = 0.0;
  Energies energies;
  long neighbor_builds = 0;
  int threads = 1;
};

/// Settle phase: run until the total kinetic energy (translational + rotational) falls below a
/// threshold, checked every check_steps steps, or until max_time of simulated time has passed.
struct SettleOptions {
  double kinetic_energy = 1e-5; // [J] (seed: settle until KE < 1e-5 J)
  double max_time = 5.0;        // [s]
  long check_steps = 100;
};

struct SettleResult {
  std::string ended_by; // "kinetic_energy", "time_limit", or the run status on a failure
  double time = 0.0;    // simulated time spent settling [s]
  double kinetic_energy = 0.0;
  RunSummary run;
};

/// Rayleigh time step of a sphere (seed Eq. 16) [s].
double rayleigh_time(double radius, double density, double shear_modulus, double poisson);

class Simulation {
public:
  /// Validates the setup (materials, interactions, time step) and builds the first neighbour list.
  /// Throws InputError for an invalid setup.
  explicit Simulation(SimulationSetup setup);
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  /// One velocity-Verlet step.
  void step();
  /// Checks NaN, energy blow-up and particles leaving the domain.
  RunStatus check(std::string& reason) const;
  /// Runs for a simulated duration; the observer (if any) is called after every step and may
  /// return false to stop early. Stops with a status at the first failed check.
  RunSummary run(double duration, const std::function<bool(const Simulation&)>& observer = {});
  /// Runs the settle phase (SettleOptions); the observer is called after every step as in run().
  SettleResult settle(const SettleOptions& opt,
                      const std::function<bool(const Simulation&)>& observer = {});
  /// Writes the complete dynamic state (bodies, spheres in their current slot order, neighbour
  /// list, contact histories, time) to a versioned binary checkpoint, atomically (temporary file,
  /// then rename). A Simulation built from the same setup that loads it continues bit for bit as
  /// the uninterrupted run would.
  void save_checkpoint(const std::string& path) const;
  /// Loads a checkpoint written by save_checkpoint for the same setup; InputError if the file is
  /// unreadable, of another version, truncated, or from a different setup.
  void load_checkpoint(const std::string& path);
  /// Translational plus rotational kinetic energy of all bodies [J].
  double kinetic_energy() const;

  double time() const;
  long steps() const;
  double dt() const;
  int threads() const;
  /// Spheres (contact elements); a paired particle appears as its two spheres with the same id.
  const Particles& particles() const;
  /// Bodies (one per free sphere or pair), in input order: positions of centres of mass,
  /// velocities, angular velocities, orientations.
  const Bodies& bodies() const;
  const std::vector<Wall>& walls() const;
  const std::vector<MeshWall>& meshes() const;
  const std::vector<Material>& materials() const;
  Energies energies() const;
  const TimeStepReport& time_step_report() const;
  std::size_t contact_count() const;
  const NeighborList& neighbor_list() const;

  /// Checks a setup's time step against the Rayleigh and contact limits (no exception).
  static TimeStepReport check_time_step(const SimulationSetup& setup);

  // ---- Protocols of several phases (virtual experiments) ----
  /// Replaces wall i's motion from now on and places the wall at the current time. For a
  /// continuous path give the new motion start = time() and the offset and angle0 the old motion
  /// reached (Motion::shift, Motion::angle); the forces of the current step are kept, the new
  /// surface velocity acts from the next force evaluation. InvariantError for a bad index.
  void set_wall_motion(std::size_t i, const Motion& motion);
  void set_mesh_motion(std::size_t i, const Motion& motion);
  /// Removes every body (free sphere or pair, with its spheres) for which remove(body index)
  /// is true, keeping the contact histories of the others, and rebuilds the neighbour list.
  /// Returns the number of bodies removed. A checkpoint written afterwards only loads into a
  /// Simulation that removed the same bodies.
  std::size_t remove_bodies(const std::function<bool(std::size_t body)>& remove);

  struct Impl;

private:
  std::unique_ptr<Impl> impl_;
};

} // namespace demcal::engine
