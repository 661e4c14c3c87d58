#include "demcal/experiments/ft4.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>

#include "demcal/engine/mesh.hpp"
#include "demcal/engine/particles.hpp"
#include "demcal/engine/scenario.hpp"
#include "demcal/engine/simulation.hpp"
#include "demcal/engine/vtk.hpp"
#include "demcal/experiments/effects.hpp"
#include "demcal/experiments/ft4_measure.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::experiments {

using engine::Vec3;

std::vector<double> paper_sequence() {
  std::vector<double> s(8, 0.1);
  s.insert(s.end(), {0.07, 0.04, 0.01});
  return s;
}

namespace {

// Vessel glass and blade steel (handbook values; the seed gives none): E = 63 GPa, nu = 0.22,
// rho = 2500 kg/m^3 (soda-lime glass); E = 200 GPa, nu = 0.3, rho = 7800 kg/m^3 (steel).
constexpr double kGlassG = 63e9 / (2.0 * 1.22), kGlassNu = 0.22, kGlassRho = 2500.0;
constexpr double kSteelG = 200e9 / (2.0 * 1.3), kSteelNu = 0.3, kSteelRho = 7800.0;
// Random sequential addition of spheres jams near 38 % solid fraction; the rainfall region is
// sized for 25 % of the pairs' bounding spheres so that the placement never runs out of room.
constexpr double kRainfallFraction = 0.25;
// Solid fraction below which no settled bed of pairs falls (cohesive powders reach about 0.45
// in DEM): a fill that would not reach the split height even this loosely packed is refused.
constexpr double kLoosestFraction = 0.35;
// Apparent solid fraction the fill is sized for (fill_count).
constexpr double kDensestFraction = 0.8;
// Contact-time limit of the time step at the fastest impact of the rainfall. The seed runs at
// 0.2 T_R, which for soft particles is 0.15-0.3 of the EEPA contact time (unloading stiffness
// k2 = 10 k1 at lambda_p = 0.9) at the 1-3 m/s impacts of the fill and about 0.1-0.15 at the
// blade's speeds; the engine's default of 0.1 would refuse the seed's own setting. The time-step
// study of docs/ft4.md (0.2 vs 0.05 T_R) is what shows the flow energy converged at this step.
constexpr double kMaxContactFraction = 0.35;

double pair_volume(double r, double ar) {
  return engine::pair_mass_properties(r, 2.0 * r * (ar - 1.0), 1.0).mass;
}

double particle_volume(const Ft4Options& o, double r) {
  return o.shape == "pair" ? pair_volume(r, o.aspect_ratio)
                           : 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

/// The preset with the particle radius the options ask for (particle_size effect).
Ft4Preset effective_preset(const Ft4Options& o) {
  Ft4Preset pre = ft4_preset(o.preset);
  pre.particle_radius *= o.radius_scale;
  return pre;
}

std::string split_method(const Ft4Options& o) {
  if (!o.split.empty()) return o.split;
  return ft4_preset(o.preset).sweep_split ? "sweep" : "delete";
}

long fill_count(const Ft4Options& o, const Ft4Parameters& p) {
  const Ft4Preset pre = effective_preset(o);
  if (o.blank) return 0;
  if (o.fill_mass > 0.0)
    return static_cast<long>(
        std::ceil(o.fill_mass / (p.rho_s * particle_volume(o, pre.particle_radius))));
  if (o.fill_pairs > 0) return o.fill_pairs;
  // Enough to reach the split height plus two particle lengths even at an apparent solid
  // fraction of 0.8: soft, slippery beds compress beyond random close packing (a micro bed of
  // pairs at mu_pp 0.2 and G = 0.2 MPa settled at 0.74); what lies above is split off.
  const double r = pre.particle_radius;
  const double bound = o.shape == "pair" ? r * o.aspect_ratio : r;
  const double volume = kDensestFraction * std::numbers::pi * o.vessel_radius * o.vessel_radius *
                        (o.split_height + 4.0 * bound);
  return static_cast<long>(std::ceil(volume / particle_volume(o, r)));
}

double blade_half_height(const engine::TriangleMesh& m) {
  double lo = 1e300, hi = -1e300;
  for (const Vec3& v : m.vertices) {
    lo = std::min(lo, v.z);
    hi = std::max(hi, v.z);
  }
  return std::max(-lo, 0.0);
}

} // namespace

void validate(const Ft4Options& o, const Ft4Parameters& params) {
  auto bad = [](const std::string& what) { throw InputError("FT4 options: " + what); };
  ft4_preset(o.preset);
  validate(o.effects, "FT4 options");
  validate_knobs("FT4 options", o.radius_scale, o.radius_spread, o.steel_adhesion);
  const Ft4Preset pre = effective_preset(o);
  validate(params, "FT4 parameters");
  validate(o.blade);
  if (!(o.tip_speed > 0.0) || o.tip_speed > 1.0)
    bad("tip speed " + fmt_g(o.tip_speed * 1e3, 6) + " mm/s is outside (0, 1000] mm/s");
  for (double v : o.sequence)
    if (!(v > 0.0) || v > 1.0)
      bad("sequence tip speed " + fmt_g(v * 1e3, 6) + " mm/s is outside (0, 1000] mm/s");
  if (o.conditioning && !(o.conditioning_tip_speed > 0.0 && o.conditioning_tip_speed <= 1.0))
    bad("conditioning tip speed must be in (0, 1000] mm/s");
  if (!(o.helix_angle_deg > 0.0 && o.helix_angle_deg < 90.0))
    bad("helix angle " + fmt_g(o.helix_angle_deg, 6) + " deg is outside (0, 90) deg");
  if (!(o.vessel_radius > o.blade.tip_radius))
    bad("vessel radius " + fmt_g(o.vessel_radius * 1e3, 6) +
        " mm must exceed the blade tip radius " + fmt_g(o.blade.tip_radius * 1e3, 6) + " mm");
  if (!(o.split_height > 0.0)) bad("split height must be > 0 mm");
  if (!(o.stroke > 0.0)) bad("stroke must be > 0 mm");
  // The blade tip must stay above the base at the end of the stroke.
  const double clearance = 2.0 * pre.particle_radius;
  if (o.stroke > o.split_height - clearance)
    bad("the bed (split height " + fmt_g(o.split_height * 1e3, 6) +
        " mm) is lower than the stroke " + fmt_g(o.stroke * 1e3, 6) + " mm plus a clearance of " +
        fmt_g(clearance * 1e3, 4) + " mm (two particle radii) above the base");
  if (!o.split.empty() && o.split != "delete" && o.split != "sweep")
    bad("split \"" + o.split + "\" is not one of delete, sweep");
  if (o.shape != "pair" && o.shape != "sphere") bad("shape must be pair or sphere");
  if (o.shape == "pair" && !(o.aspect_ratio >= 1.0 && o.aspect_ratio <= 2.0))
    bad("aspect ratio must be in [1, 2]");
  if (!(o.sample_rate > 0.0 && o.sample_rate <= 1000.0)) bad("sample rate must be in (0, 1000] Hz");
  if (o.fill_pairs < 0 || o.fill_mass < 0.0) bad("fill count and mass must be >= 0");
  if (o.time_step_fraction < 0.0 || o.time_step_fraction > 0.3)
    bad("time step fraction must be in (0, 0.3] of the Rayleigh time (0: the preset's)");
  if (!(o.settle_kinetic_energy > 0.0) || !(o.settle_max_time > 0.0))
    bad("settle kinetic energy and time limit must be > 0");
  if (o.split == "sweep" || (o.split.empty() && pre.sweep_split))
    if (!(o.sweep_speed > 0.0 && o.sweep_ramp > 0.0)) bad("sweep speed and ramp must be > 0");
  const long n = fill_count(o, params);
  const double r = pre.particle_radius;
  const double area = std::numbers::pi * o.vessel_radius * o.vessel_radius;
  if (o.blank) return;
  const double loosest = static_cast<double>(n) * particle_volume(o, r) / (kLoosestFraction * area);
  if (loosest < o.split_height)
    bad("a fill of " + std::to_string(n) + " particles reaches at most " + fmt_g(loosest * 1e3, 4) +
        " mm (solid fraction " + fmt_g(kLoosestFraction, 2) + "), lower than the split height " +
        fmt_g(o.split_height * 1e3, 4) + " mm: raise the fill count or mass");
}

nlohmann::json configuration(const Ft4Options& o) {
  const Ft4Preset pre = effective_preset(o);
  nlohmann::json blade = {{"tip_radius", o.blade.tip_radius}};
  blade["stl"] = o.blade_stl;
  nlohmann::json twist = nlohmann::json::array();
  for (const TwistPoint& t : o.blade.twist)
    twist.push_back({t.radius, t.angle});
  blade["geometry"] = {{"shaft_radius", o.blade.shaft_radius},
                       {"thickness", o.blade.thickness},
                       {"chord", o.blade.chord},
                       {"twist", twist},
                       {"handedness", o.blade.handedness == Handedness::right ? "right" : "left"},
                       {"shaft_length", o.blade.shaft_length ? *o.blade.shaft_length : 0.0},
                       {"radial_segments", o.blade.radial_segments},
                       {"chord_segments", o.blade.chord_segments}};
  nlohmann::json c = {
      {"experiment", "ft4_bfe"},
      {"preset",
       {{"name", pre.name},
        {"particle_radius", pre.particle_radius},
        {"shear_modulus", pre.shear_modulus}}},
      {"tip_speed", o.tip_speed},
      {"sequence", o.sequence},
      {"conditioning", o.conditioning},
      {"conditioning_tip_speed", o.conditioning_tip_speed},
      {"helix_angle_deg", o.helix_angle_deg},
      {"vessel_radius", o.vessel_radius},
      {"split_height", o.split_height},
      {"stroke", o.stroke},
      {"split", split_method(o)},
      {"sweep", {{"speed", o.sweep_speed}, {"ramp", o.sweep_ramp}}},
      {"fill_pairs", o.fill_pairs},
      {"fill_mass", o.fill_mass},
      {"shape", o.shape},
      {"aspect_ratio", o.aspect_ratio},
      {"settle", {{"kinetic_energy", o.settle_kinetic_energy}, {"max_time", o.settle_max_time}}},
      {"sample_rate", o.sample_rate},
      {"blade", blade},
      {"time_step_fraction",
       o.time_step_fraction > 0.0 ? o.time_step_fraction : pre.rayleigh_fraction}};
  // Added only when set, so that the identity of every run without them stays what it was.
  if (!o.effects.empty()) c["effects"] = to_json(o.effects);
  if (o.steel_adhesion.active())
    c["steel_adhesion"] = {{"surface_energy_ratio", o.steel_adhesion.surface_energy_ratio},
                           {"pull_off_ratio", o.steel_adhesion.pull_off_ratio}};
  if (o.radius_spread > 0.0) c["radius_spread"] = o.radius_spread;
  return c;
}

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// The FT4 run as a sequence of phases over one Simulation.
class Ft4Run {
public:
  Ft4Run(const Ft4Options& o, const Ft4Parameters& p, const Ft4ProgressFn& progress)
      : o_(o), p_(p), pre_(effective_preset(o)), progress_(progress) {}

