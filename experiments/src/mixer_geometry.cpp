#include "demcal/experiments/mixer_geometry.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::experiments {

using engine::Vec3;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kMaxPaddles = 64;

[[noreturn]] void fail(const std::string& field, const std::string& value,
                       const std::string& allowed) {
  throw InputError("mixer geometry: " + field + " = " + value +
                   " is out of range; allowed: " + allowed);
}

std::string mm(double v) {
  return fmt_g(v * 1e3, 6) + " mm";
}

/// A box of half extents (hu, hv, hw) centred at c with right-handed orthonormal axes (u, v, w):
/// make_box's axis-aligned solid mapped by a proper rotation, so its outward winding is kept.
engine::TriangleMesh oriented_box(const Vec3& c, const Vec3& u, const Vec3& v, const Vec3& w,
                                  double hu, double hv, double hw) {
  engine::TriangleMesh m = engine::make_box({-hu, -hv, -hw}, {hu, hv, hw}, false, 1);
  for (Vec3& p : m.vertices)
    p = c + u * p.x + v * p.y + w * p.z;
  m.finalize();
  return m;
}

double shaft_radius(const MixerGeometry& g) {
  return 0.5 * g.shaft_diameter;
}

} // namespace

std::vector<PaddlePlacement> paddle_layout(const MixerGeometry& g) {
  std::vector<PaddlePlacement> out(static_cast<std::size_t>(std::max(g.paddle_count, 0)));
  const double L = g.vessel_length;
  for (std::size_t k = 0; k < out.size(); ++k) {
    const double kk = static_cast<double>(k);
    out[k].x = g.paddle_positions.empty()
                   ? -0.5 * L + (kk + 0.5) * L / static_cast<double>(out.size())
                   : g.paddle_positions[k];
    out[k].phase = g.phases.empty() ? kk * g.phase_step : g.phases[k];
    out[k].angle =
        g.blade_angles.empty() ? (k % 2 == 0 ? g.blade_angle : -g.blade_angle) : g.blade_angles[k];
  }
  return out;
}

double paddle_half_extent(const MixerGeometry& g, double angle) {
  const double blade = 0.5 * (g.paddle_width * std::abs(std::cos(angle)) +
                              g.paddle_thickness * std::abs(std::sin(angle)));
  return std::max(blade, 0.5 * g.arm_width);
}

double blade_edge_radius(const MixerGeometry& g, double angle) {
  const double s = 0.5 * g.paddle_width * std::abs(std::sin(angle)) +
                   0.5 * g.paddle_thickness * std::abs(std::cos(angle));
  const double tip = g.vessel_radius - g.wall_clearance;
  return std::sqrt(std::max(tip * tip - s * s, 0.0));
}

