#include "demcal/experiments/ft4_blade.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::experiments {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// Shaft facets around the axis: 15 degrees each. The shaft is convex, so its facet angle does
/// not create double contacts (docs/mesh.md, "Merge angle" concerns concave surfaces); the
/// inscribed 24-gon has 1.1 % less cross-section than the circle.
constexpr int kShaftSegments = 24;
/// Shaft facets are at most this many times taller than wide, so a grid cell near the shaft
/// lists few of them.
constexpr double kShaftFacetAspect = 4.0;

std::string metres(double v) {
  return fmt_g(v, 8) + " m";
}

[[noreturn]] void fail(const std::string& field, const std::string& value,
                       const std::string& allowed) {
  throw InputError("FT4 blade geometry: " + field + " = " + value +
                   " is out of range; allowed: " + allowed);
}

/// Face angle used by the mesh: the law from the shaft outwards; inside the shaft (the hub bar
/// joining the two blades) a linear ramp from 0 on the axis to the law's value at the shaft, so the
/// strip is continuous through the axis whatever the table (with the default table the law is 0
/// there anyway).
double mesh_angle(const BladeGeometry& g, double r) {
  if (r >= g.shaft_radius) return face_angle(g, r);
  return face_angle(g, g.shaft_radius) * (r / g.shaft_radius);
}

/// Radial stations of one blade, ascending from 0 (the axis) to the tip: the hub bar inside the
/// shaft, the equal intervals from the shaft to the tip, and the twist law's break points.
std::vector<double> half_stations(const BladeGeometry& g) {
  const double span = g.tip_radius - g.shaft_radius;
  const double step = span / g.radial_segments;
  // The hub bar gets intervals no longer than the blade's (the 1e-9 keeps an exact ratio exact).
  const int hub = std::max(1, static_cast<int>(std::ceil(g.shaft_radius / step - 1e-9)));
  std::vector<double> st;
  for (int k = 0; k < hub; ++k)
    st.push_back(g.shaft_radius * k / hub);
  for (int k = 0; k < g.radial_segments; ++k)
    st.push_back(g.shaft_radius + span * k / g.radial_segments);
  st.push_back(g.tip_radius);

  std::vector<double> breaks;
  for (const TwistPoint& p : g.twist)
    breaks.push_back(p.radius);
  if (g.twist.size() >= 2) {
    const double slope =
        (g.twist[1].angle - g.twist[0].angle) / (g.twist[1].radius - g.twist[0].radius);
    if (slope > 0.0) breaks.push_back(g.twist[0].radius - g.twist[0].angle / slope);
  }
  // A break point closer than this to a station is that station (it would only add a sliver).
  const double tol = 1e-6 * span;
  for (double b : breaks) {
    if (!(b > g.shaft_radius + tol && b < g.tip_radius - tol)) continue;
    const bool present =
        std::any_of(st.begin(), st.end(), [&](double s) { return std::abs(s - b) <= tol; });
    if (!present) st.push_back(b);
  }
  std::sort(st.begin(), st.end());
  return st;
}

/// Closed capped cylinder of the shaft: z from the mid-plane 0 to length, outward normals.
engine::TriangleMesh make_shaft(const BladeGeometry& g, double length) {
  const double facet = 2.0 * std::numbers::pi * g.shaft_radius / kShaftSegments;
  const int layers = std::max(1, static_cast<int>(std::ceil(length / (kShaftFacetAspect * facet))));
  const engine::Vec3 axis{0.0, 0.0, 1.0};
  engine::TriangleMesh m =
      engine::make_cylinder_shell({}, axis, g.shaft_radius, 0.0, length, kShaftSegments, layers,
                                  /*inward_normals=*/false);
  m.append(engine::make_disc({}, -axis, g.shaft_radius, kShaftSegments, 1));
  m.append(engine::make_disc(axis * length, axis, g.shaft_radius, kShaftSegments, 1));
  return m;
}

} // namespace

std::vector<TwistPoint> ft4_default_twist() {
  return {{0.006, 3.0 * kDeg},  {0.010, 15.0 * kDeg}, {0.014, 30.0 * kDeg},
          {0.018, 47.0 * kDeg}, {0.022, 63.0 * kDeg}, {0.024, 65.0 * kDeg}};
}

