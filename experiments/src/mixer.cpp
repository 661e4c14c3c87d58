#include "demcal/experiments/mixer.hpp"

#include "demcal/experiments/effects.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <numbers>
#include <sstream>
#include <unordered_map>

#include "demcal/engine/mesh.hpp"
#include "demcal/engine/scenario.hpp"
#include "demcal/engine/vtk.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::experiments {

using engine::Vec3;

namespace {

// Stainless steel of vessel, shaft and paddles (seed section 6.1: "entirely made of stainless
// steel"; Table 3's values are lost): handbook E = 193 GPa, nu = 0.29, rho = 8000 kg/m^3.
constexpr double kSteelNu = 0.29, kSteelG = 193e9 / (2.0 * 1.29), kSteelRho = 8000.0;
// A settled bed of pairs is never looser than this solid fraction (as for the FT4: cohesive DEM
// powders reach about 0.45): a fill whose bulk volume at it exceeds the vessel's free volume
// cannot be held.
constexpr double kLoosestFraction = 0.35;
// Contact-time limit at the fastest impact of the rainfall, as for the FT4 (docs/ft4.md): EEPA's
// unloading stiffness k2 = 10 k1 at lambda_p = 0.9 makes the engine's default 0.1 refuse 0.07 T_R.
constexpr double kMaxContactFraction = 0.35;
// Random sequential addition gives up after this many consecutive rejected candidates.
constexpr long kMaxPlacementFailures = 20000;

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double cg_width(const MixerOptions& o) {
  return o.cg_width > 0.0 ? o.cg_width : mixer_preset(o.preset).cg_width;
}
double field_spacing(const MixerOptions& o) {
  return o.field_spacing > 0.0 ? o.field_spacing : mixer_preset(o.preset).field_spacing;
}
double axial_bin(const MixerOptions& o) {
  return o.axial_bin > 0.0 ? o.axial_bin : mixer_preset(o.preset).axial_bin;
}
std::vector<double> sampling_points(const MixerOptions& o) {
  return o.sampling_points.empty() ? default_sampling_points(o.geometry.vessel_length)
                                   : o.sampling_points;
}

/// Moller-Trumbore: does the ray x + t d, t > 0, cross triangle (a, b, c)?
bool ray_hits(const Vec3& x, const Vec3& d, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 e1 = b - a, e2 = c - a;
  const Vec3 p = cross(d, e2);
  const double det = dot(e1, p);
  if (std::abs(det) < 1e-18) return false;
  const double inv = 1.0 / det;
  const Vec3 s = x - a;
  const double u = dot(s, p) * inv;
  if (u < 0.0 || u > 1.0) return false;
  const Vec3 q = cross(s, e1);
  const double v = dot(d, q) * inv;
  if (v < 0.0 || u + v > 1.0) return false;
  return dot(e2, q) * inv > 0.0;
}

/// The closed solids a mesh is the union of (the procedural agitator overlaps a blade, an arm and
/// the shaft; an STL may hold several bodies): connected components of faces sharing vertices.
struct Solids {
  const engine::MeshGrid* grid = nullptr;
  std::vector<int> face_solid;
  int count = 0;
};

Solids index_solids(const engine::MeshGrid& grid) {
  const engine::TriangleMesh& m = grid.mesh();
  std::vector<std::uint32_t> parent(m.vertices.size());
  for (std::size_t i = 0; i < parent.size(); ++i)
    parent[i] = static_cast<std::uint32_t>(i);
  auto find = [&](std::uint32_t v) {
    while (parent[v] != v)
      v = parent[v] = parent[parent[v]];
    return v;
  };
  for (const auto& f : m.faces) {
    const std::uint32_t r0 = find(f[0]);
    parent[find(f[1])] = r0;
    parent[find(f[2])] = r0;
  }
  Solids s;
  s.grid = &grid;
  std::vector<int> label(parent.size(), -1);
  for (const auto& f : m.faces) {
    const std::uint32_t root = find(f[0]);
    if (label[root] < 0) label[root] = s.count++;
    s.face_solid.push_back(label[root]);
  }
  return s;
}

/// Whether x lies inside any of the closed solids: the parity of each solid's crossings of a ray
/// in a direction that no face of the procedural geometry contains (so grazing hits are unlikely).
bool inside_solids(const Solids& s, const Vec3& x) {
  const Vec3 lo = s.grid->lower(), hi = s.grid->upper();
  if (x.x < lo.x || x.y < lo.y || x.z < lo.z || x.x > hi.x || x.y > hi.y || x.z > hi.z)
    return false;
  const engine::TriangleMesh& m = s.grid->mesh();
  const Vec3 d = normalized(Vec3{0.1234, 0.2345, 1.0});
  std::vector<int> hits(static_cast<std::size_t>(s.count), 0);
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    const auto& t = m.faces[f];
    if (ray_hits(x, d, m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]))
      ++hits[static_cast<std::size_t>(s.face_solid[f])];
  }
  return std::any_of(hits.begin(), hits.end(), [](int h) { return h % 2 == 1; });
}

} // namespace

const std::vector<MixerPreset>& mixer_presets() {
  // 1.2 kg of powder at rho_s about 1450 kg/m^3 is 0.83 l of solid: 5.728 r^3 per pair of aspect
  // ratio 1.25 gives about 340 pairs at 7.5 mm, 3400 at 3.5 mm, 43000 at 1.5 mm and 5.3 million
  // at 0.3 mm. Shear moduli: the softest keeping overlaps near 1 % of the radius under a 70 mm
  // bed and the paddles' 0.45 m/s (as the FT4 presets). The coarse-graining width is one sphere
  // diameter (Goldhirsch's plateau is reached near the particle size).
  static const std::vector<MixerPreset> presets = {
      {"micro",
       7.5e-3,
       0.2e6,
       0.07,
       {0.5, 1.0},
       0.015,
       0.015,
       0.010,
       "tests: about 340 pairs of 15 mm spheres (the full 1.2 kg, not scaled), seconds"},
      {"quick",
       3.5e-3,
       1.0e6,
       0.07,
       {1.0, 2.0, 4.0, 6.0},
       0.007,
       0.007,
       0.005,
       "about 3400 pairs of 7 mm spheres; the default schedule within 15 minutes on 2 cores"},
      {"standard",
       1.5e-3,
       5.0e6,
       0.07,
       {2.0, 5.0, 10.0, 20.0, 30.0},
       0.003,
       0.005,
       0.0025,
       "about 43000 pairs of 3 mm spheres, hours on a workstation"},
      {"paper",
       0.30e-3,
       10.0e6,
       0.07,
       {5.0, 10.0, 20.0, 40.0, 60.0},
       0.001,
       0.0025,
       0.001,
       "the seed's particle scale (about 5 million pairs), for clusters"},
  };
  return presets;
}