void validate(const MixerGeometry& g) {
  auto positive = [](const char* field, double v) {
    if (!std::isfinite(v) || !(v > 0.0)) fail(field, mm(v), "> 0 mm");
  };
  positive("vessel_radius", g.vessel_radius);
  positive("vessel_length", g.vessel_length);
  positive("shaft_diameter", g.shaft_diameter);
  positive("paddle_height", g.paddle_height);
  positive("paddle_width", g.paddle_width);
  positive("paddle_thickness", g.paddle_thickness);
  positive("wall_clearance", g.wall_clearance);
  positive("arm_width", g.arm_width);
  positive("arm_thickness", g.arm_thickness);
  const double R = g.vessel_radius;
  if (!(shaft_radius(g) < R - g.wall_clearance))
    fail("shaft_diameter", mm(g.shaft_diameter),
         "< 2 (vessel_radius - wall_clearance) = " + mm(2.0 * (R - g.wall_clearance)));
  if (!(g.wall_clearance < R)) fail("wall_clearance", mm(g.wall_clearance), "< vessel_radius");
  if (!(g.paddle_thickness < g.paddle_width))
    fail("paddle_thickness", mm(g.paddle_thickness),
         "< paddle_width = " + mm(g.paddle_width) + " (a plate)");
  if (g.paddle_count < 1 || g.paddle_count > kMaxPaddles)
    fail("paddle_count", std::to_string(g.paddle_count),
         "[1, " + std::to_string(kMaxPaddles) + "]");
  const auto n = static_cast<std::size_t>(g.paddle_count);
  auto length = [&](const char* field, std::size_t size) {
    if (size != 0 && size != n)
      fail(field, std::to_string(size) + " entries",
           "none (the default) or paddle_count = " + std::to_string(n));
  };
  length("paddle_positions", g.paddle_positions.size());
  length("blade_angles", g.blade_angles.size());
  length("phases", g.phases.size());
  if (g.shaft_segments < 8 || g.shaft_segments > 720)
    fail("shaft_segments", std::to_string(g.shaft_segments), "[8, 720]");
  if (!std::isfinite(g.blade_angle) || !(std::abs(g.blade_angle) < 90.0 * kDeg))
    fail("blade_angle", fmt_g(g.blade_angle / kDeg, 6) + " deg", "(-90, 90) deg");
  if (!std::isfinite(g.phase_step)) fail("phase_step", "not finite", "a finite angle");
  const std::vector<PaddlePlacement> pads = paddle_layout(g);
  for (std::size_t k = 0; k < n; ++k) {
    const std::string at = "paddle " + std::to_string(k + 1);
    const PaddlePlacement& p = pads[k];
    if (!std::isfinite(p.x)) fail(at + " position", "not finite", "a finite position");
    if (!std::isfinite(p.phase)) fail(at + " phase", "not finite", "a finite angle");
    if (!std::isfinite(p.angle) || !(std::abs(p.angle) < 90.0 * kDeg))
      fail(at + " blade angle", fmt_g(p.angle / kDeg, 6) + " deg", "(-90, 90) deg");
  }
  // Overlaps first: a paddle too wide for its pitch is the likelier mistake than one too close
  // to an end wall.
  for (std::size_t k = 1; k < n; ++k) {
    const PaddlePlacement& p = pads[k];
    const PaddlePlacement& q = pads[k - 1];
    const std::string at = "paddle " + std::to_string(k + 1);
    if (!(p.x > q.x)) fail(at + " position", mm(p.x), "> the previous paddle's " + mm(q.x));
    const double hp = paddle_half_extent(g, p.angle), hq = paddle_half_extent(g, q.angle);
    if (!((p.x - hp) - (q.x + hq) > 0.0))
      throw InputError("mixer geometry: paddles " + std::to_string(k) + " and " +
                       std::to_string(k + 1) + " overlap along the axis (paddle " +
                       std::to_string(k) + " spans " + mm(q.x - hq) + " to " + mm(q.x + hq) +
                       ", paddle " + std::to_string(k + 1) + " " + mm(p.x - hp) + " to " +
                       mm(p.x + hp) +
                       "); allowed: disjoint axial extents (narrower or fewer paddles, a "
                       "steeper blade angle or other positions)");
  }
  for (std::size_t k = 0; k < n; ++k) {
    const std::string at = "paddle " + std::to_string(k + 1);
    const PaddlePlacement& p = pads[k];
    const double half = paddle_half_extent(g, p.angle);
    const double room = 0.5 * g.vessel_length - g.wall_clearance;
    if (!(std::abs(p.x) + half <= room))
      fail(at + " position", mm(p.x),
           "|x| + half axial extent (" + mm(half) +
               ") <= vessel_length / 2 - wall_clearance = " + mm(room));
    const double inner = blade_edge_radius(g, p.angle) - g.paddle_height;
    if (!(inner > shaft_radius(g)))
      fail(at + " paddle_height", mm(g.paddle_height),
           "below the room between the shaft (radius " + mm(shaft_radius(g)) +
               ") and the blade's outer edge (" + mm(blade_edge_radius(g, p.angle)) + ")");
  }
}

engine::TriangleMesh make_mixer_shaft(const MixerGeometry& g) {
  validate(g);
  const double L = g.vessel_length, r = shaft_radius(g);
  const Vec3 axis{1.0, 0.0, 0.0};
  // Facets about as long as they are wide around the shaft, so a grid cell lists few of them.
  const double facet = 2.0 * std::numbers::pi * r / g.shaft_segments;
  const int layers = std::max(1, static_cast<int>(std::ceil(L / (4.0 * facet))));
  engine::TriangleMesh m =
      engine::make_cylinder_shell({}, axis, r, -0.5 * L, 0.5 * L, g.shaft_segments, layers, false);
  m.append(engine::make_disc(axis * (-0.5 * L), axis * -1.0, r, g.shaft_segments, 1));
  m.append(engine::make_disc(axis * (0.5 * L), axis, r, g.shaft_segments, 1));
  m.finalize();
  DEMCAL_ASSERT(engine::is_closed(m) && engine::signed_volume(m) > 0.0,
                "the mixer shaft must be a closed solid with outward normals");
  return m;
}

engine::TriangleMesh make_mixer_paddle(const MixerGeometry& g, int k) {
  validate(g);
  DEMCAL_ASSERT(k >= 0 && k < g.paddle_count, "paddle index out of range");
  const PaddlePlacement p = paddle_layout(g)[static_cast<std::size_t>(k)];
  const Vec3 ex{1.0, 0.0, 0.0};
  const Vec3 er{0.0, std::cos(p.phase), std::sin(p.phase)};
  const Vec3 et = cross(ex, er);
  const double cb = std::cos(p.angle), sb = std::sin(p.angle);
  const Vec3 chord = ex * cb - et * sb; // c: along the blade's width
  const Vec3 normal = ex * sb + et * cb;
  // (n, c, e_r) is right-handed: n x c = e_r (docs/mixer.md), so the box keeps outward normals.
  const double edge = blade_edge_radius(g, p.angle);
  const Vec3 centre = ex * p.x + er * (edge - 0.5 * g.paddle_height);
  engine::TriangleMesh m = oriented_box(centre, normal, chord, er, 0.5 * g.paddle_thickness,
                                        0.5 * g.paddle_width, 0.5 * g.paddle_height);
  // The arm: from half the shaft radius (buried in the shaft) into the blade by a quarter of its
  // height, so the solids overlap and no particle can slip into a seam. (e_t, x, e_r) is
  // right-handed.
  const double r0 = 0.5 * shaft_radius(g), r1 = edge - 0.75 * g.paddle_height;
  const Vec3 arm_centre = ex * p.x + er * (0.5 * (r0 + r1));
  m.append(oriented_box(arm_centre, et, ex, er, 0.5 * g.arm_thickness, 0.5 * g.arm_width,
                        0.5 * (r1 - r0)));
  m.finalize();
  return m;
}