void validate(const BladeGeometry& g) {
  if (!std::isfinite(g.tip_radius) || !(g.tip_radius > 0.0))
    fail("tip_radius", metres(g.tip_radius), "> 0 m");
  if (!std::isfinite(g.shaft_radius) || !(g.shaft_radius > 0.0) || !(g.shaft_radius < g.tip_radius))
    fail("shaft_radius", metres(g.shaft_radius), "(0, tip_radius = " + metres(g.tip_radius) + ")");
  // A plate wider than its radius is not an impeller blade, and it keeps every point of a section
  // closer to the axis than the tip (the tip is laid on the cylinder of tip_radius).
  if (!std::isfinite(g.chord) || !(g.chord > 0.0) || !(g.chord <= g.tip_radius))
    fail("chord", metres(g.chord), "(0, tip_radius = " + metres(g.tip_radius) + "]");
  if (!std::isfinite(g.thickness) || !(g.thickness > 0.0) || !(g.thickness < g.chord))
    fail("thickness", metres(g.thickness), "(0, chord = " + metres(g.chord) + ")");
  if (g.twist.empty())
    throw InputError("FT4 blade geometry: twist has no nodes; allowed: at least one (radius, "
                     "angle) node");
  for (std::size_t i = 0; i < g.twist.size(); ++i) {
    const std::string at = "twist[" + std::to_string(i) + "]";
    const TwistPoint& p = g.twist[i];
    if (!std::isfinite(p.radius) || !(p.radius >= 0.0))
      fail(at + ".radius", metres(p.radius), ">= 0 m");
    if (i > 0 && !(p.radius > g.twist[i - 1].radius))
      fail(at + ".radius", metres(p.radius),
           "> the previous node's radius " + metres(g.twist[i - 1].radius) +
               " (strictly increasing)");
    if (!std::isfinite(p.angle) || !(p.angle >= 0.0) || !(p.angle < std::numbers::pi / 2.0))
      fail(at + ".angle", fmt_g(p.angle, 8) + " rad", "[0, pi/2) rad, i.e. [0, 90) deg");
  }
  if (g.handedness != Handedness::right && g.handedness != Handedness::left)
    fail("handedness", std::to_string(static_cast<int>(g.handedness)), "right or left");
  if (g.shaft_length && (!std::isfinite(*g.shaft_length) || !(*g.shaft_length > 0.5 * g.thickness)))
    fail("shaft_length", metres(*g.shaft_length),
         "> thickness / 2 = " + metres(0.5 * g.thickness) +
             " (above the plate at the axis), or no shaft");
  const std::string seg_range = "[1, " + std::to_string(kMaxBladeSegments) + "]";
  if (g.radial_segments < 1 || g.radial_segments > kMaxBladeSegments)
    fail("radial_segments", std::to_string(g.radial_segments), seg_range);
  if (g.chord_segments < 1 || g.chord_segments > kMaxBladeSegments)
    fail("chord_segments", std::to_string(g.chord_segments), seg_range);
}

double face_angle(const BladeGeometry& g, double r) {
  const std::vector<TwistPoint>& t = g.twist;
  DEMCAL_ASSERT(!t.empty(), "face_angle needs a twist table (validate the geometry first)");
  if (r <= t.front().radius) {
    if (t.size() == 1) return t[0].angle;
    const double slope = (t[1].angle - t[0].angle) / (t[1].radius - t[0].radius);
    return std::clamp(t[0].angle - slope * (t[0].radius - r), 0.0, t[0].angle);
  }
  if (r >= t.back().radius) return t.back().angle;
  const auto hi = std::upper_bound(t.begin(), t.end(), r,
                                   [](double v, const TwistPoint& p) { return v < p.radius; });
  const TwistPoint& b = *hi;
  const TwistPoint& a = *(hi - 1);
  const double s = (r - a.radius) / (b.radius - a.radius);
  return a.angle + s * (b.angle - a.angle);
}

double blade_tip_height(const BladeGeometry& g) {
  const double th = face_angle(g, g.tip_radius);
  return g.chord * std::sin(th) + g.thickness * std::cos(th);
}