const MixerPreset& mixer_preset(const std::string& name) {
  std::string list;
  for (const MixerPreset& p : mixer_presets()) {
    if (p.name == name) return p;
    list += (list.empty() ? "" : ", ") + p.name;
  }
  throw InputError("unknown mixer fidelity preset \"" + name + "\" (allowed: " + list + ")");
}

CrossRule parse_cross_rule(const std::string& name) {
  if (name == "average") return CrossRule::average;
  if (name == "geometric") return CrossRule::geometric;
  if (name == "first") return CrossRule::first;
  if (name == "second") return CrossRule::second;
  throw InputError("cross-material rule \"" + name +
                   "\" is unknown (allowed: average, geometric, first, second)");
}

const char* to_string(CrossRule r) {
  switch (r) {
  case CrossRule::average:
    return "average";
  case CrossRule::geometric:
    return "geometric";
  case CrossRule::first:
    return "first";
  case CrossRule::second:
    return "second";
  }
  return "?";
}

Ft4Parameters cross_parameters(const Ft4Parameters& a, const Ft4Parameters& b, CrossRule rule) {
  if (rule == CrossRule::first) return a;
  if (rule == CrossRule::second) return b;
  Ft4Parameters c = a;
  c.material = a.material + "+" + b.material;
  c.source = std::string(to_string(rule)) + " of the two powders' sets";
  auto mean = [](double x, double y) { return 0.5 * (x + y); };
  auto geo = [](double x, double y) { return std::sqrt(x * y); };
  const bool g = rule == CrossRule::geometric;
  c.e = g ? geo(a.e, b.e) : mean(a.e, b.e);
  c.mu_pp = g ? geo(a.mu_pp, b.mu_pp) : mean(a.mu_pp, b.mu_pp);
  c.f0 = g ? -geo(-a.f0, -b.f0) : mean(a.f0, b.f0);
  c.surface_energy =
      g ? geo(a.surface_energy, b.surface_energy) : mean(a.surface_energy, b.surface_energy);
  c.mu_r = g ? geo(a.mu_r, b.mu_r) : mean(a.mu_r, b.mu_r);
  c.lambda_p = mean(a.lambda_p, b.lambda_p);
  c.K_tm = mean(a.K_tm, b.K_tm);
  c.x = mean(a.x, b.x);
  c.n = mean(a.n, b.n);
  c.chi = mean(a.chi, b.chi);
  c.psi = mean(a.psi, b.psi);
  c.rho_s = mean(a.rho_s, b.rho_s);
  c.poisson_ratio = mean(a.poisson_ratio, b.poisson_ratio);
  return c;
}

std::optional<Lab> default_colour(const std::string& name) {
  // Illustrative CIELAB values of the three colours of the seed's zeolite (no measurement is
  // published, NOTES.md section 1): a light pink, an off-white and a mid blue (docs/mixer.md).
  if (name == "pink") return Lab{72.0, 28.0, 4.0};
  if (name == "white") return Lab{94.0, 0.5, 3.0};
  if (name == "blue") return Lab{52.0, -4.0, -32.0};
  return std::nullopt;
}

std::optional<std::pair<Lab, std::string>> material_colour(const MaterialFile& m) {
  const JsonNode root(m.json, m.file);
  if (root.has("facts")) {
    const JsonNode facts = root.child("facts");
    if (facts.has("colour_cielab")) {
      const JsonNode c = facts.child("colour_cielab");
      const JsonNode v = c.has("value") ? c.child("value") : c;
      Lab lab;
      if (v.raw().is_array()) {
        if (v.size() != 3) v.fail("expected [L, a, b]");
        lab = {v.at(0).as_number(Range::closed(0.0, 100.0)),
               v.at(1).as_number(Range::closed(-200.0, 200.0)),
               v.at(2).as_number(Range::closed(-200.0, 200.0))};
      } else {
        lab = {v.number("L", Range::closed(0.0, 100.0)),
               v.number("a", Range::closed(-200.0, 200.0)),
               v.number("b", Range::closed(-200.0, 200.0))};
      }
      return std::make_pair(lab, c.string("source", m.file + " facts.colour_cielab"));
    }
    if (facts.has("colour") && facts.child("colour").has("value") &&
        facts.child("colour").child("value").raw().is_string())
      if (const auto d = default_colour(facts.child("colour").string("value")))
        return std::make_pair(*d, "demcal default for \"" + facts.child("colour").string("value") +
                                      "\" (illustrative, not measured; docs/mixer.md)");
  }
  return std::nullopt;
}

std::vector<double> mixer_stops(const MixerOptions& o) {
  return o.stops.empty() ? mixer_preset(o.preset).stops : o.stops;
}

Ft4Parameters rescaled_to_mixer(const Ft4Parameters& p, const MixerPreset& to,
                                std::string* warning) {
  if (warning) warning->clear();
  const Ft4Preset& from = ft4_preset(p.preset);
  const double s = to.particle_radius / from.particle_radius;
  Ft4Parameters out = p;
  if (s == 1.0) return out;
  out.f0 = p.f0 * s * s;
  out.surface_energy = p.surface_energy * s;
  if (warning)
    *warning = "parameter set " + (p.material.empty() ? std::string() : p.material + " ") +
               "was made at the " + from.name +
               " preset (r = " + fmt_g(from.particle_radius * 1e3, 4) +
               " mm); rescaled to the mixer's " + to.name +
               " preset (r = " + fmt_g(to.particle_radius * 1e3, 4) + " mm, ratio " + fmt_g(s, 4) +
               "): f0 " + fmt_g(p.f0, 4) + " -> " + fmt_g(out.f0, 4) + " N, surface_energy " +
               fmt_g(p.surface_energy, 4) + " -> " + fmt_g(out.surface_energy, 4) + " J/m^2";
  return out;
}