  Ft4Result run();

private:
  engine::SimulationSetup build_setup();
  bool phase_ok(const engine::RunSummary& s, const std::string& phase);
  void begin_phase(const std::string& name) {
    phase_name_ = name;
    phase_wall_ = Clock::now();
    phase_sim_ = sim_->time();
    report(0.0);
  }
  void end_phase(const std::string& detail = "") {
    res_.phases.push_back(
        {phase_name_, sim_->time() - phase_sim_, seconds_since(phase_wall_), detail});
  }
  void report(double fraction) {
    if (progress_)
      progress_({phase_name_, std::clamp(fraction, 0.0, 1.0), sim_->time(), seconds_since(start_)});
  }
  /// Runs with the blade on a straight helix segment for `duration`; observer after each step.
  bool move_blade(const std::string& phase, double v_z, double omega, double duration,
                  const std::function<void()>& each_step = {});
  bool settle(const std::string& phase);
  /// Moves the resting blade so its lowest point is at z = low, in one jump (only through air).
  void place_blade(double low);
  bool split();
  void snapshot();
  double vessel_force() const;
  double shaft_torque(double omega) const;
  double blade_depth() const { return o_.split_height - blade_low_; }

  const Ft4Options& o_;
  const Ft4Parameters& p_;
  const Ft4Preset pre_;
  Ft4ProgressFn progress_;
  Ft4Result res_;
  std::unique_ptr<engine::Simulation> sim_;
  std::unique_ptr<engine::VtkSeries> vtk_;
  double next_vtk_ = 0.0;
  std::size_t w_base_ = 0, w_lower_ = 1, w_upper_ = 2;
  // Blade state: lowest point z, accumulated descent offset and rotation of its Motion.
  double blade_low_ = 0.0, blade_mid0_ = 0.0, blade_half_ = 0.0;
  Vec3 blade_offset_{};
  double blade_angle_ = 0.0;
  Clock::time_point start_ = Clock::now(), phase_wall_{};
  double phase_sim_ = 0.0;
  std::string phase_name_;
  long steps_before_ = 0;
};

engine::SimulationSetup Ft4Run::build_setup() {
  const double r = pre_.particle_radius;
  const double bound = (o_.shape == "pair" ? r * o_.aspect_ratio : r) * (1.0 + o_.radius_spread);
  const long n = fill_count(o_, p_);
  res_.filled_particles = n;
  const double region_radius = o_.vessel_radius - 1.02 * bound;
  const double bound_volume = 4.0 / 3.0 * std::numbers::pi * bound * bound * bound;
  const double region_height =
      static_cast<double>(n) * bound_volume /
      (kRainfallFraction * std::numbers::pi * region_radius * region_radius);
  const double z_top = bound + region_height + 2.0 * bound;
  const double top = z_top + 2.0 * bound;
  const double reach =
      o_.vessel_radius +
      (split_method(o_) == "sweep" ? o_.sweep_speed * o_.sweep_ramp + 0.01 : 0.005);

  const double mu_wall = p_.mu_pp;
  // Time step: the preset's fraction of the Rayleigh time (seed Eq. 16: 0.2 T_R).
  const double frac = o_.time_step_fraction > 0.0 ? o_.time_step_fraction : pre_.rayleigh_fraction;
  // The smallest sphere of a polydisperse fill sets the Rayleigh time.
  res_.rayleigh_time = engine::rayleigh_time(r * (1.0 - o_.radius_spread), p_.rho_s,
                                             pre_.shear_modulus, p_.poisson_ratio);
  const double dt = frac * res_.rayleigh_time;
  nlohmann::json sc = {
      {"name", "ft4"},
      {"seed", o_.seed},
      {"domain", {{"min", {-reach, -reach, -0.01}}, {"max", {reach, reach, top}}}},
      {"materials",
       {{{"name", "powder"},
         {"shear_modulus", pre_.shear_modulus},
         {"poisson_ratio", p_.poisson_ratio},
         {"density", p_.rho_s}},
        {{"name", "glass"},
         {"shear_modulus", kGlassG},
         {"poisson_ratio", kGlassNu},
         {"density", kGlassRho}},
        {{"name", "steel"},
         {"shear_modulus", kSteelG},
         {"poisson_ratio", kSteelNu},
         {"density", kSteelRho}}}},
      {"interactions",
       {{{"materials", {"powder", "powder"}},
         {"model", "eepa"},
         {"restitution", p_.e},
         {"friction", p_.mu_pp},
         {"rolling_friction", p_.mu_r},
         {"plasticity_ratio", p_.lambda_p},
         {"overlap_exponent", p_.n},
         {"adhesion_exponent", p_.x},
         {"pull_off_force", p_.f0},
         {"surface_energy", p_.surface_energy},
         {"tangential_stiffness_ratio", p_.K_tm}},
        // Hertz-Mindlin without adhesion at the walls (seed: the powder did not stick to glass or
        // steel); chi and psi are ratios to mu_pp (seed Table 4a).
        {{"materials", {"powder", "glass"}},
         {"restitution", p_.e},
         {"friction", p_.chi * mu_wall},
         {"rolling_friction", p_.mu_r}},
        {{"materials", {"powder", "steel"}},
         {"restitution", p_.e},
         {"friction", p_.psi * mu_wall},
         {"rolling_friction", p_.mu_r}}}},
      {"walls",
       {{{"name", "base"},
         {"type", "plane"},
         {"point", {0, 0, 0}},
         {"normal", {0, 0, 1}},
         {"material", "glass"}},
        {{"name", "vessel"},
         {"type", "cylinder"},
         {"point", {0, 0, 0}},
         {"axis", {0, 0, 1}},
         {"radius", o_.vessel_radius},
         {"axial_max", o_.split_height},
         {"material", "glass"}},
        {{"name", "vessel_upper"},
         {"type", "cylinder"},
         {"point", {0, 0, 0}},
         {"axis", {0, 0, 1}},
         {"radius", o_.vessel_radius},
         {"axial_min", o_.split_height},
         {"material", "glass"}}}},
      {"time_step",
       {{"dt", dt},
        {"max_rayleigh_fraction", std::max(0.3, frac)},
        {"max_contact_fraction", kMaxContactFraction},
        // Impacts: the free fall from the top of the rainfall region dominates.
        {"reference_speed", std::sqrt(2.0 * 9.81 * z_top)}}},
      {"duration", 0.0}};
  if (o_.steel_adhesion.active()) {
    // wall_adhesion (effects.hpp): the blade contact becomes EEPA with the powder's own law and
    // the scaled adhesion.
    nlohmann::json& steel = sc["interactions"][2];
    steel["model"] = "eepa";
    steel["plasticity_ratio"] = p_.lambda_p;
    steel["overlap_exponent"] = p_.n;
    steel["adhesion_exponent"] = p_.x;
    steel["pull_off_force"] = o_.steel_adhesion.pull_off_ratio * p_.f0;
    steel["surface_energy"] = o_.steel_adhesion.surface_energy_ratio * p_.surface_energy;
    steel["tangential_stiffness_ratio"] = p_.K_tm;
  }
  nlohmann::json gen = {{"count", n}, {"material", "powder"}};
  if (o_.radius_spread > 0.0) {
    gen["radius_min"] = r * (1.0 - o_.radius_spread);
    gen["radius_max"] = r * (1.0 + o_.radius_spread);
  } else {
    gen["radius"] = r;
  }
  gen["region"] = {{"type", "cylinder"},
                   {"center", {0, 0, 0}},
                   {"radius", region_radius},
                   {"z_min", 0.5 * bound},
                   {"z_max", z_top}};
  if (o_.shape == "pair") {
    gen["shape"] = "pair";
    gen["aspect_ratio"] = o_.aspect_ratio;
  }
  if (n > 0) sc["generate"] = nlohmann::json::array({gen});
  engine::Scenario scenario = engine::parse_scenario(sc, "ft4 setup");
  engine::SimulationSetup st = std::move(scenario.setup);

  st.threads = o_.threads;
  res_.dt = dt;

  // The blade: procedural or a user's STL, mid-plane at z = 0 in its own frame, placed so its
  // lowest point starts above the highest particle of the rainfall.
  BladeGeometry bg = o_.blade;
  if (o_.blade_resolution_from_preset) {
    const double h = 0.5 * r;
    bg.radial_segments = std::clamp(
        static_cast<int>(std::ceil((bg.tip_radius - bg.shaft_radius) / h)), 8, bg.radial_segments);
    bg.chord_segments = std::clamp(static_cast<int>(std::ceil(bg.chord / h)), 2, bg.chord_segments);
  }
  engine::TriangleMesh mesh =
      o_.blade_stl.empty() ? make_ft4_blade(bg) : engine::read_stl(o_.blade_stl);
  if (!mesh.finalized()) mesh.finalize();
  blade_half_ = blade_half_height(mesh);
  // Parked above the rainfall; moved down to the bed in one jump once the bed has settled
  // (place_blade), so no simulated time is spent on travel through air.
  const double park_low = std::max(z_top, o_.split_height + bound) + 2.0 * bound;
  blade_mid0_ = park_low + blade_half_;
  for (Vec3& v : mesh.vertices)
    v.z += blade_mid0_;
  mesh.finalize();
  blade_low_ = park_low;
  engine::MeshWall blade;
  blade.name = "blade";
  blade.material = 2;
  blade.grid = std::make_shared<engine::MeshGrid>(std::move(mesh));
  blade.motion.origin = {0.0, 0.0, blade_mid0_};
  blade.motion.axis = {0.0, 0.0, 1.0};
  blade.torque_point = {0.0, 0.0, blade_mid0_};
  blade.torque_axis = {0.0, 0.0, 1.0};
  st.meshes.push_back(std::move(blade));
  return st;
}

bool Ft4Run::phase_ok(const engine::RunSummary& s, const std::string& phase) {
  res_.steps = sim_->steps();
  if (s.status == engine::RunStatus::completed) return true;
  res_.ok = false;
  res_.reason = phase + ": " + engine::to_string(s.status) + ": " + s.reason;
  end_phase(res_.reason);
  return false;
}

void Ft4Run::snapshot() {
  if (!vtk_ || sim_->time() + 1e-12 < next_vtk_) return;
  vtk_->write(*sim_);
  next_vtk_ = sim_->time() + o_.vtk_interval;
}

double Ft4Run::vessel_force() const {
  // The load cell carries the whole vessel: base and wall below the split (the wall's vertical
  // force is its friction). The force on a wall is that of the particles on it; downward is
  // positive load.
  const auto& w = sim_->walls();
  return -(w[w_base_].force.z + w[w_lower_].force.z);
}

double Ft4Run::shaft_torque(double omega) const {
  // The motor drives the blade against the powder: the powder's torque on the blade opposes the
  // rotation, so the shaft torque is minus that torque along the rotation sense.
  const double sense = omega >= 0.0 ? 1.0 : -1.0;
  return -sense * sim_->meshes()[0].axial_torque();
}

bool Ft4Run::move_blade(const std::string& phase, double v_z, double omega, double duration,
                        const std::function<void()>& each_step) {
  engine::Motion m;
  m.origin = {0.0, 0.0, blade_mid0_};
  m.axis = {0.0, 0.0, 1.0};
  m.velocity = {0.0, 0.0, v_z};
  m.angular_velocity = omega;
  m.offset = blade_offset_;
  m.angle0 = blade_angle_;
  m.start = sim_->time();
  m.end = m.start + duration;
  sim_->set_mesh_motion(0, m);
  const double t0 = sim_->time(), low0 = blade_low_;
  const auto summary = sim_->run(duration, [&](const engine::Simulation& s) {
    blade_low_ = low0 + v_z * (s.time() - t0);
    if (each_step) each_step();
    snapshot();
    if (s.steps() % 200 == 0) report((s.time() - t0) / duration);
    return true;
  });
  // Stop exactly at the end of the segment (run() rounds the duration to whole steps).
  const double moved = sim_->time() - t0;
  blade_offset_ = blade_offset_ + Vec3{0.0, 0.0, v_z * moved};
  blade_angle_ += omega * moved;
  blade_low_ = low0 + v_z * moved;
  engine::Motion rest = m;
  rest.velocity = {};
  rest.angular_velocity = 0.0;
  rest.offset = blade_offset_;
  rest.angle0 = blade_angle_;
  rest.start = sim_->time();
  rest.end = rest.start;
  sim_->set_mesh_motion(0, rest);
  return phase_ok(summary, phase);
}

void Ft4Run::place_blade(double low) {
  blade_offset_ = blade_offset_ + Vec3{0.0, 0.0, low - blade_low_};
  blade_low_ = low;
  engine::Motion rest;
  rest.origin = {0.0, 0.0, blade_mid0_};
  rest.offset = blade_offset_;
  rest.angle0 = blade_angle_;
  sim_->set_mesh_motion(0, rest);
}

bool Ft4Run::settle(const std::string& phase) {
  engine::SettleOptions so;
  so.kinetic_energy = o_.settle_kinetic_energy;
  so.max_time = o_.settle_max_time;
  const double t0 = sim_->time();
  const auto r = sim_->settle(so, [&](const engine::Simulation& s) {
    snapshot();
    if (s.steps() % 500 == 0) report((s.time() - t0) / so.max_time);
    return true;
  });
  if (!phase_ok(r.run, phase)) return false;
  end_phase("ended by " + r.ended_by + ", kinetic energy " + fmt_g(r.kinetic_energy, 3) + " J");
  return true;
}

bool Ft4Run::split() {
  const engine::Bodies& b = sim_->bodies();
  const double r = pre_.particle_radius;
  const double bound = o_.shape == "pair" ? r * o_.aspect_ratio : r;
  double top = 0.0;
  for (std::size_t i = 0; i < b.size(); ++i)
    top = std::max(top, b.x[i].z + bound);
  res_.bed_height_mm = top * 1e3;
  if (!o_.blank && top < o_.split_height + bound) {
    res_.ok = false;
    res_.reason = "the settled bed (" + fmt_g(top * 1e3, 4) +
                  " mm) is lower than the split height " + fmt_g(o_.split_height * 1e3, 4) +
                  " mm plus a particle: fill more particles";
    end_phase(res_.reason);
    return false;
  }
  if (split_method(o_) == "sweep") {
    // Seed: the upper vessel is accelerated horizontally to sweep_speed over sweep_ramp, then
    // brought back the same way; its motion is approximated by ten constant-speed steps each
    // way. Particles it carries off the lower vessel's footprint are scraped off (removed).
    const int steps = 10;
    const double dtseg = o_.sweep_ramp / steps;
    Vec3 offset{};
    auto outside = [&](std::size_t i) {
      const Vec3& x = sim_->bodies().x[i];
      return x.z > o_.split_height && std::hypot(x.x, x.y) > o_.vessel_radius - bound;
    };
    for (int dir = 0; dir < 2; ++dir)
      for (int k = 0; k < steps; ++k) {
        const double v =
            o_.sweep_speed * (dir == 0 ? (k + 0.5) / steps : -(steps - k - 0.5) / steps);
        engine::Motion m;
        m.velocity = {v, 0.0, 0.0};
        m.offset = offset;
        m.start = sim_->time();
        m.end = m.start + dtseg;
        sim_->set_wall_motion(w_upper_, m);
        const double t0 = sim_->time();
        const auto s = sim_->run(dtseg, [&](const engine::Simulation&) {
          snapshot();
          return true;
        });
        if (!phase_ok(s, "split")) return false;
        offset = offset + Vec3{v * (sim_->time() - t0), 0.0, 0.0};
        sim_->remove_bodies(outside);
        report((dir * steps + k + 1.0) / (2.0 * steps));
      }
    engine::Motion still;
    still.offset = offset;
    sim_->set_wall_motion(w_upper_, still);
  }
  // What remains above the split plane is scraped off (the instrument's split removes it).
  const std::size_t removed =
      sim_->remove_bodies([&](std::size_t i) { return sim_->bodies().x[i].z > o_.split_height; });
  const engine::Bodies& kept = sim_->bodies();
  double mass = 0.0;
  for (std::size_t i = 0; i < kept.size(); ++i)
    mass += kept.m[i];
  res_.bed_mass_kg = mass;
  res_.bed_particles = static_cast<long>(kept.size());
  res_.bulk_density =
      mass / (std::numbers::pi * o_.vessel_radius * o_.vessel_radius * o_.split_height);
  end_phase("method " + split_method(o_) + ", removed " + std::to_string(removed) +
            " particles above " + fmt_g(o_.split_height * 1e3, 4) + " mm");
  return true;
}

Ft4Result Ft4Run::run() {
  start_ = Clock::now();
  res_.parameters = p_;
  sim_ = std::make_unique<engine::Simulation>(build_setup());
  if (!o_.vtk_dir.empty()) {
    engine::VtkSeriesOptions vo;
    vo.rewrite_static_walls = true;
    vo.wall_extent = 2.0 * o_.vessel_radius;
    vtk_ = std::make_unique<engine::VtkSeries>(o_.vtk_dir, "ft4", vo);
  }
  phase_name_ = "fill";
  phase_wall_ = start_;
  phase_sim_ = 0.0;
  snapshot();
  end_phase(std::to_string(res_.filled_particles) + " " + o_.shape + "s rained in");

  begin_phase("settle");
  if (!settle("settle")) return res_;
  begin_phase("split");
  if (!split()) return res_;
  begin_phase("settle after split");
  if (!settle("settle after split")) return res_;

  const double alpha = o_.helix_angle_deg * std::numbers::pi / 180.0;
  const double R = o_.blade.tip_radius;
  const double window = 1.0 / o_.sample_rate;
  const std::vector<double> speeds =
      o_.sequence.empty() ? std::vector<double>{o_.tip_speed} : o_.sequence;
  for (std::size_t k = 0; k < speeds.size(); ++k) {
    const std::string tag = speeds.size() > 1 ? " " + std::to_string(k + 1) : "";
    const Helix h = helix(speeds[k], R, alpha);
    // Approach: from the parked height to the bed surface plus one particle and two windows'
    // travel, so the tare window sees the blade in air.
    const double r = pre_.particle_radius;
    const double bound = o_.shape == "pair" ? r * o_.aspect_ratio : r;
    const double approach_start = o_.split_height + bound + 2.0 * window * h.v_z;
    if (blade_low_ > approach_start) place_blade(approach_start);
    if (o_.conditioning) {
      const Helix c = helix(o_.conditioning_tip_speed, R, alpha);
      begin_phase("conditioning" + tag);
      const double down = blade_low_ - (o_.split_height - o_.stroke);
      if (!move_blade("conditioning" + tag, -c.v_z, -c.omega, down / c.v_z)) return res_;
      if (!move_blade("conditioning" + tag, c.v_z, -c.omega, down / c.v_z)) return res_;
      end_phase("down clockwise (slicing) and up at " + fmt_g(o_.conditioning_tip_speed * 1e3, 4) +
                " mm/s");
    }
    begin_phase("approach" + tag);
    // The last window before the blade reaches the bed surface gives the tare.
    double tare_sum = 0.0;
    long tare_n = 0;
    const double tare_from = o_.split_height + bound + window * h.v_z;
    if (!move_blade("approach" + tag, -h.v_z, h.omega,
                    (blade_low_ - (o_.split_height + bound)) / h.v_z, [&] {
                      if (blade_low_ <= tare_from) {
                        tare_sum += vessel_force();
                        ++tare_n;
                      }
                    }))
      return res_;
    const double tare = tare_n ? tare_sum / static_cast<double>(tare_n) : vessel_force();
    end_phase("tare " + fmt_g(tare, 5) + " N over " + std::to_string(tare_n) + " steps");

    // The stroke: the depth is measured from the bed surface (split height) to the blade tip.
    // It starts one particle above the surface, so the first samples show the contact begin.
    begin_phase("test" + tag);
    Ft4Test test;
    test.tip_speed = speeds[k];
    test.v_z = h.v_z;
    test.omega = h.omega;
    test.tare_N = tare;
    const double t_start = sim_->time();
    WindowAverager avg(t_start, window);
    std::vector<WindowMean> means;
    WindowMean wm;
    double blade_work = 0.0;
    const double dt = sim_->dt();
    const double duration = (blade_low_ - (o_.split_height - o_.stroke)) / h.v_z;
    if (!move_blade("test" + tag, -h.v_z, h.omega, duration, [&] {
          const double fz = sim_->meshes()[0].force.z;
          blade_work += fz * h.v_z * dt;
          if (avg.add(sim_->time(), blade_depth(), vessel_force(), shaft_torque(h.omega), fz, wm))
            means.push_back(wm);
        }))
      return res_;
    double ec = 0.0;
    for (const WindowMean& m : means) {
      if (m.depth < 0.0) continue; // the blade still above the surface: no flow energy
      const double ef = flow_energy_increment(m.force - tare, m.torque, R, alpha, h.v_z * window);
      ec += ef;
      test.curve.push_back({m.t_mid - t_start, m.depth * 1e3, m.force - tare, m.torque, ef * 1e3,
                            ec * 1e3, m.blade_fz});
    }
    test.E_T_mJ = ec * 1e3;
    test.blade_work_mJ = blade_work * 1e3;
    res_.tests.push_back(test);
    end_phase("E_T " + fmt_g(test.E_T_mJ, 5) + " mJ, " + std::to_string(test.curve.size()) +
              " samples");
    // Retract: up, clockwise (slicing), at the test's helix, back above the bed.
    if (k + 1 < speeds.size()) {
      begin_phase("retract" + tag);
      const double up = approach_start - blade_low_;
      const double vup = std::max(h.v_z, 0.02);
      if (!move_blade("retract" + tag, vup, -h.omega * vup / h.v_z, up / vup)) return res_;
      end_phase();
    }
  }
  if (vtk_) {
    vtk_->write(*sim_);
    vtk_->finish();
  }
  res_.steps = sim_->steps();
  res_.wall_time = seconds_since(start_);
  return res_;
}

} // namespace