engine::TriangleMesh make_mixer_agitator(const MixerGeometry& g) {
  engine::TriangleMesh m = make_mixer_shaft(g);
  for (int k = 0; k < g.paddle_count; ++k)
    m.append(make_mixer_paddle(g, k));
  m.finalize();
  return m;
}

double swept_radius_x(const engine::TriangleMesh& mesh) {
  double r2 = 0.0;
  for (const Vec3& v : mesh.vertices)
    r2 = std::max(r2, v.y * v.y + v.z * v.z);
  return std::sqrt(r2);
}

MixerGeometry mixer_geometry_from_json(const JsonNode& node) {
  node.require_object();
  node.allow_keys({"vessel_radius_mm", "vessel_length_mm", "shaft_diameter_mm", "paddle_count",
                   "paddle_positions_mm", "paddle_height_mm", "paddle_width_mm",
                   "paddle_thickness_mm", "blade_angles_deg", "blade_angle_deg", "phases_deg",
                   "phase_step_deg", "wall_clearance_mm", "arm_width_mm", "arm_thickness_mm",
                   "shaft_segments"});
  MixerGeometry g;
  auto length = [&](const char* key, double& field) {
    if (node.has(key)) field = node.number(key, Range::positive()) * 1e-3;
  };
  length("vessel_radius_mm", g.vessel_radius);
  length("vessel_length_mm", g.vessel_length);
  length("shaft_diameter_mm", g.shaft_diameter);
  length("paddle_height_mm", g.paddle_height);
  length("paddle_width_mm", g.paddle_width);
  length("paddle_thickness_mm", g.paddle_thickness);
  length("wall_clearance_mm", g.wall_clearance);
  length("arm_width_mm", g.arm_width);
  length("arm_thickness_mm", g.arm_thickness);
  g.paddle_count = static_cast<int>(node.integer("paddle_count", 1, kMaxPaddles, g.paddle_count));
  g.shaft_segments = static_cast<int>(node.integer("shaft_segments", 8, 720, g.shaft_segments));
  if (node.has("blade_angle_deg"))
    g.blade_angle = node.number("blade_angle_deg", Range{-90.0, 90.0, true, true}) * kDeg;
  if (node.has("phase_step_deg")) g.phase_step = node.number("phase_step_deg", Range::any()) * kDeg;
  auto list = [&](const char* key, double scale, Range r, std::vector<double>& out) {
    if (!node.has(key)) return;
    const std::vector<JsonNode> items = node.array(key, 1);
    if (items.size() != static_cast<std::size_t>(g.paddle_count))
      node.child(key).fail("expected " + std::to_string(g.paddle_count) +
                           " entries (paddle_count)");
    out.clear();
    for (const JsonNode& e : items)
      out.push_back(e.as_number(r) * scale);
  };
  list("paddle_positions_mm", 1e-3, Range::any(), g.paddle_positions);
  list("blade_angles_deg", kDeg, Range{-90.0, 90.0, true, true}, g.blade_angles);
  list("phases_deg", kDeg, Range::any(), g.phases);
  try {
    validate(g);
  } catch (const InputError& e) {
    node.fail(e.what());
  }
  return g;
}

nlohmann::json to_json(const MixerGeometry& g) {
  nlohmann::json pads = nlohmann::json::array();
  for (const PaddlePlacement& p : paddle_layout(g))
    pads.push_back(
        {{"x_mm", p.x * 1e3}, {"phase_deg", p.phase / kDeg}, {"blade_angle_deg", p.angle / kDeg}});
  return {{"vessel_radius_mm", g.vessel_radius * 1e3},
          {"vessel_length_mm", g.vessel_length * 1e3},
          {"shaft_diameter_mm", g.shaft_diameter * 1e3},
          {"paddle_count", g.paddle_count},
          {"paddle_height_mm", g.paddle_height * 1e3},
          {"paddle_width_mm", g.paddle_width * 1e3},
          {"paddle_thickness_mm", g.paddle_thickness * 1e3},
          {"wall_clearance_mm", g.wall_clearance * 1e3},
          {"arm_width_mm", g.arm_width * 1e3},
          {"arm_thickness_mm", g.arm_thickness * 1e3},
          {"shaft_segments", g.shaft_segments},
          {"paddles", pads}};
}

} // namespace demcal::experiments