void validate(const MixerOptions& o, const MixerPowder& a, const MixerPowder& b) {
  auto bad = [](const std::string& what) { throw InputError("mixer options: " + what); };
  mixer_preset(o.preset);
  validate(o.effects, "mixer options");
  validate_knobs("mixer options", o.radius_scale, o.radius_spread, o.steel_adhesion);
  if (!(o.cross_cohesion_factor >= 0.0 && o.cross_cohesion_factor <= 10.0) ||
      !(o.cross_friction_factor > 0.0 && o.cross_friction_factor <= 10.0))
    bad("cross-contact factors must be in [0, 10] (cohesion) and (0, 10] (friction)");
  const MixerPreset pre = effective_mixer_preset(o);
  validate(a.parameters, "powder A (" + a.name + ") parameters");
  validate(b.parameters, "powder B (" + b.name + ") parameters");
  validate(o.geometry);
  if (!std::isfinite(o.rpm) || !(o.rpm > 0.0) || o.rpm > 300.0)
    bad("rpm " + fmt_g(o.rpm, 6) + " is outside (0, 300] rev/min");
  const std::vector<double> stops = mixer_stops(o);
  if (stops.empty()) bad("no stops given");
  for (std::size_t k = 0; k < stops.size(); ++k) {
    if (!std::isfinite(stops[k]) || !(stops[k] > 0.0) || stops[k] > 3600.0)
      bad("stop " + std::to_string(k + 1) + " at " + fmt_g(stops[k], 6) +
          " s is outside (0, 3600] s");
    if (k > 0 && !(stops[k] > stops[k - 1]))
      bad("stops must increase: stop " + std::to_string(k + 1) + " at " + fmt_g(stops[k], 6) +
          " s follows " + fmt_g(stops[k - 1], 6) + " s");
  }
  for (const MixerPowder* p : {&a, &b})
    if (!std::isfinite(p->mass) || !(p->mass > 0.0) || p->mass > 100.0)
      bad("mass of " + p->name + " " + fmt_g(p->mass * 1e3, 6) + " g is outside (0, 100000] g");
  if (!(o.aspect_ratio >= 1.0 && o.aspect_ratio <= 2.0)) bad("aspect ratio must be in [1, 2]");
  if (!(o.settle_kinetic_energy > 0.0) || !(o.settle_max_time > 0.0))
    bad("settle kinetic energy and time limit must be > 0");
  if (o.time_step_fraction < 0.0 || o.time_step_fraction > 0.3)
    bad("time step fraction must be in (0, 0.3] of the Rayleigh time (0: the preset's)");
  if (o.lattice_nx < 1 || o.lattice_nx > 1000 || o.lattice_ny < 1 || o.lattice_ny > 1000)
    bad("lattice size must be in [1, 1000] x [1, 1000] cells");
  if (!(o.surface_depth > 0.0) || !(o.full_depth > 0.0)) bad("sampling depths must be > 0 mm");
  if (!(o.scoop.diameter > 0.0) || !(o.scoop.depth > 0.0))
    bad("scoop diameter and depth must be > 0 mm");
  const std::vector<double> pts = sampling_points(o);
  const double half = 0.5 * o.geometry.vessel_length;
  for (std::size_t k = 0; k < pts.size(); ++k) {
    if (!(std::abs(pts[k]) < half))
      bad("sampling point " + std::to_string(k + 1) + " at " + fmt_g(pts[k] * 1e3, 6) +
          " mm is outside the vessel (|x| < " + fmt_g(half * 1e3, 6) + " mm)");
    if (k > 0 && !(pts[k] > pts[k - 1])) bad("sampling points must be in ascending order");
  }
  if (!(std::abs(o.sampling_y) < o.geometry.vessel_radius))
    bad("sampling y must lie inside the vessel");
  if (o.central_points.empty()) bad("the central region needs at least one sampling point");
  for (int p : o.central_points)
    if (p < 1 || p > static_cast<int>(pts.size()))
      bad("central sampling point " + std::to_string(p) + " is outside [1, " +
          std::to_string(pts.size()) + "]");
  if (o.colour_mixing == ColourMixing::power &&
      !(o.colour_exponent > 0.0 && o.colour_exponent < 100))
    bad("colour exponent must be in (0, 100)");
  if (!(o.cg_width >= 0.0) || !(o.field_spacing >= 0.0) || !(o.axial_bin >= 0.0))
    bad("coarse-graining width and grid spacings must be >= 0 (0: the preset's)");
  if (!(o.cg_cutoff >= 1.0 && o.cg_cutoff <= 10.0))
    bad("coarse-graining cutoff must be in [1, 10]");
  if (!(o.field_interval > 0.0) || !(o.profile_interval > 0.0) || !(o.torque_interval > 0.0))
    bad("sampling intervals must be > 0 s");
  if (!(o.min_solid_fraction > 0.0 && o.min_solid_fraction < 1.0))
    bad("minimum solid fraction must be in (0, 1)");
  if (!o.vtk_dir.empty() && !(o.vtk_interval > 0.0)) bad("VTK interval must be > 0 s");
  if (o.blank) return;
  // The fill: at its loosest plausible packing it must fit in the vessel less the agitator.
  const MixerGeometry& g = o.geometry;
  const double vessel = std::numbers::pi * g.vessel_radius * g.vessel_radius * g.vessel_length;
  const double shaft =
      std::numbers::pi * 0.25 * g.shaft_diameter * g.shaft_diameter * g.vessel_length;
  const double paddles = g.paddle_count * g.paddle_width * g.paddle_height * g.paddle_thickness;
  const double free = vessel - shaft - paddles;
  const double bulk =
      (a.mass / a.parameters.rho_s + b.mass / b.parameters.rho_s) / kLoosestFraction;
  if (bulk > free)
    bad("a fill of " + fmt_g(a.mass * 1e3, 6) + " g + " + fmt_g(b.mass * 1e3, 6) +
        " g takes up to " + fmt_g(bulk * 1e3, 4) + " l (solid fraction " +
        fmt_g(kLoosestFraction, 2) + "), more than the vessel's free volume " +
        fmt_g(free * 1e3, 4) + " l: reduce the masses");
  // Each powder is rained into its half.
  for (const MixerPowder* p : {&a, &b}) {
    const double v = p->mass / p->parameters.rho_s / kLoosestFraction;
    if (v > 0.5 * free)
      bad("the fill of " + p->name + " (" + fmt_g(p->mass * 1e3, 6) + " g, up to " +
          fmt_g(v * 1e3, 4) + " l) does not fit in its half of the vessel (" +
          fmt_g(0.5 * free * 1e3, 4) + " l): the lateral fill needs each powder in one half");
  }
  (void)pre;
}

MixerPreset effective_mixer_preset(const MixerOptions& o) {
  MixerPreset pre = mixer_preset(o.preset);
  pre.particle_radius *= o.radius_scale;
  return pre;
}

Ft4Parameters simulated_cross_parameters(const MixerOptions& o, const Ft4Parameters& a,
                                         const Ft4Parameters& b) {
  Ft4Parameters c = cross_parameters(a, b, o.cross_rule);
  c.f0 *= o.cross_cohesion_factor;
  c.surface_energy *= o.cross_cohesion_factor;
  c.mu_pp *= o.cross_friction_factor;
  return c;
}

