// The FT4 48 mm twisted blade mesh (docs/ft4_blade.md): closed and outward, its size, twist law,
// tip height, two-fold symmetry and handedness against NOTES.md section 4, STL round trip,
// contact detection through MeshGrid, and rejection of bad geometry and JSON.
#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <vector>

#include "demcal/engine/mesh.hpp"
#include "demcal/experiments/ft4_blade.hpp"
#include "demcal/util/error.hpp"
#include "temp_dir.hpp"

using demcal::InputError;
using demcal::engine::MeshContact;
using demcal::engine::MeshGrid;
using demcal::engine::TriangleMesh;
using demcal::engine::Vec3;
using namespace demcal::experiments;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

BladeGeometry no_shaft() {
  BladeGeometry g;
  g.shaft_length.reset();
  return g;
}

Vec3 centroid(const TriangleMesh& m, std::size_t f) {
  const auto& t = m.faces[f];
  return (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) * (1.0 / 3.0);
}

double radius_of(const Vec3& p) {
  return std::hypot(p.x, p.y);
}

/// Faces of blade 1 (x > 0) whose centroid is near the mid-chord line (|y| < band) and within dr
/// of radius r, with the normal's z component of the given sign (+1: upper face, -1: lower).
std::vector<std::size_t> faces_near(const TriangleMesh& m, double r, double dr, double band,
                                    int z_sign) {
  std::vector<std::size_t> out;
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    const Vec3 c = centroid(m, f);
    if (c.x <= 0.0 || std::abs(c.y) >= band || std::abs(radius_of(c) - r) >= dr) continue;
    if (m.normals[f].z * z_sign > 0.05) out.push_back(f);
  }
  return out;
}

/// Face angle to the horizontal measured from a face normal: the slope of the face along the
/// circumferential direction, atan(|n . e_phi| / |n_z|).
double measured_angle(const TriangleMesh& m, std::size_t f) {
  const Vec3 c = centroid(m, f);
  const double r = radius_of(c);
  const Vec3 e_phi{-c.y / r, c.x / r, 0.0};
  const Vec3& n = m.normals[f];
  return std::atan2(std::abs(dot(n, e_phi)), std::abs(n.z));
}

std::string error_of(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

struct Box {
  Vec3 lo{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
          std::numeric_limits<double>::max()};
  Vec3 hi{-std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(),
          -std::numeric_limits<double>::max()};
};

Box bounding_box(const TriangleMesh& m) {
  Box b;
  for (const Vec3& v : m.vertices) {
    b.lo = {std::min(b.lo.x, v.x), std::min(b.lo.y, v.y), std::min(b.lo.z, v.z)};
    b.hi = {std::max(b.hi.x, v.x), std::max(b.hi.y, v.y), std::max(b.hi.z, v.z)};
  }
  return b;
}

bool near(const Vec3& a, const Vec3& b, double tol) {
  return std::abs(a.x - b.x) <= tol && std::abs(a.y - b.y) <= tol && std::abs(a.z - b.z) <= tol;
}

/// For the faces of blade 1 near mid-radius and mid-chord: the z components of the normals of
/// the faces that face the motion of a blade turning at omega (sign: +1 anti-clockwise seen from
/// above) while descending on a 5 degree helix at the tip.
std::vector<double> leading_normal_z(const TriangleMesh& m, const BladeGeometry& g, double omega) {
  const double r_mid = 0.5 * (g.shaft_radius + g.tip_radius);
  const double v_down = std::abs(omega) * g.tip_radius * std::tan(5.0 * kDeg);
  std::vector<double> out;
  for (int side : {+1, -1})
    for (std::size_t f : faces_near(m, r_mid, 0.5e-3, 0.25 * g.chord, side)) {
      const Vec3 c = centroid(m, f);
      const Vec3 v{-omega * c.y, omega * c.x, -v_down};
      if (dot(m.normals[f], v) > 0.0) out.push_back(m.normals[f].z);
    }
  return out;
}

void check_closed(const TriangleMesh& m) {
  REQUIRE(m.finalized());
  for (std::size_t e = 0; e < m.edges.size(); ++e)
    REQUIRE(m.edge_face_start[e + 1] - m.edge_face_start[e] == 2u);
  CHECK(m.cleanup.boundary_edges == 0u);
  CHECK(m.cleanup.nonmanifold_edges == 0u);
  CHECK(m.cleanup.inconsistent_edges == 0u);
  CHECK(is_closed(m));
  CHECK_NOTHROW(validate_orientation(m, "blade", demcal::engine::MeshSide::outside));
}

} // namespace