engine::TriangleMesh make_ft4_blade(const BladeGeometry& g) {
  validate(g);
  // Signed station coordinate rho along x from -tip to +tip; the negative half mirrors the
  // positive one exactly, so blade 2 is blade 1 rotated by 180 degrees to the last bit.
  const std::vector<double> half = half_stations(g);
  std::vector<double> rho;
  for (std::size_t i = half.size() - 1; i >= 1; --i)
    rho.push_back(-half[i]);
  rho.insert(rho.end(), half.begin(), half.end());

  const int nc = g.chord_segments;
  const std::size_t ring = 2 * static_cast<std::size_t>(nc + 1);
  const double hand = g.handedness == Handedness::right ? 1.0 : -1.0;
  const double R = g.tip_radius;

  // Section at station rho: the chord x thickness rectangle in the plane perpendicular to x, with
  // chord direction a = (0, cos T, h sin T) and thickness direction b = (0, -h sin T, cos T),
  // T = sign(rho) theta(|rho|) (blade 2 is blade 1 turned by 180 degrees, which maps (rho, u, w)
  // to (-rho, -u, w) and T to -T). (a, b, +x) is right-handed. x = rho sqrt(1 - (y/R)^2) lays
  // the tip on the cylinder of radius R (uniform clearance to the vessel wall) and keeps every
  // other point inside it: |p|^2 = rho^2 + y^2 (1 - rho^2 / R^2) <= R^2.
  // Ring order: upper face (w = +t/2) with u rising, leading edge, lower face (w = -t/2) with u
  // falling, trailing edge; it turns clockwise about +x, so the sweep faces below point out.
  engine::TriangleMesh m;
  m.vertices.reserve(rho.size() * ring);
  for (double p : rho) {
    const double T = (p < 0.0 ? -1.0 : 1.0) * mesh_angle(g, std::abs(p));
    const double c = std::cos(T), s = std::sin(T);
    for (std::size_t k = 0; k < ring; ++k) {
      const bool upper = k <= static_cast<std::size_t>(nc);
      const int j = upper ? static_cast<int>(k) : static_cast<int>(ring - 1 - k);
      // Integer numerator: u_(nc-j) = -u_j exactly.
      const double u = g.chord * (2 * j - nc) / (2.0 * nc);
      const double w = upper ? 0.5 * g.thickness : -0.5 * g.thickness;
      const double y = u * c - w * hand * s;
      const double z = u * hand * s + w * c;
      m.vertices.push_back({p * std::sqrt(1.0 - (y / R) * (y / R)), y, z});
    }
  }
  auto id = [&](std::size_t station, std::size_t k) {
    return static_cast<std::uint32_t>(station * ring + k % ring);
  };
  // Sweep: (P(i+1,k) - P(i,k)) x (P(i,k+1) - P(i,k)) ~ x x (ring direction) = outward: +b on the
  // upper face (ring along +a), -b on the lower, +a on the leading edge (ring along -b).
  // The twist makes each cell a skew quad whose corners leave its mean plane by about
  // d(theta) du / 4; of its two diagonals the one folding outwards (convex) is taken, so the
  // faces lie outside the ruled surface and the plate can only thicken, never thin or turn
  // inside out, even at coarse resolution (with one cell across the 10 mm chord and 16 deg of
  // twist per cell the fold is about 0.7 mm on each face: the other diagonal on both faces would
  // turn the 0.9 mm plate inside out).
  auto at = [&](std::uint32_t v) -> const engine::Vec3& { return m.vertices[v]; };
  for (std::size_t i = 0; i + 1 < rho.size(); ++i)
    for (std::size_t k = 0; k < ring; ++k) {
      const std::uint32_t a0 = id(i, k), b0 = id(i + 1, k), c0 = id(i + 1, k + 1),
                          d0 = id(i, k + 1);
      const engine::Vec3 n_abc = cross(at(b0) - at(a0), at(c0) - at(a0));
      if (dot(at(d0) - at(a0), n_abc) > 0.0) { // d in front of (a, b, c): a-c would be concave
        m.faces.push_back({a0, b0, d0});
        m.faces.push_back({b0, c0, d0});
      } else {
        m.faces.push_back({a0, b0, c0});
        m.faces.push_back({a0, c0, d0});
      }
    }
  // Tip caps between the upper row j and the lower row j: facing +x at rho = +R and -x at -R.
  const std::size_t last = rho.size() - 1;
  for (int j = 0; j < nc; ++j) {
    const std::size_t tj = static_cast<std::size_t>(j), tj1 = tj + 1;
    const std::size_t bj = ring - 1 - tj, bj1 = ring - 2 - tj;
    m.faces.push_back({id(last, tj), id(last, bj), id(last, bj1)});
    m.faces.push_back({id(last, tj), id(last, bj1), id(last, tj1)});
    m.faces.push_back({id(0, tj), id(0, bj1), id(0, bj)});
    m.faces.push_back({id(0, tj), id(0, tj1), id(0, bj1)});
  }
  if (g.shaft_length) m.append(make_shaft(g, *g.shaft_length));
  m.finalize();
  DEMCAL_ASSERT(is_closed(m) && signed_volume(m) > 0.0,
                "the FT4 blade mesh must be a closed solid with outward normals");
  return m;
}