nlohmann::json configuration(const MixerOptions& o) {
  const MixerPreset pre = effective_mixer_preset(o);
  nlohmann::json c = {
      {"experiment", "mlh12_mixer"},
      {"preset",
       {{"name", pre.name},
        {"particle_radius", pre.particle_radius},
        {"shear_modulus", pre.shear_modulus}}},
      {"geometry", to_json(o.geometry)},
      {"agitator_stl", o.agitator_stl},
      {"rpm", o.rpm},
      {"stops_s", mixer_stops(o)},
      {"cross_rule", to_string(o.cross_rule)},
      {"aspect_ratio", o.aspect_ratio},
      {"settle", {{"kinetic_energy", o.settle_kinetic_energy}, {"max_time", o.settle_max_time}}},
      {"time_step_fraction",
       o.time_step_fraction > 0.0 ? o.time_step_fraction : pre.rayleigh_fraction},
      {"blank", o.blank},
      {"lattice", {o.lattice_nx, o.lattice_ny}},
      {"surface_depth_mm", o.surface_depth * 1e3},
      {"full_depth_mm", o.full_depth * 1e3},
      {"sampling_points_mm",
       [&] {
         std::vector<double> mm;
         for (double x : sampling_points(o))
           mm.push_back(x * 1e3);
         return mm;
       }()},
      {"sampling_y_mm", o.sampling_y * 1e3},
      {"central_points", o.central_points},
      {"scoop", {{"diameter_mm", o.scoop.diameter * 1e3}, {"depth_mm", o.scoop.depth * 1e3}}},
      {"colour_mixing", to_string(o.colour_mixing)},
      {"colour_exponent", o.colour_exponent},
      {"coarse_graining",
       {{"width_mm", cg_width(o) * 1e3},
        {"cutoff_widths", o.cg_cutoff},
        {"mean_field", to_string(o.mean_field)},
        {"field_spacing_mm", field_spacing(o) * 1e3},
        {"axial_bin_mm", axial_bin(o) * 1e3},
        {"min_solid_fraction", o.min_solid_fraction}}},
      {"intervals_s",
       {{"field", o.field_interval},
        {"profile", o.profile_interval},
        {"torque", o.torque_interval}}}};
  // Added only when set, so that the identity of every run without them stays what it was.
  if (!o.effects.empty()) c["effects"] = to_json(o.effects);
  if (o.steel_adhesion.active())
    c["steel_adhesion"] = {{"surface_energy_ratio", o.steel_adhesion.surface_energy_ratio},
                           {"pull_off_ratio", o.steel_adhesion.pull_off_ratio}};
  if (o.cross_cohesion_factor != 1.0 || o.cross_friction_factor != 1.0)
    c["cross_factors"] = {{"cohesion", o.cross_cohesion_factor},
                          {"friction", o.cross_friction_factor}};
  if (o.radius_spread > 0.0) c["radius_spread"] = o.radius_spread;
  return c;
}

engine::Motion agitator_motion(double omega, double t0, double angle0, double duration) {
  engine::Motion m;
  m.origin = {0.0, 0.0, 0.0};
  m.axis = {1.0, 0.0, 0.0};
  m.angular_velocity = omega;
  m.angle0 = angle0;
  m.start = t0;
  m.end = omega == 0.0 ? t0 : t0 + duration;
  return m;
}

std::vector<MixParticle> mix_particles(const engine::Simulation& sim) {
  const engine::Bodies& b = sim.bodies();
  const std::vector<engine::Material>& mats = sim.materials();
  std::vector<MixParticle> out(b.size());
  for (std::size_t i = 0; i < b.size(); ++i) {
    const auto mat = static_cast<std::size_t>(b.material[i]);
    out[i] = {b.x[i], b.v[i], b.m[i], b.m[i] / mats[mat].density, b.material[i] == 0 ? 0 : 1};
  }
  return out;
}

double fill_level_percent(const std::vector<MixParticle>& particles, const PlanLattice& lattice,
                          double vessel_radius, double vessel_length, double top_offset,
                          const SurfaceRule& rule) {
  const auto nc = static_cast<std::size_t>(lattice.cells());
  std::vector<double> top(nc, -1e300);
  for (const MixParticle& p : particles) {
    if (on_shaft(rule, p.x)) continue;
    const int c = lattice.cell(p.x.x, p.x.y);
    if (c >= 0)
      top[static_cast<std::size_t>(c)] = std::max(top[static_cast<std::size_t>(c)], p.x.z);
  }
  std::vector<double> tops;
  for (double t : top)
    if (t > -1e299) tops.push_back(t);
  if (tops.empty()) return 0.0;
  // The median is robust to the few columns that hold a particle left on a paddle or a heap at
  // the interface; a settled bed in a horizontal cylinder has a flat, horizontal surface.
  std::nth_element(tops.begin(), tops.begin() + static_cast<std::ptrdiff_t>(tops.size() / 2),
                   tops.end());
  const double R = vessel_radius;
  const double zs = std::clamp(tops[tops.size() / 2] + top_offset, -R, R);
  // Circular segment below z = zs: A = R^2 acos(-zs / R) + zs sqrt(R^2 - zs^2).
  const double area = R * R * std::acos(-zs / R) + zs * std::sqrt(std::max(R * R - zs * zs, 0.0));
  (void)vessel_length; // the bed spans the whole length: the fraction is that of the section
  return 100.0 * area / (std::numbers::pi * R * R);
}