TEST_CASE("FT4 blade: watertight and outward with the plate volume") {
  SECTION("plate only") {
    const BladeGeometry g = no_shaft();
    const TriangleMesh m = make_ft4_blade(g);
    check_closed(m);
    // The section is a chord x thickness rectangle at every station; the tip-arc factor
    // sqrt(1 - (y/R)^2) removes under 1 %.
    const double plate = 2.0 * g.tip_radius * g.chord * g.thickness;
    CHECK(signed_volume(m) > 0.0);
    CHECK(signed_volume(m) == Approx(plate).epsilon(0.05));
  }
  SECTION("plate and shaft") {
    const BladeGeometry g;
    const TriangleMesh m = make_ft4_blade(g);
    check_closed(m);
    const double expected = 2.0 * g.tip_radius * g.chord * g.thickness +
                            std::numbers::pi * g.shaft_radius * g.shaft_radius * *g.shaft_length;
    CHECK(signed_volume(m) == Approx(expected).epsilon(0.05));
  }
  SECTION("left-handed and coarsest") {
    BladeGeometry g;
    g.handedness = Handedness::left;
    g.radial_segments = 1;
    g.chord_segments = 1;
    const TriangleMesh m = make_ft4_blade(g);
    check_closed(m);
    g.shaft_length.reset();
    const TriangleMesh p = make_ft4_blade(g);
    check_closed(p);
    // One cell across the chord with up to 16 deg of twist per cell: the convex diagonals make
    // the plate thicker than its sections, never thinner.
    CHECK(signed_volume(p) > 0.99 * 2.0 * g.tip_radius * g.chord * g.thickness);
  }
}

TEST_CASE("FT4 blade: swept radius equals the tip radius") {
  for (bool shaft : {true, false}) {
    BladeGeometry g;
    if (!shaft) g.shaft_length.reset();
    const TriangleMesh m = make_ft4_blade(g);
    CHECK(std::abs(blade_swept_radius(m) - g.tip_radius) <= 1e-9);
  }
  BladeGeometry g;
  g.tip_radius = 0.030;
  CHECK(std::abs(blade_swept_radius(make_ft4_blade(g)) - 0.030) <= 1e-9);
}

TEST_CASE("FT4 blade: twist law interpolates the NOTES table") {
  const BladeGeometry g;
  const std::array<std::array<double, 2>, 6> table{
      {{6, 3}, {10, 15}, {14, 30}, {18, 47}, {22, 63}, {24, 65}}};
  for (const auto& [r_mm, deg] : table)
    CHECK(face_angle(g, r_mm * 1e-3) / kDeg == Approx(deg).margin(1e-12));
  CHECK(face_angle(g, 0.012) / kDeg == Approx(22.5).margin(1e-12));
  // Below 6 mm the first segment (3 deg/mm) is extended and clamped at 0: 0 from 5 mm inwards.
  CHECK(face_angle(g, 0.0055) / kDeg == Approx(1.5).margin(1e-12));
  CHECK(face_angle(g, 0.005) == Approx(0.0).margin(1e-15));
  CHECK(face_angle(g, g.shaft_radius) == 0.0);
  CHECK(face_angle(g, 0.0) == 0.0);
  CHECK(face_angle(g, 0.030) / kDeg == Approx(65.0).margin(1e-12));
  BladeGeometry one;
  one.twist = {{0.01, 20.0 * kDeg}};
  CHECK(face_angle(one, 0.004) / kDeg == Approx(20.0));
  CHECK(face_angle(one, 0.02) / kDeg == Approx(20.0));
  // A law falling outwards is held at its first angle towards the shaft (clamped to [0, first]).
  BladeGeometry falling;
  falling.twist = {{0.010, 30.0 * kDeg}, {0.020, 10.0 * kDeg}};
  CHECK(face_angle(falling, 0.005) / kDeg == Approx(30.0));
  CHECK(face_angle(falling, 0.015) / kDeg == Approx(20.0));
}