double blade_swept_radius(const engine::TriangleMesh& mesh) {
  double r2 = 0.0;
  for (const engine::Vec3& v : mesh.vertices)
    r2 = std::max(r2, v.x * v.x + v.y * v.y);
  return std::sqrt(r2);
}

BladeGeometry blade_from_json(const nlohmann::json& j, const std::string& path_prefix) {
  return blade_from_json(JsonNode(j, "FT4 blade", path_prefix));
}

BladeGeometry blade_from_json(const JsonNode& node) {
  node.allow_keys({"tip_radius_mm", "shaft_radius_mm", "thickness_mm", "chord_mm", "twist",
                   "handedness", "shaft_length_mm", "radial_segments", "chord_segments"});
  BladeGeometry g;
  const double mm = 1e-3;
  // A length in mm, > 0 and below (or up to) another field's value; absent: the default.
  auto length = [&](const char* key, double fallback, const char* bound_key, double bound,
                    bool bound_open) {
    if (!node.has(key)) return fallback;
    const JsonNode c = node.child(key);
    const double v = c.as_number(Range::positive());
    const double hi = bound / mm;
    if (bound_key && (bound_open ? !(v < hi) : !(v <= hi)))
      c.fail("value " + fmt_g(v, 8) + " out of range; allowed: (0, " + bound_key + " = " +
             fmt_g(hi, 8) + (bound_open ? ")" : "]"));
    return v * mm;
  };
  g.tip_radius = length("tip_radius_mm", g.tip_radius, nullptr, 0.0, false);
  g.shaft_radius = length("shaft_radius_mm", g.shaft_radius, "tip_radius_mm", g.tip_radius, true);
  g.chord = length("chord_mm", g.chord, "tip_radius_mm", g.tip_radius, false);
  g.thickness = length("thickness_mm", g.thickness, "chord_mm", g.chord, true);
  if (node.has("twist")) {
    g.twist.clear();
    for (const JsonNode& e : node.array("twist", 1)) {
      if (!e.raw().is_array() || e.size() != 2) e.fail("expected [r_mm, angle_deg]");
      const double r = e.at(0).as_number(Range::non_negative()) * mm;
      if (!g.twist.empty() && !(r > g.twist.back().radius))
        e.at(0).fail("radii must increase strictly; allowed: > " +
                     fmt_g(g.twist.back().radius / mm, 8) + " (the previous node's r_mm)");
      const double a = e.at(1).as_number(Range{0.0, 90.0, false, true}) * kDeg;
      g.twist.push_back({r, a});
    }
  }
  g.handedness = node.choice("handedness", {"right", "left"}, "right") == "right"
                     ? Handedness::right
                     : Handedness::left;
  if (node.has("shaft_length_mm")) {
    const double half_t = 0.5 * g.thickness / mm;
    const JsonNode s = node.child("shaft_length_mm");
    const double v = s.as_number(Range::non_negative());
    if (v == 0.0)
      g.shaft_length.reset();
    else if (!(v > half_t))
      s.fail("value " + fmt_g(v, 8) + " out of range; allowed: 0 (no shaft) or > " +
             fmt_g(half_t, 8) + " (thickness_mm / 2, above the plate at the axis)");
    else
      g.shaft_length = v * mm;
  }
  g.radial_segments =
      static_cast<int>(node.integer("radial_segments", 1, kMaxBladeSegments, g.radial_segments));
  g.chord_segments =
      static_cast<int>(node.integer("chord_segments", 1, kMaxBladeSegments, g.chord_segments));
  // Every field was range-checked above with its path; this only restates the invariants.
  try {
    validate(g);
  } catch (const InputError& e) {
    node.fail(e.what());
  }
  return g;
}

} // namespace demcal::experiments