MixerBuild build_mixer(const MixerOptions& o, const Ft4Parameters& a, double mass_a,
                       const Ft4Parameters& b, double mass_b) {
  const MixerPreset pre = effective_mixer_preset(o);
  const MixerGeometry& g = o.geometry;
  const double r = pre.particle_radius, ar = o.aspect_ratio;
  const double bound = r * ar * (1.0 + o.radius_spread);
  const double R = g.vessel_radius, L = g.vessel_length;
  MixerBuild out;
  out.bound = bound;
  engine::SimulationSetup& st = out.setup;
  st.materials = {{"powder_a", pre.shear_modulus, a.poisson_ratio, a.rho_s, false},
                  {"powder_b", pre.shear_modulus, b.poisson_ratio, b.rho_s, false},
                  {"steel", kSteelG, kSteelNu, kSteelRho, false}};
  auto eepa = [](const std::string& ma, const std::string& mb, const Ft4Parameters& p) {
    engine::Interaction in;
    in.material_a = ma;
    in.material_b = mb;
    in.model = "eepa";
    in.restitution = p.e;
    in.friction = p.mu_pp;
    in.rolling_friction = p.mu_r;
    in.eepa.plasticity_ratio = p.lambda_p;
    in.eepa.overlap_exponent = p.n;
    in.eepa.adhesion_exponent = p.x;
    in.eepa.pull_off_force = p.f0;
    in.eepa.surface_energy = p.surface_energy;
    in.eepa.tangential_stiffness_ratio = p.K_tm;
    return in;
  };
  // Hertz-Mindlin without adhesion at the steel (as the FT4: the seed's powders did not stick to
  // the walls); psi is the powder-steel friction as a ratio to mu_pp (seed Table 4a). With the
  // wall_adhesion effect the powder's own EEPA with the scaled adhesion (effects.hpp).
  auto steel = [&](const std::string& m, const Ft4Parameters& p) {
    if (o.steel_adhesion.active()) {
      engine::Interaction in = eepa(m, "steel", p);
      in.friction = p.psi * p.mu_pp;
      in.eepa.pull_off_force = o.steel_adhesion.pull_off_ratio * p.f0;
      in.eepa.surface_energy = o.steel_adhesion.surface_energy_ratio * p.surface_energy;
      return in;
    }
    engine::Interaction in;
    in.material_a = m;
    in.material_b = "steel";
    in.model = "hertz_mindlin";
    in.restitution = p.e;
    in.friction = p.psi * p.mu_pp;
    in.rolling_friction = p.mu_r;
    return in;
  };
  const Ft4Parameters c = simulated_cross_parameters(o, a, b);
  st.interactions = {eepa("powder_a", "powder_a", a), eepa("powder_b", "powder_b", b),
                     eepa("powder_a", "powder_b", c), steel("powder_a", a), steel("powder_b", b)};

  // Vessel: the cylinder (axis x) and the two end walls.
  engine::Wall shell;
  shell.name = "vessel";
  shell.material = 2;
  shell.geometry.type = engine::WallType::cylinder;
  shell.geometry.point = {0.0, 0.0, 0.0};
  shell.geometry.normal = {1.0, 0.0, 0.0};
  shell.geometry.radius = R;
  shell.geometry.axial_min = -0.5 * L;
  shell.geometry.axial_max = 0.5 * L;
  shell.torque_axis = {1.0, 0.0, 0.0};
  st.walls.push_back(shell);
  for (int side = 0; side < 2; ++side) {
    engine::Wall end;
    end.name = side == 0 ? "end_left" : "end_right";
    end.material = 2;
    end.geometry.type = engine::WallType::plane;
    end.geometry.point = {side == 0 ? -0.5 * L : 0.5 * L, 0.0, 0.0};
    end.geometry.normal = {side == 0 ? 1.0 : -1.0, 0.0, 0.0};
    end.motion.origin = end.geometry.point;
    end.torque_point = end.geometry.point;
    end.torque_axis = {1.0, 0.0, 0.0};
    st.walls.push_back(end);
  }

  // Agitator: the shaft and one mesh per paddle (per-paddle torque), or a user's STL as one.
  std::vector<engine::TriangleMesh> meshes;
  if (o.agitator_stl.empty()) {
    meshes.push_back(make_mixer_shaft(g));
    out.mesh_names.push_back("shaft");
    for (int k = 0; k < g.paddle_count; ++k) {
      meshes.push_back(make_mixer_paddle(g, k));
      out.mesh_names.push_back("paddle_" + std::to_string(k + 1));
    }
  } else {
    engine::TriangleMesh m = engine::read_stl(o.agitator_stl);
    const double swept = swept_radius_x(m);
    if (!(swept < R))
      throw InputError(o.agitator_stl + ": the agitator sweeps a radius of " +
                       fmt_g(swept * 1e3, 6) + " mm about the x axis, beyond the vessel's " +
                       fmt_g(R * 1e3, 6) + " mm");
    for (const Vec3& v : m.vertices)
      if (std::abs(v.x) > 0.5 * L)
        throw InputError(o.agitator_stl + ": a vertex at x = " + fmt_g(v.x * 1e3, 6) +
                         " mm lies beyond the end walls (|x| <= " + fmt_g(0.5 * L * 1e3, 6) +
                         " mm)");
    meshes.push_back(std::move(m));
    out.mesh_names.push_back("agitator");
  }
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    engine::MeshWall mw;
    mw.name = out.mesh_names[k];
    mw.material = 2;
    // Cells of about a particle's size: the faces (tens of mm) are larger than the particles.
    mw.grid = std::make_shared<const engine::MeshGrid>(std::move(meshes[k]), 2.0 * bound);
    mw.motion = agitator_motion(0.0, 0.0, 0.0, 0.0);
    mw.torque_point = {0.0, 0.0, 0.0};
    mw.torque_axis = {1.0, 0.0, 0.0};
    st.meshes.push_back(std::move(mw));
  }

  const double margin = 0.02;
  st.domain.lo = {-0.5 * L - margin, -R - margin, -R - margin};
  st.domain.hi = {0.5 * L + margin, R + margin, R + margin};
  const double frac = o.time_step_fraction > 0.0 ? o.time_step_fraction : pre.rayleigh_fraction;
  // The smallest sphere of a polydisperse fill sets the Rayleigh time.
  const double r_min = r * (1.0 - o.radius_spread);
  out.rayleigh_time =
      std::min(engine::rayleigh_time(r_min, a.rho_s, pre.shear_modulus, a.poisson_ratio),
               engine::rayleigh_time(r_min, b.rho_s, pre.shear_modulus, b.poisson_ratio));
  st.time_step.dt = frac * out.rayleigh_time;
  st.time_step.max_rayleigh_fraction = std::max(0.3, frac);
  st.time_step.max_contact_fraction = kMaxContactFraction;
  // Fastest impact: a free fall across the vessel, or the paddle tips at up to 300 rpm.
  st.time_step.reference_speed =
      std::max(std::sqrt(2.0 * 9.81 * 2.0 * R), rpm_to_rad_s(o.rpm) * R + 0.5);
  st.threads = o.threads;
  if (o.blank) return out;

  // Lateral fill by rainfall (seed section 6.1, Fig. 11a): random sequential addition of
  // randomly oriented pairs by their bounding spheres, A in x < 0 and B in x > 0, anywhere in the
  // vessel clear of the agitator, until each powder's mass is reached; then everything falls.
  engine::Random rng(o.seed);
  const double cell = 2.0 * bound;
  std::unordered_map<std::int64_t, std::vector<Vec3>> bins;
  auto key = [&](const Vec3& x) {
    const auto ix = static_cast<std::int64_t>(std::floor((x.x + 0.5 * L) / cell));
    const auto iy = static_cast<std::int64_t>(std::floor((x.y + R) / cell));
    const auto iz = static_cast<std::int64_t>(std::floor((x.z + R) / cell));
    return (ix * 1000003 + iy) * 1000033 + iz;
  };
  engine::MeshContact scratch[4];
  std::vector<Solids> solids;
  for (const engine::MeshWall& mw : st.meshes)
    solids.push_back(index_solids(*mw.grid));
  std::int64_t next_id = 0;
  const double d = 2.0 * r * (ar - 1.0);
  for (int powder = 0; powder < 2; ++powder) {
    const Ft4Parameters& p = powder == 0 ? a : b;
    const double target = powder == 0 ? mass_a : mass_b;
    const double m1 = engine::pair_mass_properties(r, d, p.rho_s).mass;
    const long count = static_cast<long>(std::ceil(target / m1));
    const double x_lo = powder == 0 ? -0.5 * L + bound : bound;
    const double x_hi = powder == 0 ? -bound : 0.5 * L - bound;
    long placed = 0, failures = 0;
    double placed_mass = 0.0;
    // Monodisperse: the count of the target mass; polydisperse (particle_size effect): pairs of
    // random radius until the mass is reached.
    while (o.radius_spread > 0.0 ? placed_mass < target : placed < count) {
      if (++failures > kMaxPlacementFailures)
        throw InputError("mixer fill: could rain in only " + std::to_string(placed) + " of " +
                         std::to_string(count) + " particles of powder " +
                         (powder == 0 ? "A" : "B") +
                         " without overlap in its half of the vessel: the fill is larger than "
                         "the vessel can take; reduce the mass");
      const Vec3 x{rng.uniform(x_lo, x_hi), rng.uniform(-R, R), rng.uniform(-R, R)};
      if (x.y * x.y + x.z * x.z > (R - 1.02 * bound) * (R - 1.02 * bound)) continue;
      bool free = true;
      for (const Solids& sol : solids)
        if (sol.grid->contacts(x, 1.02 * bound, scratch, 4) > 0 || inside_solids(sol, x)) {
          free = false;
          break;
        }
      for (int dx = -1; dx <= 1 && free; ++dx)
        for (int dy = -1; dy <= 1 && free; ++dy)
          for (int dz = -1; dz <= 1 && free; ++dz) {
            const auto it = bins.find(key(x + Vec3{dx * cell, dy * cell, dz * cell}));
            if (it == bins.end()) continue;
            for (const Vec3& y : it->second)
              if (norm2(y - x) < 4.0 * bound * bound) {
                free = false;
                break;
              }
          }
      if (!free) continue;
      const double cz = rng.uniform(-1.0, 1.0), phi = rng.uniform(0.0, 2.0 * std::numbers::pi);
      const double sz = std::sqrt(std::max(0.0, 1.0 - cz * cz));
      double rp = r;
      if (o.radius_spread > 0.0) rp = r * (1.0 + o.radius_spread * rng.uniform(-1.0, 1.0));
      st.pairs.push_back({next_id++,
                          x,
                          {},
                          {},
                          {sz * std::cos(phi), sz * std::sin(phi), cz},
                          rp,
                          ar,
                          static_cast<std::int32_t>(powder)});
      placed_mass +=
          o.radius_spread > 0.0 ? engine::pair_mass_properties(rp, d * rp / r, p.rho_s).mass : m1;
      bins[key(x)].push_back(x);
      ++placed;
      failures = 0;
    }
    (powder == 0 ? out.particles_a : out.particles_b) = placed;
    (powder == 0 ? out.mass_a : out.mass_b) = placed_mass;
  }
  return out;
}