TEST_CASE("FT4 blade: face angle measured from the mesh matches the table") {
  const BladeGeometry g = no_shaft();
  const TriangleMesh m = make_ft4_blade(g);
  const double dr = 0.5 * (g.tip_radius - g.shaft_radius) / g.radial_segments;
  const std::array<std::array<double, 2>, 5> table{
      {{6, 3}, {10, 15}, {14, 30}, {18, 47}, {22, 63}}};
  for (const auto& [r_mm, deg] : table)
    for (int side : {+1, -1}) {
      const std::vector<std::size_t> faces = faces_near(m, r_mm * 1e-3, dr, 0.1 * g.chord, side);
      REQUIRE(faces.size() >= 2u);
      double sum = 0.0;
      for (std::size_t f : faces)
        sum += measured_angle(m, f);
      INFO("r = " << r_mm << " mm, side " << side << ", " << faces.size() << " faces");
      CHECK(sum / static_cast<double>(faces.size()) / kDeg == Approx(deg).margin(1.0));
    }
}

TEST_CASE("FT4 blade: vertical extent at the tip") {
  const BladeGeometry g;
  const double h = blade_tip_height(g);
  // NOTES.md section 4: about 9.7 mm.
  CHECK(h > 8.5e-3);
  CHECK(h < 10.5e-3);
  const TriangleMesh m = make_ft4_blade(g);
  double z_lo = 1.0, z_hi = -1.0;
  int tip_vertices = 0;
  for (const Vec3& v : m.vertices)
    if (v.x > 0.0 && radius_of(v) > g.tip_radius - 1e-9) {
      z_lo = std::min(z_lo, v.z);
      z_hi = std::max(z_hi, v.z);
      ++tip_vertices;
    }
  CHECK(tip_vertices == 2 * (g.chord_segments + 1));
  CHECK(z_hi - z_lo == Approx(h).margin(1e-12));
  CHECK(z_hi - z_lo > 8.5e-3);
  CHECK(z_hi - z_lo < 10.5e-3);
}

TEST_CASE("FT4 blade: two-fold symmetry about the axis") {
  const TriangleMesh m = make_ft4_blade(BladeGeometry{});
  std::vector<Vec3> sorted = m.vertices;
  auto less = [](const Vec3& a, const Vec3& b) {
    return a.x != b.x ? a.x < b.x : (a.y != b.y ? a.y < b.y : a.z < b.z);
  };
  std::sort(sorted.begin(), sorted.end(), less);
  std::size_t unmatched = 0;
  for (const Vec3& v : m.vertices) {
    const Vec3 rot{-v.x, -v.y, v.z};
    // Candidates within the tolerance in x, then a full comparison.
    auto it =
        std::lower_bound(sorted.begin(), sorted.end(), Vec3{rot.x - 1e-12, -1e300, -1e300}, less);
    bool found = false;
    for (; it != sorted.end() && it->x <= rot.x + 1e-12 && !found; ++it)
      found = near(*it, rot, 1e-12);
    unmatched += found ? 0 : 1;
  }
  CHECK(unmatched == 0u);
}

TEST_CASE("FT4 blade: right-handed test stroke compacts and conditioning slices") {
  SECTION("right (default)") {
    const BladeGeometry g;
    const TriangleMesh m = make_ft4_blade(g);
    // Test stroke: anti-clockwise seen from above (positive about +z), descending.
    const std::vector<double> test = leading_normal_z(m, g, +1.0);
    REQUIRE(!test.empty());
    for (double nz : test)
      CHECK(nz < 0.0);
    // Conditioning: clockwise, descending; the leading face's normal points up.
    const std::vector<double> cond = leading_normal_z(m, g, -1.0);
    REQUIRE(!cond.empty());
    for (double nz : cond)
      CHECK(nz > 0.0);
  }
  SECTION("left flips it") {
    BladeGeometry g;
    g.handedness = Handedness::left;
    const TriangleMesh m = make_ft4_blade(g);
    const std::vector<double> test = leading_normal_z(m, g, +1.0);
    REQUIRE(!test.empty());
    for (double nz : test)
      CHECK(nz > 0.0);
    const std::vector<double> cond = leading_normal_z(m, g, -1.0);
    REQUIRE(!cond.empty());
    for (double nz : cond)
      CHECK(nz < 0.0);
  }
}