Ft4Result run_ft4(const Ft4Options& options, const Ft4Parameters& params,
                  const Ft4ProgressFn& progress) {
  // Effects first (they may change the particle size the set is rescaled to); the run then
  // sees only their knobs.
  Ft4Options o = options;
  Ft4Parameters given = params;
  validate(o.effects, "FT4 options");
  apply_effects(o.effects, o, given);
  o.effects.clear();
  std::string warning;
  const Ft4Parameters p = rescaled(given, effective_preset(o), &warning);
  validate(o, p);
  Ft4Run run(o, p, progress);
  Ft4Result r = run.run();
  r.rescale_warning = warning;
  return r;
}

nlohmann::json summary_json(const Ft4Result& r, const Ft4Options& o) {
  nlohmann::json tests = nlohmann::json::array();
  for (const Ft4Test& t : r.tests)
    tests.push_back({{"tip_speed_mm_s", t.tip_speed * 1e3},
                     {"v_z_mm_s", t.v_z * 1e3},
                     {"omega_rad_s", t.omega},
                     {"tare_N", t.tare_N},
                     {"E_T_mJ", t.E_T_mJ},
                     {"blade_axial_work_mJ", t.blade_work_mJ},
                     {"samples", t.curve.size()}});
  nlohmann::json phases = nlohmann::json::array();
  for (const Ft4Phase& p : r.phases)
    phases.push_back({{"name", p.name},
                      {"sim_time_s", p.sim_time},
                      {"wall_time_s", p.wall_time},
                      {"detail", p.detail}});
  nlohmann::json j = {{"experiment", "ft4_bfe"},
                      {"status", r.ok ? "completed" : "failed"},
                      {"reason", r.reason},
                      {"preset", o.preset},
                      {"seed", o.seed},
                      {"E_T_mJ", r.tests.empty() ? 0.0 : r.tests.back().E_T_mJ},
                      {"bulk_density_kg_m3", r.bulk_density},
                      {"bed_mass_g", r.bed_mass_kg * 1e3},
                      {"bed_particles", r.bed_particles},
                      {"filled_particles", r.filled_particles},
                      {"bed_height_before_split_mm", r.bed_height_mm},
                      {"time_step_s", r.dt},
                      {"rayleigh_time_s", r.rayleigh_time},
                      {"blank", o.blank},
                      {"blade_resolution_from_preset", o.blade_resolution_from_preset},
                      {"time_step_fraction", r.rayleigh_time > 0 ? r.dt / r.rayleigh_time : 0.0},
                      {"steps", r.steps},
                      {"wall_time_s", r.wall_time},
                      {"tests", tests},
                      {"phases", phases},
                      {"parameters", to_json(r.parameters)},
                      {"configuration", configuration(o)}};
  if (!r.rescale_warning.empty()) j["warning"] = r.rescale_warning;
  return j;
}

namespace {
void write_curve(const Ft4Test& t, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw InputError(path + ": cannot write");
  out << "depth_mm,F_N,T_Nm,Ef_mJ,Ec_mJ\n";
  for (const Ft4Sample& s : t.curve)
    out << fmt_g(s.depth_mm, 8) << ',' << fmt_g(s.F_N, 8) << ',' << fmt_g(s.T_Nm, 8) << ','
        << fmt_g(s.Ef_mJ, 8) << ',' << fmt_g(s.Ec_mJ, 8) << '\n';
  if (!out) throw InputError(path + ": cannot write");
}
} // namespace

void write_ft4_outputs(const Ft4Result& r, const Ft4Options& o, const std::string& dir) {
  std::filesystem::create_directories(dir);
  if (!r.tests.empty()) write_curve(r.tests.back(), dir + "/curve.csv");
  if (r.tests.size() > 1)
    for (std::size_t k = 0; k < r.tests.size(); ++k)
      write_curve(r.tests[k], dir + "/curve_" + std::to_string(k + 1) + ".csv");
  std::ofstream out(dir + "/summary.json");
  out << summary_json(r, o).dump(2) << "\n";
  if (!out) throw InputError(dir + "/summary.json: cannot write");
}

} // namespace demcal::experiments