namespace {

/// The mixer protocol over one Simulation.
class MixerRun {
public:
  MixerRun(const MixerOptions& o, const Ft4Parameters& a, const Ft4Parameters& b,
           const MixerPowder& pa, const MixerPowder& pb, const MixerProgressFn& progress)
      : o_(o), a_(a), b_(b), pa_(pa), pb_(pb), pre_(effective_mixer_preset(o)), progress_(progress),
        kernel_(cg_width(o), o.cg_cutoff) {}
  MixerResult run();

private:
  void begin_phase(const std::string& name) {
    phase_ = name;
    phase_wall_ = Clock::now();
    phase_sim_ = sim_->time();
    report(0.0);
  }
  void end_phase(const std::string& detail = "") {
    res_.phases.push_back({phase_, sim_->time() - phase_sim_, seconds_since(phase_wall_), detail});
  }
  void report(double fraction) {
    if (progress_)
      progress_({phase_, std::clamp(fraction, 0.0, 1.0), sim_->time(), seconds_since(start_)});
  }
  bool ok(const engine::RunSummary& s) {
    res_.steps = sim_->steps();
    if (s.status == engine::RunStatus::completed) return true;
    res_.ok = false;
    res_.reason = phase_ + ": " + engine::to_string(s.status) + ": " + s.reason;
    end_phase(res_.reason);
    return false;
  }
  void snapshot(bool force = false) {
    if (!vtk_ || (!force && sim_->time() + 1e-12 < next_vtk_)) return;
    vtk_->write(*sim_);
    next_vtk_ = sim_->time() + o_.vtk_interval;
  }
  bool hold(const std::string& name, MixerStop* stop);
  bool rotate(double duration);
  void sample_stop(MixerStop& stop);
  void sample_fields();
  void sample_profile(bool stop);
  void sample_planes();
  void setup_fields();