TEST_CASE("FT4 blade: STL round trip binary and ascii") {
  const TriangleMesh m = make_ft4_blade(BladeGeometry{});
  const demcal::testing::TempDir dir;
  const Box b0 = bounding_box(m);
  for (bool binary : {true, false}) {
    const std::string path = dir.file(binary ? "blade_bin.stl" : "blade_ascii.stl");
    if (binary)
      write_stl_binary(m, path, "FT4 blade");
    else
      write_stl_ascii(m, path, "FT4 blade");
    demcal::engine::StlReport report;
    const TriangleMesh back = demcal::engine::read_stl(path, {}, &report);
    INFO((binary ? "binary" : "ascii"));
    CHECK(back.faces.size() == m.faces.size());
    CHECK(report.closed);
    const Box b1 = bounding_box(back);
    CHECK(near(b0.lo, b1.lo, 1e-6));
    CHECK(near(b0.hi, b1.hi, 1e-6));
  }
}

TEST_CASE("FT4 blade: MeshGrid finds a sphere touching the face at mid radius") {
  const BladeGeometry g;
  const TriangleMesh m = make_ft4_blade(g);
  const MeshGrid grid(m);
  const double r_mid = 0.5 * (g.shaft_radius + g.tip_radius);
  const double r_sphere = 0.5e-3;
  for (int side : {+1, -1}) {
    const std::vector<std::size_t> faces = faces_near(m, r_mid, 0.5e-3, 0.2 * g.chord, side);
    REQUIRE(!faces.empty());
    const std::size_t f = faces.front();
    const Vec3 c = centroid(m, f);
    const Vec3& n = m.normals[f];
    std::array<MeshContact, 8> out{};
    const double overlap = 1e-5;
    const std::size_t hit = grid.contacts(c + n * (r_sphere - overlap), r_sphere, out.data(), 8);
    REQUIRE(hit == 1u);
    CHECK(out[0].delta == Approx(overlap).margin(1e-9));
    CHECK(near(out[0].n, -n, 1e-6));
    CHECK(grid.contacts(c + n * (r_sphere + 1e-3), r_sphere, out.data(), 8) == 0u);
  }
}

TEST_CASE("FT4 blade: validate rejects bad geometry naming the field") {
  struct Case {
    const char* field;
    std::function<void(BladeGeometry&)> edit;
  };
  const std::vector<Case> cases{
      {"tip_radius", [](BladeGeometry& g) { g.tip_radius = 0.0; }},
      {"tip_radius", [](BladeGeometry& g) { g.tip_radius = std::nan(""); }},
      {"shaft_radius", [](BladeGeometry& g) { g.shaft_radius = 0.0; }},
      {"shaft_radius", [](BladeGeometry& g) { g.shaft_radius = g.tip_radius; }},
      {"chord", [](BladeGeometry& g) { g.chord = -1e-3; }},
      {"chord", [](BladeGeometry& g) { g.chord = 1.5 * g.tip_radius; }},
      {"thickness", [](BladeGeometry& g) { g.thickness = 0.0; }},
      {"thickness", [](BladeGeometry& g) { g.thickness = g.chord; }},
      {"twist", [](BladeGeometry& g) { g.twist.clear(); }},
      {"twist[2].radius", [](BladeGeometry& g) { g.twist[2].radius = g.twist[1].radius; }},
      {"twist[0].radius", [](BladeGeometry& g) { g.twist[0].radius = -1e-3; }},
      {"twist[3].angle", [](BladeGeometry& g) { g.twist[3].angle = 90.0 * kDeg; }},
      {"twist[1].angle", [](BladeGeometry& g) { g.twist[1].angle = -0.1; }},
      {"shaft_length", [](BladeGeometry& g) { g.shaft_length = 0.0; }},
      {"radial_segments", [](BladeGeometry& g) { g.radial_segments = 0; }},
      {"chord_segments", [](BladeGeometry& g) { g.chord_segments = 0; }},
      {"chord_segments", [](BladeGeometry& g) { g.chord_segments = kMaxBladeSegments + 1; }},
  };
  CHECK_NOTHROW(validate(BladeGeometry{}));
  for (const Case& c : cases) {
    BladeGeometry g;
    c.edit(g);
    const std::string msg = error_of([&] { validate(g); });
    INFO(c.field << ": " << msg);
    CHECK(msg.find(std::string(c.field)) != std::string::npos);
    CHECK(msg.find("allowed") != std::string::npos);
    CHECK(error_of([&] { make_ft4_blade(g); }) == msg);
  }
}