  const MixerOptions& o_;
  const Ft4Parameters& a_;
  const Ft4Parameters& b_;
  const MixerPowder& pa_;
  const MixerPowder& pb_;
  const MixerPreset pre_;
  MixerProgressFn progress_;
  GaussianKernel kernel_;
  MixerResult res_;
  std::unique_ptr<engine::Simulation> sim_;
  std::unique_ptr<engine::VtkSeries> vtk_;
  double next_vtk_ = 0.0;
  double mixing_time_ = 0.0, angle_ = 0.0;
  Clock::time_point start_ = Clock::now(), phase_wall_{};
  double phase_sim_ = 0.0;
  std::string phase_;
  PlanLattice lattice_;
  SurfaceRule surface_, full_;
  std::vector<char> central_;
  std::vector<double> profile_x_;
  // 3-D field grid: points inside the vessel, their axial bin and paddle (-1 none).
  std::vector<Vec3> field_points_;
  std::vector<int> field_bin_, field_paddle_;
  std::vector<double> pk_sum_, pk_paddle_sum_;
  std::vector<long> pk_n_, pk_paddle_n_;
};

void MixerRun::setup_fields() {
  const MixerGeometry& g = o_.geometry;
  const double L = g.vessel_length, R = g.vessel_radius;
  lattice_.nx = o_.lattice_nx;
  lattice_.ny = o_.lattice_ny;
  lattice_.x_min = -0.5 * L;
  lattice_.x_max = 0.5 * L;
  lattice_.y_min = -R;
  lattice_.y_max = R;
  // "Resting on the shaft": within a particle length of its surface, above the axis.
  surface_.depth = o_.surface_depth;
  surface_.shaft_radius = 0.5 * g.shaft_diameter;
  surface_.shaft_margin = 2.0 * pre_.particle_radius * o_.aspect_ratio;
  full_ = surface_;
  full_.depth = o_.full_depth;
  central_ = region_cells(lattice_, sampling_points(o_), o_.central_points);
  const double bin = axial_bin(o_);
  const int nb = std::max(1, static_cast<int>(std::round(L / bin)));
  for (int k = 0; k < nb; ++k)
    profile_x_.push_back(-0.5 * L + (k + 0.5) * L / nb);
  const double h = field_spacing(o_);
  const int nx = std::max(1, static_cast<int>(std::round(L / h)));
  const int ny = std::max(1, static_cast<int>(std::round(2.0 * R / h)));
  const std::vector<PaddlePlacement> pads = paddle_layout(g);
  for (int ix = 0; ix < nx; ++ix) {
    const double x = -0.5 * L + (ix + 0.5) * L / nx;
    res_.pk_x.push_back(x);
    int paddle = -1;
    for (std::size_t k = 0; k < pads.size(); ++k)
      if (std::abs(x - pads[k].x) <= paddle_half_extent(g, pads[k].angle))
        paddle = static_cast<int>(k);
    for (int iy = 0; iy < ny; ++iy)
      for (int iz = 0; iz < ny; ++iz) {
        const double y = -R + (iy + 0.5) * 2.0 * R / ny, z = -R + (iz + 0.5) * 2.0 * R / ny;
        if (y * y + z * z > R * R) continue;
        field_points_.push_back({x, y, z});
        field_bin_.push_back(ix);
        field_paddle_.push_back(paddle);
      }
  }
  pk_sum_.assign(static_cast<std::size_t>(nx), 0.0);
  pk_n_.assign(static_cast<std::size_t>(nx), 0);
  pk_paddle_sum_.assign(pads.size(), 0.0);
  pk_paddle_n_.assign(pads.size(), 0);
}

void MixerRun::sample_fields() {
  const CoarseGrainer cg(mix_particles(*sim_), kernel_, o_.mean_field);
  for (std::size_t i = 0; i < field_points_.size(); ++i) {
    const CgValue v = cg.at(field_points_[i]);
    if (v.solid_fraction < o_.min_solid_fraction) continue;
    pk_sum_[static_cast<std::size_t>(field_bin_[i])] += v.kinetic_pressure;
    ++pk_n_[static_cast<std::size_t>(field_bin_[i])];
    if (field_paddle_[i] >= 0) {
      pk_paddle_sum_[static_cast<std::size_t>(field_paddle_[i])] += v.kinetic_pressure;
      ++pk_paddle_n_[static_cast<std::size_t>(field_paddle_[i])];
    }
  }
  ++res_.pk_samples;
}

void MixerRun::sample_profile(bool stop) {
  res_.profiles.push_back(
      {mixing_time_, stop, axial_profile(mix_particles(*sim_), kernel_, profile_x_)});
}

void MixerRun::sample_planes() {
  // Planes normal to the shaft at the paddle centrelines (seed Fig. 21).
  const CoarseGrainer cg(mix_particles(*sim_), kernel_, o_.mean_field);
  const double R = o_.geometry.vessel_radius, h = field_spacing(o_);
  const int n = std::max(1, static_cast<int>(std::round(2.0 * R / h)));
  const std::vector<PaddlePlacement> pads = paddle_layout(o_.geometry);
  for (std::size_t k = 0; k < pads.size(); ++k) {
    MixerPlaneRow row;
    row.t_s = mixing_time_;
    row.paddle = static_cast<int>(k + 1);
    row.x = pads[k].x;
    for (int iy = 0; iy < n; ++iy)
      for (int iz = 0; iz < n; ++iz) {
        const double y = -R + (iy + 0.5) * 2.0 * R / n, z = -R + (iz + 0.5) * 2.0 * R / n;
        if (y * y + z * z > R * R) continue;
        const CgValue v = cg.at({row.x, y, z});
        if (v.solid_fraction < o_.min_solid_fraction) continue;
        row.y.push_back(y);
        row.z.push_back(z);
        row.concentration.push_back(v.concentration);
        row.solid_fraction.push_back(v.solid_fraction);
      }
    res_.planes.push_back(std::move(row));
  }
}

void MixerRun::sample_stop(MixerStop& stop) {
  stop.t_s = mixing_time_;
  const std::vector<MixParticle> parts = mix_particles(*sim_);
  const std::vector<CellSample> surf = surface_cells(parts, lattice_, surface_);
  const std::vector<CellSample> deep = surface_cells(parts, lattice_, full_);
  stop.whole = lattice_rsd(surf);
  stop.central = lattice_rsd(surf, central_);
  stop.whole_full_depth = lattice_rsd(deep);
  stop.central_full_depth = lattice_rsd(deep, central_);
  ColourModel colours{pa_.colour, pb_.colour, o_.colour_mixing, o_.colour_exponent};
  Scoop scoop = o_.scoop;
  for (double x : sampling_points(o_))
    stop.samples.push_back(take_scoop(parts, x, o_.sampling_y, scoop, surface_, colours));
  stop.rsd_chroma = chroma_rsd(stop.samples);
  sample_profile(true);
  sample_planes();
}

bool MixerRun::hold(const std::string& name, MixerStop* stop) {
  begin_phase(name);
  engine::SettleOptions so;
  so.kinetic_energy = o_.settle_kinetic_energy;
  so.max_time = o_.settle_max_time;
  const double t0 = sim_->time();
  const engine::SettleResult r = sim_->settle(so, [&](const engine::Simulation& s) {
    snapshot();
    if (s.steps() % 500 == 0) report((s.time() - t0) / so.max_time);
    return true;
  });
  if (!ok(r.run)) return false;
  const std::string how =
      "ended by " + r.ended_by + ", kinetic energy " + fmt_g(r.kinetic_energy, 3) + " J";
  if (r.ended_by != "kinetic_energy")
    res_.warnings.push_back(name + ": the hold reached its time limit of " + fmt_g(so.max_time, 3) +
                            " s at a kinetic energy of " + fmt_g(r.kinetic_energy, 3) +
                            " J (threshold " + fmt_g(so.kinetic_energy, 3) + " J); sampled anyway");
  end_phase(how);
  if (stop) {
    stop->settle = how;
    stop->kinetic_energy = r.kinetic_energy;
  }
  return true;
}

bool MixerRun::rotate(double duration) {
  const double omega = res_.omega;
  const double t0 = sim_->time();
  for (std::size_t k = 0; k < sim_->meshes().size(); ++k)
    sim_->set_mesh_motion(k, agitator_motion(omega, t0, angle_, duration));
  const double mix0 = mixing_time_;
  double next_field = o_.field_interval, next_profile = o_.profile_interval;
  double window_start = 0.0;
  std::vector<double> acc(sim_->meshes().size(), 0.0);
  long acc_n = 0;
  // Half a step more, so that run()'s whole steps cover the duration; the motion itself ends
  // exactly at it.
  const auto summary = sim_->run(duration + 0.5 * sim_->dt(), [&](const engine::Simulation& s) {
    const double el = std::min(s.time() - t0, duration);
    mixing_time_ = mix0 + el;
    // The motor supplies minus the powder's torque on the agitator along the rotation (+x).
    for (std::size_t k = 0; k < acc.size(); ++k)
      acc[k] -= s.meshes()[k].axial_torque();
    ++acc_n;
    if (el - window_start >= o_.torque_interval - 1e-12) {
      MixerTorqueRow row;
      row.t_s = mixing_time_;
      row.angle = angle_ + omega * el;
      for (double v : acc) {
        row.mesh_Nm.push_back(v / static_cast<double>(acc_n));
        row.shaft_Nm += v / static_cast<double>(acc_n);
      }
      res_.torque.push_back(std::move(row));
      std::fill(acc.begin(), acc.end(), 0.0);
      acc_n = 0;
      window_start = el;
    }
    if (el >= next_field - 1e-12) {
      sample_fields();
      next_field += o_.field_interval;
    }
    if (el >= next_profile - 1e-12) {
      sample_profile(false);
      next_profile += o_.profile_interval;
    }
    snapshot();
    if (s.steps() % 200 == 0) report(el / duration);
    return true;
  });
  // run() rounds the duration to whole steps; the motion stops at its end, so the agitator has
  // turned for min(elapsed, duration).
  const double moved = std::min(sim_->time() - t0, duration);
  angle_ += omega * moved;
  mixing_time_ = mix0 + moved;
  for (std::size_t k = 0; k < sim_->meshes().size(); ++k)
    sim_->set_mesh_motion(k, agitator_motion(0.0, sim_->time(), angle_, 0.0));
  return ok(summary);
}

MixerResult MixerRun::run() {
  start_ = Clock::now();
  res_.parameters_a = a_;
  res_.parameters_b = b_;
  res_.parameters_cross = simulated_cross_parameters(o_, a_, b_);
  res_.omega = rpm_to_rad_s(o_.rpm);
  phase_ = "fill";
  phase_wall_ = start_;
  MixerBuild build = build_mixer(o_, a_, pa_.mass, b_, pb_.mass);
  res_.particles_a = build.particles_a;
  res_.particles_b = build.particles_b;
  res_.mass_a = build.mass_a;
  res_.mass_b = build.mass_b;
  res_.rayleigh_time = build.rayleigh_time;
  res_.dt = build.setup.time_step.dt;
  res_.mesh_names = build.mesh_names;
  sim_ = std::make_unique<engine::Simulation>(std::move(build.setup));
  setup_fields();
  if (!o_.vtk_dir.empty()) {
    engine::VtkSeriesOptions vo;
    vo.wall_extent = o_.geometry.vessel_length;
    vtk_ = std::make_unique<engine::VtkSeries>(o_.vtk_dir, "mixer", vo);
  }
  phase_sim_ = 0.0;
  snapshot(true);
  end_phase(std::to_string(res_.particles_a) + " + " + std::to_string(res_.particles_b) +
            " pairs rained in (" + fmt_g(res_.mass_a * 1e3, 5) + " g + " +
            fmt_g(res_.mass_b * 1e3, 5) + " g), lateral");

  MixerStop first;
  if (!hold("settle", &first)) return res_;
  res_.fill_level_percent =
      fill_level_percent(mix_particles(*sim_), lattice_, o_.geometry.vessel_radius,
                         o_.geometry.vessel_length, pre_.particle_radius, surface_);
  sample_stop(first);
  snapshot(true);
  res_.stops.push_back(std::move(first));
  const std::vector<double> stops = mixer_stops(o_);
  for (std::size_t k = 0; k < stops.size(); ++k) {
    const std::string tag = std::to_string(k + 1);
    begin_phase("mix " + tag);
    if (!rotate(stops[k] - mixing_time_)) return res_;
    end_phase("to t = " + fmt_g(mixing_time_, 4) + " s of mixing at " + fmt_g(o_.rpm, 4) + " rpm");
    MixerStop stop;
    if (!hold("hold " + tag, &stop)) return res_;
    sample_stop(stop);
    snapshot(true);
    res_.stops.push_back(std::move(stop));
  }
  for (std::size_t i = 0; i < pk_sum_.size(); ++i) {
    res_.pk_axial.push_back(pk_n_[i] ? pk_sum_[i] / static_cast<double>(pk_n_[i]) : kNaN);
    res_.pk_axial_points.push_back(pk_n_[i]);
  }
  for (std::size_t k = 0; k < pk_paddle_sum_.size(); ++k) {
    res_.pk_paddle.push_back(
        pk_paddle_n_[k] ? pk_paddle_sum_[k] / static_cast<double>(pk_paddle_n_[k]) : kNaN);
    res_.pk_paddle_points.push_back(pk_paddle_n_[k]);
  }
  if (vtk_) vtk_->finish();
  res_.steps = sim_->steps();
  res_.wall_time = seconds_since(start_);
  return res_;
}

} // namespace

MixerResult run_mixer(const MixerOptions& options, const MixerPowder& a, const MixerPowder& b,
                      const MixerProgressFn& progress) {
  // Effects first (they may change the particle size the sets are rescaled to); the run then
  // sees only their knobs and measurement options.
  MixerOptions o = options;
  MixerPowder sa = a, sb = b;
  validate(o.effects, "mixer options");
  apply_effects(o.effects, o, sa.parameters, sb.parameters);
  o.effects.clear();
  const MixerPreset pre = effective_mixer_preset(o);
  std::string wa, wb;
  sa.parameters = rescaled_to_mixer(sa.parameters, pre, &wa);
  sb.parameters = rescaled_to_mixer(sb.parameters, pre, &wb);
  validate(o, sa, sb);
  MixerRun run(o, sa.parameters, sb.parameters, sa, sb, progress);
  MixerResult r = run.run();
  for (const std::string* w : {&wa, &wb})
    if (!w->empty()) r.warnings.insert(r.warnings.begin(), *w);
  return r;
}

std::vector<MeasuredRsd> read_measured_rsd(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read the measured RSD file");
  std::string line;
  if (!std::getline(in, line)) throw InputError(path + ": empty file (expected header t_s,rsd)");
  std::vector<std::string> head;
  {
    std::stringstream ss(line);
    std::string h;
    while (std::getline(ss, h, ','))
      head.push_back(h);
  }
  if (head.size() < 2 || head[0] != "t_s" || head[1] != "rsd" ||
      (head.size() == 3 && head[2] != "rsd_central") || head.size() > 3)
    throw InputError(path + ": line 1: expected the header t_s,rsd or t_s,rsd,rsd_central");
  std::vector<MeasuredRsd> out;
  int ln = 1;
  while (std::getline(in, line)) {
    ++ln;
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string item;
    std::vector<double> v;
    while (std::getline(ss, item, ',')) {
      char* end = nullptr;
      const double x = std::strtod(item.c_str(), &end);
      if (item.empty() || *end != '\0' || !std::isfinite(x) || x < 0.0)
        throw InputError(path + ": line " + std::to_string(ln) + ": \"" + item +
                         "\" is not a number >= 0");
      v.push_back(x);
    }
    if (v.size() != head.size())
      throw InputError(path + ": line " + std::to_string(ln) + ": expected " +
                       std::to_string(head.size()) + " values");
    out.push_back({v[0], v[1], v.size() > 2 ? v[2] : kNaN});
  }
  return out;
}

} // namespace demcal::experiments