TEST_CASE("FT4 blade: blade_from_json reads millimetres and rejects bad keys with the path") {
  const nlohmann::json j = {{"tip_radius_mm", 25.0},
                            {"shaft_radius_mm", 4.0},
                            {"thickness_mm", 1.0},
                            {"chord_mm", 11.0},
                            {"twist", {{5.0, 0.0}, {25.0, 60.0}}},
                            {"handedness", "left"},
                            {"shaft_length_mm", 80.0},
                            {"radial_segments", 10},
                            {"chord_segments", 4}};
  const BladeGeometry g = blade_from_json(j, "/ft4/blade");
  CHECK(g.tip_radius == Approx(0.025));
  CHECK(g.shaft_radius == Approx(0.004));
  CHECK(g.thickness == Approx(0.001));
  CHECK(g.chord == Approx(0.011));
  REQUIRE(g.twist.size() == 2);
  CHECK(g.twist[1].radius == Approx(0.025));
  CHECK(g.twist[1].angle == Approx(60.0 * kDeg));
  CHECK(g.handedness == Handedness::left);
  REQUIRE(g.shaft_length);
  CHECK(*g.shaft_length == Approx(0.08));
  CHECK(g.radial_segments == 10);
  CHECK(g.chord_segments == 4);

  const BladeGeometry d = blade_from_json(nlohmann::json::object(), "/blade");
  CHECK(d.tip_radius == Approx(BladeGeometry{}.tip_radius));
  CHECK(d.twist.size() == BladeGeometry{}.twist.size());
  CHECK(!blade_from_json({{"shaft_length_mm", 0}}, "").shaft_length);

  SECTION("unknown key") {
    const std::string msg = error_of([] { blade_from_json({{"tip_diameter_mm", 48}}, "/blade"); });
    CHECK(msg.find("/blade/tip_diameter_mm") != std::string::npos);
    CHECK(msg.find("unknown key") != std::string::npos);
  }
  SECTION("out of range values name the path and range") {
    std::string msg = error_of([] { blade_from_json({{"thickness_mm", 12.0}}, "/blade"); });
    CHECK(msg.find("/blade/thickness_mm") != std::string::npos);
    CHECK(msg.find("allowed") != std::string::npos);
    msg = error_of([] { blade_from_json({{"twist", {{6, 3}, {6, 15}}}}, "/blade"); });
    CHECK(msg.find("/blade/twist/1/0") != std::string::npos);
    msg = error_of([] { blade_from_json({{"twist", {{6, 3}, {10, 95}}}}, "/blade"); });
    CHECK(msg.find("/blade/twist/1/1") != std::string::npos);
    CHECK(msg.find("[0, 90)") != std::string::npos);
    msg = error_of([] { blade_from_json({{"twist", {{6, 3, 1}}}}, "/blade"); });
    CHECK(msg.find("/blade/twist/0") != std::string::npos);
    msg = error_of([] { blade_from_json({{"handedness", "clockwise"}}, "/blade"); });
    CHECK(msg.find("/blade/handedness") != std::string::npos);
    msg = error_of([] { blade_from_json({{"radial_segments", 0}}, "/blade"); });
    CHECK(msg.find("/blade/radial_segments") != std::string::npos);
    msg = error_of([] { blade_from_json({{"shaft_length_mm", 0.1}}, "/blade"); });
    CHECK(msg.find("/blade/shaft_length_mm") != std::string::npos);
    msg = error_of([] { blade_from_json({{"shaft_radius_mm", 30.0}}, "/blade"); });
    CHECK(msg.find("/blade/shaft_radius_mm") != std::string::npos);
  }
}
