// Triangle meshes: STL input/output and validation, procedural meshes, closest-point
// classification, the contact dedupe rule against analytic geometry, and body-frame binning
// under rigid motion against brute force.
#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "demcal/engine/mesh.hpp"
#include "demcal/engine/walls.hpp"
#include "demcal/util/error.hpp"

using namespace demcal::engine;
using demcal::InputError;

namespace {

std::string data_file(const std::string& name) {
  return std::string(DEMCAL_SOURCE_DIR) + "/tests/engine/data/" + name;
}

std::string tmp_file(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(DEMCAL_BINARY_DIR) / "test_mesh_tmp";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// The message of the InputError thrown by read_stl (empty if none was thrown).
std::string stl_error(const std::string& path, const StlOptions& options = {}) {
  try {
    read_stl(path, options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

bool near(const Vec3& a, const Vec3& b, double tol) {
  return std::abs(a.x - b.x) <= tol && std::abs(a.y - b.y) <= tol && std::abs(a.z - b.z) <= tol;
}

Wall analytic_plane(const Vec3& point, const Vec3& normal) {
  Wall w;
  w.geometry = {WallType::plane, point, normalized(normal), 0.0, -1e300, 1e300};
  w.place(0.0);
  return w;
}

constexpr std::size_t kMax = 16;

struct Found {
  std::size_t n = 0;
  std::array<MeshContact, kMax> c{};
};

Found query(const MeshGrid& g, const Vec3& x, double r) {
  Found f;
  f.n = g.contacts(x, r, f.c.data(), kMax);
  return f;
}

Found brute(const TriangleMesh& m, const Vec3& x, double r, const MeshContactOptions& o = {}) {
  Found f;
  f.n = mesh_contacts_brute_force(m, x, r, f.c.data(), kMax, o);
  return f;
}

/// Exactly one contact, equal to the analytic plane's to 1e-12 (delta, normal, point).
bool matches_plane(const Found& f, const Wall& plane, const Vec3& x, double r) {
  const WallContact w = plane.closest(x, r);
  if (f.n != 1) return false;
  const MeshContact& c = f.c[0];
  return std::abs(c.delta - w.delta) <= 1e-12 && near(c.n, w.n, 1e-12) &&
         near(c.point, w.point, 1e-12);
}

} // namespace

TEST_CASE("Closest point on a triangle: feature classification (Ericson 5.1.5)", "[unit][mesh]") {
  const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{0, 1, 0};
  struct Case {
    Vec3 p, q;
    MeshFeature f;
  };
  const Case cases[] = {
      {{0.2, 0.2, 0.5}, {0.2, 0.2, 0}, MeshFeature::face},
      {{0.5, -1, 0.3}, {0.5, 0, 0}, MeshFeature::edge0},  // below edge ab
      {{0.7, 0.7, 1}, {0.5, 0.5, 0}, MeshFeature::edge1}, // beyond edge bc
      {{-1, 0.5, -2}, {0, 0.5, 0}, MeshFeature::edge2},   // left of edge ca
      {{-1, -1, 2}, {0, 0, 0}, MeshFeature::vertex0},
      {{2, -0.5, 0}, {1, 0, 0}, MeshFeature::vertex1},
      {{-0.5, 3, 0.1}, {0, 1, 0}, MeshFeature::vertex2},
      {{0.5, 0, 1}, {0.5, 0, 0}, MeshFeature::edge0}, // on the boundary: the edge wins
      {{0, 0, 1}, {0, 0, 0}, MeshFeature::vertex0},   // over a vertex: the vertex wins
  };
  for (const Case& k : cases) {
    const TrianglePoint t = closest_point_on_triangle(k.p, a, b, c);
    INFO("p = " << k.p.x << " " << k.p.y << " " << k.p.z);
    CHECK(t.feature == k.f);
    CHECK(near(t.point, k.q, 1e-15));
  }
  // A non-axis-aligned triangle: the face point is the orthogonal projection.
  const Vec3 a2{0.1, 0.2, 0.3}, b2{1.1, 0.4, -0.2}, c2{0.3, 1.2, 0.5};
  const Vec3 n = normalized(cross(b2 - a2, c2 - a2));
  const Vec3 inside = a2 * 0.3 + b2 * 0.3 + c2 * 0.4;
  const TrianglePoint t = closest_point_on_triangle(inside + n * 0.7, a2, b2, c2);
  CHECK(t.feature == MeshFeature::face);
  CHECK(near(t.point, inside, 1e-14));
}

TEST_CASE("STL round trip, ASCII exact and binary to float precision", "[unit][mesh][stl]") {
  const TriangleMesh box = make_box({-0.1, 0.2, 0.3}, {0.45, 0.7, 1.3}, false, 2);
  const double volume = 0.55 * 0.5 * 1.0;
  REQUIRE(box.faces.size() == 6 * 2 * 2 * 2);

  SECTION("ASCII") {
    const std::string path = tmp_file("box_ascii.stl");
    write_stl_ascii(box, path, "box");
    StlReport rep;
    const TriangleMesh back = read_stl(path, {}, &rep);
    CHECK(rep.format == StlFormat::ascii);
    CHECK(rep.name == "box");
    CHECK(rep.triangles == box.faces.size());
    CHECK(rep.normals_checked == box.faces.size());
    CHECK(rep.normals_disagreeing == 0);
    CHECK(rep.cleanup.welded_vertices == 3 * box.faces.size() - box.vertices.size());
    CHECK(rep.closed);
    CHECK(rep.volume == Approx(volume).epsilon(1e-14));
    REQUIRE(back.faces.size() == box.faces.size());
    REQUIRE(back.vertices.size() == box.vertices.size());
    for (std::size_t f = 0; f < box.faces.size(); ++f)
      for (int k = 0; k < 3; ++k) {
        const Vec3 p = box.vertices[box.faces[f][k]], q = back.vertices[back.faces[f][k]];
        CHECK((p.x == q.x && p.y == q.y && p.z == q.z)); // shortest round-trip digits: exact
      }
  }
  SECTION("binary") {
    const std::string path = tmp_file("box_binary.stl");
    write_stl_binary(box, path, "box");
    const std::string bytes = read_bytes(path);
    REQUIRE(bytes.size() == 84 + 50 * box.faces.size());
    CHECK(bytes.compare(0, 6, "demcal") == 0); // never "solid"
    StlReport rep;
    const TriangleMesh back = read_stl(path, {}, &rep);
    CHECK(rep.format == StlFormat::binary);
    CHECK(rep.closed);
    CHECK(rep.volume == Approx(volume).epsilon(1e-6));
    REQUIRE(back.faces.size() == box.faces.size());
    CHECK(back.vertices.size() == box.vertices.size());
    auto f32 = [](double v) { return static_cast<double>(static_cast<float>(v)); };
    for (std::size_t f = 0; f < box.faces.size(); ++f)
      for (int k = 0; k < 3; ++k) {
        const Vec3 p = box.vertices[box.faces[f][k]], q = back.vertices[back.faces[f][k]];
        CHECK((f32(p.x) == q.x && f32(p.y) == q.y && f32(p.z) == q.z));
      }
  }
}

TEST_CASE("STL files on disk: ASCII, binary with a 'solid' header, scale", "[unit][mesh][stl]") {
  StlReport rep;
  const TriangleMesh a = read_stl(data_file("cube_ascii.stl"), {}, &rep);
  CHECK(rep.format == StlFormat::ascii);
  CHECK(rep.name == "cube");
  CHECK(a.faces.size() == 12);
  CHECK(a.vertices.size() == 8);
  CHECK(is_closed(a));
  CHECK(signed_volume(a) == Approx(1.0).epsilon(1e-15));

  const TriangleMesh b = read_stl(data_file("cube_binary_solid_header.stl"), {}, &rep);
  CHECK(rep.format == StlFormat::binary);
  CHECK(rep.name.rfind("solid", 0) == 0);
  CHECK(b.faces.size() == 12);
  CHECK(signed_volume(b) == Approx(1.0).epsilon(1e-15));

  // The same at run time: a binary file whose header we overwrite with "solid ...".
  const std::string path = tmp_file("solid_header.stl");
  write_stl_binary(make_box({0, 0, 0}, {2, 1, 1}, false, 3), path);
  std::string bytes = read_bytes(path);
  const std::string hdr = "solid looks like ASCII but is binary";
  bytes.replace(0, hdr.size(), hdr);
  write_bytes(path, bytes);
  const TriangleMesh c = read_stl(path, {}, &rep);
  CHECK(rep.format == StlFormat::binary);
  CHECK(signed_volume(c) == Approx(2.0).epsilon(1e-12));

  StlOptions mm;
  mm.scale = 1e-3;
  const TriangleMesh s = read_stl(data_file("cube_ascii.stl"), mm, &rep);
  CHECK(signed_volume(s) == Approx(1e-9).epsilon(1e-12));
  double top = 0.0;
  for (const Vec3& p : s.vertices)
    top = std::max({top, p.x, p.y, p.z});
  CHECK(top == Approx(1e-3));
}

TEST_CASE("Bad STL input is an InputError naming the file and the problem", "[unit][mesh][stl]") {
  using Catch::Contains;
  const std::string missing = tmp_file("does_not_exist.stl");
  std::filesystem::remove(missing);
  CHECK_THAT(stl_error(missing), Contains(missing) && Contains("cannot open"));

  const std::string empty = tmp_file("empty.stl");
  write_bytes(empty, "");
  CHECK_THAT(stl_error(empty), Contains("empty file"));

  const std::string trunc = data_file("cube_truncated.stl");
  CHECK_THAT(stl_error(trunc), Contains(trunc) && Contains("truncated or corrupt binary STL") &&
                                   Contains("12 triangles"));
  CHECK_THAT(stl_error(data_file("garbage.stl")), Contains("truncated or corrupt binary STL"));

  const std::string text = tmp_file("text.stl");
  write_bytes(text, "hello, world\n");
  CHECK_THAT(stl_error(text), Contains("not an STL file"));

  // An ASCII file cut in the middle of a facet (and too long to be a binary one).
  const std::string cut = tmp_file("cut_ascii.stl");
  const std::string ascii = read_bytes(data_file("cube_ascii.stl"));
  write_bytes(cut, ascii.substr(0, ascii.size() / 2));
  CHECK_THAT(stl_error(cut), Contains(cut) && Contains("ASCII STL, line") &&
                                 Contains("truncated file?") && Contains("nor is it a binary STL"));

  const std::string none = tmp_file("no_facets.stl");
  write_bytes(none, "solid nothing\nendsolid nothing\n");
  CHECK_THAT(stl_error(none), Contains("no triangles"));
  const std::string none_bin = tmp_file("no_facets_bin.stl");
  write_bytes(none_bin, std::string(84, '\0'));
  CHECK_THAT(stl_error(none_bin), Contains("no triangles"));

  const std::string nan_ascii = tmp_file("nan.stl");
  std::string with_nan = ascii;
  with_nan.replace(with_nan.find("vertex 0.0 1.0 0.0"), 18, "vertex 0.0 nan 0.0");
  write_bytes(nan_ascii, with_nan);
  CHECK_THAT(stl_error(nan_ascii), Contains("non-finite vertex coordinate") && Contains("line"));
  const std::string nan_bin = tmp_file("nan_bin.stl");
  std::string bin = read_bytes(data_file("cube_binary_solid_header.stl"));
  const float qnan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&bin[84 + 50 * 3 + 12 + 4], &qnan, 4);
  write_bytes(nan_bin, bin);
  CHECK_THAT(stl_error(nan_bin), Contains("facet 3 has a non-finite vertex coordinate"));

  const std::string quad = tmp_file("quad.stl");
  std::string four = ascii;
  const std::size_t at = four.find("    endloop");
  four.insert(at, "      vertex 1.0 0.0 0.0\n");
  write_bytes(quad, four);
  CHECK_THAT(stl_error(quad), Contains("more than 3 vertices"));

  // Closed and consistently wound, but inside out.
  const std::string inv = data_file("cube_inverted.stl");
  CHECK_THAT(stl_error(inv), Contains(inv) && Contains("inverted") && Contains("signed volume"));
  // Winding outward, stored normals inward.
  CHECK_THAT(stl_error(data_file("cube_bad_normals.stl")),
             Contains("inverted or inconsistent winding") && Contains("12 of 12"));
  // One facet wound against its neighbours (its stored normal follows its winding).
  TriangleMesh odd = make_box({0, 0, 0}, {1, 1, 1}, false);
  std::swap(odd.faces[5][1], odd.faces[5][2]);
  const std::string odd_path = tmp_file("odd.stl");
  write_stl_ascii(odd, odd_path);
  CHECK_THAT(stl_error(odd_path), Contains("inconsistent winding") && Contains("3 edge(s)"));

  // Degenerate facets: dropped and counted, or rejected on request; all degenerate: an error.
  const std::string degen = tmp_file("degenerate.stl");
  std::string extra = ascii;
  extra.insert(extra.rfind("endsolid"), "  facet normal 0 0 0\n    outer loop\n      vertex 0 0 0\n"
                                        "      vertex 0.5 0.5 0.5\n      vertex 1 1 1\n"
                                        "    endloop\n  endfacet\n");
  write_bytes(degen, extra);
  StlReport rep;
  const TriangleMesh kept = read_stl(degen, {}, &rep);
  CHECK(rep.cleanup.degenerate_faces == 1);
  CHECK(kept.faces.size() == 12);
  CHECK(is_closed(kept));
  StlOptions strict;
  strict.reject_degenerate = true;
  CHECK_THAT(stl_error(degen, strict), Contains("1 of 13 facets are degenerate (zero area)"));
  const std::string all_degen = tmp_file("all_degenerate.stl");
  write_bytes(all_degen, "solid d\n  facet normal 0 0 0\n    outer loop\n      vertex 0 0 0\n"
                         "      vertex 1 1 1\n      vertex 2 2 2\n    endloop\n  endfacet\n"
                         "endsolid d\n");
  CHECK_THAT(stl_error(all_degen), Contains("no face is left") && Contains("1 degenerate"));

  // Containers: particles inside need a closed mesh with inward normals.
  StlOptions container;
  container.side = MeshSide::inside;
  CHECK(stl_error(inv, container).empty());
  CHECK_THAT(stl_error(data_file("cube_ascii.stl"), container),
             Contains("inverted for a container") && Contains("flip"));
  container.flip = true;
  CHECK(signed_volume(read_stl(data_file("cube_ascii.stl"), container)) ==
        Approx(-1.0).epsilon(1e-15));

  StlOptions bad_scale;
  bad_scale.scale = 0.0;
  CHECK_THAT(stl_error(data_file("cube_ascii.stl"), bad_scale), Contains("scale"));
}

TEST_CASE("Procedural meshes: closedness, volume and normals on the particle side",
          "[unit][mesh]") {
  SECTION("box") {
    const Vec3 lo{-0.2, 0.1, 0.5}, hi{0.3, 0.4, 1.7};
    const double vol = 0.5 * 0.3 * 1.2;
    for (const bool inward : {false, true}) {
      const TriangleMesh b = make_box(lo, hi, inward, 3);
      CHECK(b.faces.size() == 6 * 9 * 2);
      CHECK(b.vertices.size() == 4 * 4 * 4 - 2 * 2 * 2); // surface points of a 4^3 lattice
      CHECK(is_closed(b));
      CHECK(signed_volume(b) == Approx(inward ? -vol : vol).epsilon(1e-13));
      const Vec3 mid = (lo + hi) * 0.5;
      for (std::size_t f = 0; f < b.faces.size(); ++f) {
        const auto& t = b.faces[f];
        const Vec3 cen = (b.vertices[t[0]] + b.vertices[t[1]] + b.vertices[t[2]]) * (1.0 / 3.0);
        CHECK(norm(b.normals[f]) == Approx(1.0));
        CHECK((dot(b.normals[f], cen - mid) > 0.0) == !inward);
      }
      CHECK_NOTHROW(validate_orientation(b, "box", inward ? MeshSide::inside : MeshSide::outside));
      CHECK_THROWS_AS(validate_orientation(b, "box", inward ? MeshSide::outside : MeshSide::inside),
                      InputError);
    }
  }
  SECTION("rectangle and disc") {
    const Vec3 n = normalized(Vec3{0.3, -0.2, 1.0});
    const TriangleMesh r = make_rectangle({1, 2, 3}, n, {1, 0, 0}, 0.6, 0.4, 5, 3);
    CHECK(r.faces.size() == 30);
    CHECK(r.vertices.size() == 24);
    CHECK(!is_closed(r));
    CHECK(r.cleanup.boundary_edges == 2 * (5 + 3));
    for (const Vec3& fn : r.normals)
      CHECK(near(fn, n, 1e-13));
    const TriangleMesh d = make_disc({0, 0, 1}, {0, 0, -1}, 0.5, 24, 3);
    CHECK(d.faces.size() == 24 + 2 * 24 * 2);
    CHECK(d.cleanup.boundary_edges == 24);
    for (const Vec3& fn : d.normals)
      CHECK(near(fn, {0, 0, -1}, 1e-15));
    CHECK_THROWS_WITH(make_rectangle({0, 0, 0}, {0, 0, 1}, {0, 0, 2}, 1, 1, 1, 1),
                      Catch::Contains("make_rectangle") && Catch::Contains("parallel"));
    CHECK_THROWS_AS(make_disc({0, 0, 0}, {0, 0, 1}, 1.0, 2, 1), InputError);
    CHECK_THROWS_AS(make_box({0, 0, 0}, {1, 0, 1}, false), InputError);
  }
  SECTION("cylinder shell, and a closed vessel with two caps") {
    const Vec3 c{0.1, -0.2, 0.3}, axis = normalized(Vec3{0.2, 0.1, 1.0});
    const double R = 0.04, z0 = -0.05, z1 = 0.07;
    const int N = 36;
    for (const bool inward : {false, true}) {
      const TriangleMesh s = make_cylinder_shell(c, axis, R, z0, z1, N, 4, inward);
      CHECK(s.faces.size() == static_cast<std::size_t>(2 * N * 4));
      CHECK(s.cleanup.boundary_edges == static_cast<std::size_t>(2 * N));
      for (std::size_t f = 0; f < s.faces.size(); ++f) {
        const auto& t = s.faces[f];
        const Vec3 cen = (s.vertices[t[0]] + s.vertices[t[1]] + s.vertices[t[2]]) * (1.0 / 3.0);
        const Vec3 rel = cen - c;
        const Vec3 radial = normalized(rel - axis * dot(rel, axis));
        // Perpendicular to the axis, within a sector of the centroid's radial direction, on the
        // particle side.
        CHECK(std::abs(dot(s.normals[f], axis)) < 1e-12);
        CHECK(dot(s.normals[f], radial) * (inward ? -1.0 : 1.0) >
              std::cos(2.0 * std::numbers::pi / N));
      }
    }
    TriangleMesh vessel = make_cylinder_shell(c, axis, R, z0, z1, N, 4, true);
    vessel.append(make_disc(c + axis * z0, axis, R, N, 2));  // bottom, facing the inside (+axis)
    vessel.append(make_disc(c + axis * z1, -axis, R, N, 2)); // top, facing -axis
    vessel.finalize();
    CHECK(is_closed(vessel));
    const double polygon = 0.5 * N * R * R * std::sin(2.0 * std::numbers::pi / N);
    CHECK(signed_volume(vessel) == Approx(-polygon * (z1 - z0)).epsilon(1e-12));
    CHECK_NOTHROW(validate_orientation(vessel, "vessel", MeshSide::inside));
  }
}

TEST_CASE("Flat triangulated plane: exactly one contact, the analytic plane's",
          "[unit][mesh][contact]") {
  const double r = 0.05;
  std::mt19937_64 rng(20240601);
  std::uniform_real_distribution<double> uni(0.0, 1.0);

  SECTION("axis-aligned 8x8, including positions exactly over edges and vertices") {
    const TriangleMesh m = make_rectangle({0.5, 0.5, 0}, {0, 0, 1}, {1, 0, 0}, 1.0, 1.0, 8, 8);
    const MeshGrid grid(m);
    const Wall plane = analytic_plane({0.5, 0.5, 0}, {0, 0, 1});
    int bad = 0;
    auto check = [&](const Vec3& x) {
      const Found g = query(grid, x, r);
      if (!matches_plane(g, plane, x, r) || !matches_plane(brute(m, x, r), plane, x, r)) ++bad;
    };
    for (int i = 0; i < 10000; ++i)
      check({uni(rng), uni(rng), r * (0.01 + 0.99 * uni(rng))});
    for (int i = 0; i <= 16; ++i) // vertices, edge midpoints, diagonal midpoints, cell centres
      for (int j = 0; j <= 16; ++j)
        for (const double d : {0.01 * r, 0.5 * r, 0.999 * r})
          check({i / 16.0, j / 16.0, d});
    for (int i = 0; i < 2000; ++i) { // along grid lines and diagonals, exactly
      const double s = uni(rng), d = r * (0.01 + 0.99 * uni(rng));
      const int k = static_cast<int>(uni(rng) * 9.0);
      check({k / 8.0, s, d});
      check({s, k / 8.0, d});
      check({s, s, d});
      check({s, 1.0 - s, d});
    }
    CHECK(bad == 0);
    // Behind the plane (one-sided) and out of reach: nothing.
    CHECK(query(grid, {0.3, 0.4, -0.01}, r).n == 0);
    CHECK(query(grid, {0.3, 0.4, r * 1.0001}, r).n == 0);
  }
  SECTION("tilted, off-centre 8x8") {
    const Vec3 centre{0.3, -0.2, 0.5}, n = normalized(Vec3{0.3, -0.2, 1.0});
    const TriangleMesh m = make_rectangle(centre, n, {1, 0.5, 0}, 1.0, 0.8, 8, 8);
    const MeshGrid grid(m, 0.07);
    const Wall plane = analytic_plane(centre, n);
    const Vec3 u = normalized(Vec3{1, 0.5, 0} - n * dot(n, Vec3{1, 0.5, 0})), v = cross(n, u);
    int bad = 0;
    auto check = [&](const Vec3& x) {
      if (!matches_plane(query(grid, x, r), plane, x, r)) ++bad;
    };
    for (int i = 0; i < 10000; ++i)
      check(centre + u * (uni(rng) - 0.5) + v * (0.8 * (uni(rng) - 0.5)) +
            n * (r * (0.01 + 0.99 * uni(rng))));
    for (const Vec3& p : m.vertices)
      check(p + n * (0.3 * r));
    for (const auto& e : m.edges)
      check((m.vertices[e[0]] + m.vertices[e[1]]) * 0.5 + n * (0.7 * r));
    CHECK(bad == 0);
  }
}

TEST_CASE("Sliding across a triangulated plane: no jump at edges and vertices",
          "[unit][mesh][contact]") {
  const TriangleMesh m = make_rectangle({0.5, 0.5, 0}, {0, 0, 1}, {1, 0, 0}, 1.0, 1.0, 8, 8);
  const MeshGrid grid(m);
  const double r = 0.05, d = 0.03;
  const std::array<std::array<Vec3, 2>, 4> lines{{{Vec3{0.01, 0.25, d}, Vec3{0.99, 0.25, d}},
                                                  {Vec3{0.01, 0.01, d}, Vec3{0.99, 0.99, d}},
                                                  {Vec3{0.01, 0.99, d}, Vec3{0.99, 0.01, d}},
                                                  {Vec3{0.02, 0.13, d}, Vec3{0.97, 0.71, d}}}};
  for (const auto& line : lines) {
    double max_jump_delta = 0.0, max_jump_n = 0.0;
    int not_one = 0;
    MeshContact prev{};
    for (int i = 0; i <= 5000; ++i) {
      const Vec3 x = line[0] + (line[1] - line[0]) * (i / 5000.0);
      const Found f = query(grid, x, r);
      if (f.n != 1) {
        ++not_one;
        continue;
      }
      if (i > 0) {
        max_jump_delta = std::max(max_jump_delta, std::abs(f.c[0].delta - prev.delta));
        max_jump_n = std::max(max_jump_n, norm(f.c[0].n - prev.n));
      }
      prev = f.c[0];
    }
    CHECK(not_one == 0);
    CHECK(max_jump_delta < 1e-12);
    CHECK(max_jump_n < 1e-12);
  }
}

namespace {

/// Roof (convex, normals up and outwards) or groove (concave, normals up and inwards) along the
/// y axis through the origin: two 1 x 1 rectangles sloping at angle beta from the horizontal.
TriangleMesh two_planes(double beta, bool convex) {
  const double s = convex ? -1.0 : 1.0;
  const Vec3 dl{-std::cos(beta), 0, s * std::sin(beta)}, dr{std::cos(beta), 0, s * std::sin(beta)};
  // Normals: perpendicular to the slope and to y, pointing up.
  const Vec3 nl = normalized(cross(Vec3{0, 1, 0}, dl)) * (cross(Vec3{0, 1, 0}, dl).z > 0 ? 1 : -1);
  const Vec3 nr = normalized(cross(Vec3{0, 1, 0}, dr)) * (cross(Vec3{0, 1, 0}, dr).z > 0 ? 1 : -1);
  TriangleMesh m = make_rectangle(dl * 0.5, nl, dl, 1.0, 1.0, 4, 6);
  m.append(make_rectangle(dr * 0.5, nr, dr, 1.0, 1.0, 4, 6));
  m.finalize();
  return m;
}

} // namespace

TEST_CASE("Convex ridge: one contact, edge or vertex on the ridge, none from inside",
          "[unit][mesh][contact]") {
  const double beta = 0.5, r = 0.05;
  const TriangleMesh m = two_planes(beta, true);
  REQUIRE(m.cleanup.inconsistent_edges == 0);
  REQUIRE(m.cleanup.boundary_edges == 2 * (2 * (4 + 6)) - 2 * 6);
  const MeshGrid grid(m);
  const Vec3 dl{-std::cos(beta), 0, -std::sin(beta)}, dr{std::cos(beta), 0, -std::sin(beta)};
  const Vec3 nl{-std::sin(beta), 0, std::cos(beta)}, nr{std::sin(beta), 0, std::cos(beta)};
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  int bad = 0, ridge = 0, faces = 0;
  for (int i = 0; i < 20000; ++i) {
    // Positions within 1.2 r of the ridge line, half of them on the ridge vertices' planes.
    const double y = i % 2 ? 0.4 * uni(rng) : std::round(2.0 * uni(rng)) / 6.0;
    const Vec3 x{1.2 * r * uni(rng), y, 1.2 * r * uni(rng)};
    const bool inside = dot(x, nl) < 0.0 && dot(x, nr) < 0.0;
    // Analytic distance to the roof: to either half-plane where x projects onto it, else to the
    // ridge line.
    const Vec3 xz{x.x, 0, x.z};
    double dist = norm(xz);
    bool on_ridge = true;
    if (dot(x, dl) > 0.0 && dot(x, nl) < dist) dist = dot(x, nl), on_ridge = false;
    if (dot(x, dr) > 0.0 && dot(x, nr) < dist) dist = dot(x, nr), on_ridge = false;
    const Found f = query(grid, x, r);
    const Found b = brute(m, x, r);
    if (f.n != b.n) ++bad;
    if (inside || dist >= r) {
      if (f.n != 0) ++bad;
      continue;
    }
    if (f.n != 1 || std::abs(f.c[0].delta - (r - dist)) > 1e-12) {
      ++bad;
      continue;
    }
    if (on_ridge) {
      ++ridge;
      if (f.c[0].feature == MeshFeature::face && norm(xz) > 1e-9) ++bad;
      if (!near(f.c[0].point, {0, y, 0}, 1e-12)) ++bad;
    } else
      ++faces;
  }
  CHECK(bad == 0);
  CHECK(ridge > 1000);
  CHECK(faces > 1000);
  // Directly over the ridge: one edge (or vertex) contact pointing straight down.
  for (const double y : {0.05, 1.0 / 6.0, 0.0}) {
    const Found f = query(grid, {0, y, 0.02}, r);
    REQUIRE(f.n == 1);
    CHECK(f.c[0].feature != MeshFeature::face);
    CHECK(f.c[0].delta == Approx(0.03).epsilon(1e-13));
    CHECK(near(f.c[0].n, {0, 0, -1}, 1e-14));
  }
  // Sliding over the ridge: the delta is 1-Lipschitz in x, the normal turns smoothly.
  double max_jump = 0.0;
  MeshContact prev{};
  for (int i = 0; i <= 4000; ++i) {
    const Vec3 x{-0.04 + 0.08 * i / 4000.0, 0.123, 0.03};
    const Found f = query(grid, x, r);
    REQUIRE(f.n == 1);
    if (i > 0) max_jump = std::max(max_jump, std::abs(f.c[0].delta - prev.delta));
    prev = f.c[0];
  }
  CHECK(max_jump <= 0.08 / 4000.0 + 1e-15);
}

TEST_CASE("Concave groove: two face contacts, a shallow crease merges into one",
          "[unit][mesh][contact]") {
  const double r = 0.05;
  SECTION("right-angle groove") {
    const double beta = std::numbers::pi / 4;
    const TriangleMesh m = two_planes(beta, false);
    const MeshGrid grid(m);
    const Vec3 nl{std::sin(beta), 0, std::cos(beta)}, nr{-std::sin(beta), 0, std::cos(beta)};
    for (const double y : {0.0, 0.1, 1.0 / 6.0}) {
      const Found f = query(grid, {0, y, 0.04}, r);
      REQUIRE(f.n == 2);
      for (std::size_t k = 0; k < 2; ++k) {
        // The face, or an interior edge of the flat side when x projects exactly onto one
        // (y = 0 and 1/6 are grid lines): the same contact.
        CHECK((f.c[k].feature == MeshFeature::face || is_edge(f.c[k].feature)));
        CHECK(f.c[k].delta == Approx(r - 0.04 * std::cos(beta)).epsilon(1e-13));
      }
      CHECK((near(f.c[0].n, -nl, 1e-14) || near(f.c[0].n, -nr, 1e-14)));
      CHECK(dot(f.c[0].n, f.c[1].n) == Approx(0.0).margin(1e-14));
    }
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> uni(-1.0, 1.0);
    int bad = 0;
    for (int i = 0; i < 10000; ++i) {
      const Vec3 x{1.2 * r * uni(rng), 0.4 * uni(rng), 1.2 * r * uni(rng)};
      const double dl = dot(x, nl), dr = dot(x, nr);
      if (dl < 0.0 || dr < 0.0) continue; // behind a wall (outside the groove)
      const std::size_t expect = (dl < r) + (dr < r);
      const Found f = query(grid, x, r);
      if (f.n != expect) ++bad;
      double sum = 0.0;
      for (std::size_t k = 0; k < f.n; ++k)
        sum += f.c[k].delta;
      if (std::abs(sum - ((dl < r ? r - dl : 0.0) + (dr < r ? r - dr : 0.0))) > 1e-12) ++bad;
    }
    CHECK(bad == 0);
  }
  SECTION("shallow crease (4 degrees between normals)") {
    const double beta = 0.5 * 4.0 * std::numbers::pi / 180.0;
    const TriangleMesh m = two_planes(beta, false);
    const Vec3 nl{std::sin(beta), 0, std::cos(beta)}, nr{-std::sin(beta), 0, std::cos(beta)};
    const MeshGrid merged(m);
    MeshContactOptions separate;
    separate.merge_angle = 0.0;
    const MeshGrid split(m, 0.0, separate);
    const Vec3 x{0.001, 0.2, 0.03};
    const Found f = query(merged, x, r);
    REQUIRE(f.n == 1);
    CHECK(f.c[0].delta == Approx(r - std::min(dot(x, nl), dot(x, nr))).epsilon(1e-13));
    CHECK(query(split, x, r).n == 2);
  }
}

TEST_CASE("Tessellated vessel wall: the default merge gives one contact at the true distance",
          "[unit][mesh][contact]") {
  // Inner wall of a 48-sector vessel: 7.5 degrees between neighbouring facets, below the default
  // merge angle. Without merging, a sphere near an edge touches both facets (two contacts, twice
  // the force, appearing with a jump); with it, one contact, the deepest.
  const double R = 0.1, r = 0.01;
  const TriangleMesh m = make_cylinder_shell({0, 0, 0}, {0, 0, 1}, R, 0.0, 0.1, 48, 4, true);
  const MeshGrid grid(m, 2 * r);
  MeshContactOptions off;
  off.merge_angle = 0.0;
  const MeshGrid split(m, 2 * r, off);
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  int bad = 0, doubled = 0;
  for (int i = 0; i < 10000; ++i) {
    // Inside the polygon (its apothem is R cos(pi/48)): beyond it a point is behind a facet.
    const double rho = R * std::cos(std::numbers::pi / 48) - 1.05 * r * uni(rng);
    const double th = 2 * std::numbers::pi * uni(rng);
    const Vec3 x{rho * std::cos(th), rho * std::sin(th), r + (0.1 - 2 * r) * uni(rng)};
    double dist = 1e300;
    for (const auto& t : m.faces)
      dist = std::min(dist, norm(closest_point_on_triangle(x, m.vertices[t[0]], m.vertices[t[1]],
                                                           m.vertices[t[2]])
                                     .point -
                                 x));
    const Found f = query(grid, x, r);
    if (dist >= r) {
      bad += f.n != 0;
      continue;
    }
    if (f.n != 1 || std::abs(f.c[0].delta - (r - dist)) > 1e-12) ++bad;
    doubled += query(split, x, r).n == 2;
  }
  CHECK(bad == 0);
  CHECK(doubled > 100);
}

TEST_CASE("Closed box: one contact from outside (faces, edges, corners), per wall from inside",
          "[unit][mesh][contact]") {
  const Vec3 lo{-0.1, 0.0, 0.2}, hi{0.2, 0.25, 0.4};
  const double r = 0.03;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  auto clampv = [&](const Vec3& x) {
    return Vec3{std::clamp(x.x, lo.x, hi.x), std::clamp(x.y, lo.y, hi.y),
                std::clamp(x.z, lo.z, hi.z)};
  };
  SECTION("solid box, particles outside") {
    const MeshGrid grid(make_box(lo, hi, false, 3));
    int bad = 0, corner = 0, edge = 0;
    for (int i = 0; i < 20000; ++i) {
      const Vec3 x{lo.x - r + (hi.x - lo.x + 2 * r) * uni(rng),
                   lo.y - r + (hi.y - lo.y + 2 * r) * uni(rng),
                   lo.z - r + (hi.z - lo.z + 2 * r) * uni(rng)};
      const Vec3 q = clampv(x);
      const double dist = norm(q - x);
      const Found f = query(grid, x, r);
      if (dist == 0.0) { // inside the solid
        if (f.n != 0) ++bad;
        continue;
      }
      const int out =
          (x.x < lo.x || x.x > hi.x) + (x.y < lo.y || x.y > hi.y) + (x.z < lo.z || x.z > hi.z);
      if (dist >= r) {
        if (f.n != 0) ++bad;
        continue;
      }
      corner += out == 3;
      edge += out == 2;
      if (f.n != 1 || std::abs(f.c[0].delta - (r - dist)) > 1e-12 ||
          !near(f.c[0].n, (q - x) * (1.0 / dist), 1e-9) || !near(f.c[0].point, q, 1e-12))
        ++bad;
    }
    CHECK(bad == 0);
    CHECK(corner > 50);
    CHECK(edge > 500);
  }
  SECTION("container, particles inside") {
    const MeshGrid grid(make_box(lo, hi, true, 3));
    int bad = 0, multi = 0;
    for (int i = 0; i < 20000; ++i) {
      const Vec3 x{lo.x + (hi.x - lo.x) * uni(rng), lo.y + (hi.y - lo.y) * uni(rng),
                   lo.z + (hi.z - lo.z) * uni(rng)};
      const double walls[6] = {x.x - lo.x, hi.x - x.x, x.y - lo.y,
                               hi.y - x.y, x.z - lo.z, hi.z - x.z};
      std::size_t expect = 0;
      double sum = 0.0;
      for (const double w : walls)
        if (w < r) ++expect, sum += r - w;
      const Found f = query(grid, x, r);
      double got = 0.0;
      for (std::size_t k = 0; k < f.n; ++k)
        got += f.c[k].delta;
      if (f.n != expect || std::abs(got - sum) > 1e-12) ++bad;
      multi += expect >= 2;
    }
    CHECK(bad == 0);
    CHECK(multi > 100);
    CHECK(query(grid, {hi.x + 0.01, 0.1, 0.3}, r).n == 0); // outside a container: no wall
  }
}

TEST_CASE("Convex polyhedra from outside: exactly one contact at the true distance",
          "[unit][mesh][contact]") {
  // Closed cylinder (30-degree edges between sectors, 90-degree rims, cap centres with 12 faces)
  // and a box, both rotated off the axes. For a convex solid the distance field outside has a
  // single minimum, so there must be exactly one contact, with delta = r - min_f |x - q_f|.
  const RigidPose tilt({0, 0, 0}, {0.01, -0.02, 0.03}, normalized(Vec3{0.3, -1.0, 0.6}), 0.9);
  TriangleMesh cyl = make_cylinder_shell({0, 0, 0}, {0, 0, 1}, 0.05, -0.04, 0.04, 12, 3, false);
  cyl.append(make_disc({0, 0, -0.04}, {0, 0, -1}, 0.05, 12, 2));
  cyl.append(make_disc({0, 0, 0.04}, {0, 0, 1}, 0.05, 12, 2));
  TriangleMesh box = make_box({-0.04, -0.03, -0.05}, {0.04, 0.03, 0.05}, false, 2);
  const double r = 0.02;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (TriangleMesh* m : {&cyl, &box}) {
    for (Vec3& p : m->vertices)
      p = tilt.to_world(p);
    m->finalize();
    REQUIRE(is_closed(*m));
    REQUIRE(signed_volume(*m) > 0.0);
    const MeshGrid grid(*m, 0.01);
    int bad = 0, touching = 0, non_face = 0;
    for (int i = 0; i < 20000; ++i) {
      const Vec3 x = tilt.origin() + Vec3{uni(rng), uni(rng), uni(rng)} * 0.075;
      bool inside = true;
      double dist = 1e300;
      for (std::size_t f = 0; f < m->faces.size(); ++f) {
        const auto& t = m->faces[f];
        const Vec3& a = m->vertices[t[0]];
        inside &= dot(x - a, m->normals[f]) < 0.0;
        dist = std::min(
            dist,
            norm(closest_point_on_triangle(x, a, m->vertices[t[1]], m->vertices[t[2]]).point - x));
      }
      const Found f = query(grid, x, r);
      if (inside || dist >= r) {
        bad += f.n != 0;
        continue;
      }
      ++touching;
      if (f.n != 1 || std::abs(f.c[0].delta - (r - dist)) > 1e-12)
        ++bad;
      else
        non_face += f.c[0].feature != MeshFeature::face;
    }
    CHECK(bad == 0);
    CHECK(touching > 3000);
    CHECK(non_face > 300);
  }
}

TEST_CASE("Grid equals brute force for a moving mesh, whatever the cell size",
          "[unit][mesh][grid]") {
  TriangleMesh m = make_box({-0.1, -0.1, 0.0}, {0.1, 0.15, 0.05}, false, 4);
  m.append(make_cylinder_shell({0.4, 0.0, 0.0}, {0, 0, 1}, 0.08, 0.0, 0.2, 24, 5, true));
  TriangleMesh ridge = two_planes(0.4, true);
  for (Vec3& p : ridge.vertices)
    p += Vec3{0.0, -0.8, 0.2}; // apart from the box
  m.append(ridge);
  m.finalize();
  const double r = 0.02;
  Motion motion;
  motion.velocity = {3.0, -2.0, 1.0};
  motion.angular_velocity = 7.0;
  motion.axis = normalized(Vec3{1, 2, 3});
  motion.origin = {0.1, 0.2, 0.3};
  motion.start = 0.1;
  motion.end = 200.0;

  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (const double cell : {1e-9, 1e-4, 0.005, 0.02, 0.1, 0.5, 100.0}) {
    const MeshGrid grid(m, cell);
    INFO("cell " << cell << " -> " << grid.cell_size() << ", dims " << grid.dims()[0] << " x "
                 << grid.dims()[1] << " x " << grid.dims()[2]);
    CHECK(grid.entries() <= 64 * m.faces.size() + 4096);
    int mismatch = 0, touching = 0;
    for (const double t : {0.0, 0.37, 5.0, 123.4, 500.0}) {
      const RigidPose pose = RigidPose::at(motion, t);
      for (int i = 0; i < 600; ++i) {
        // A point near a random face of the moved mesh, in world coordinates.
        const auto& tri = m.faces[static_cast<std::size_t>(uni(rng) * m.faces.size())];
        double a = uni(rng), b = uni(rng);
        if (a + b > 1) a = 1 - a, b = 1 - b;
        const Vec3 on =
            m.vertices[tri[0]] * (1 - a - b) + m.vertices[tri[1]] * a + m.vertices[tri[2]] * b;
        const Vec3 off{uni(rng) - 0.5, uni(rng) - 0.5, uni(rng) - 0.5};
        const Vec3 xw = pose.to_world(on) + off * (3.0 * r);
        const Vec3 xb = pose.to_body(xw);
        const Found g = query(grid, xb, r), bf = brute(m, xb, r);
        touching += g.n > 0;
        bool same = g.n == bf.n;
        for (std::size_t k = 0; same && k < g.n; ++k)
          same = g.c[k].feature_id == bf.c[k].feature_id && g.c[k].delta == bf.c[k].delta &&
                 g.c[k].n.x == bf.c[k].n.x && g.c[k].n.y == bf.c[k].n.y &&
                 g.c[k].n.z == bf.c[k].n.z;
        mismatch += !same;
      }
    }
    CHECK(mismatch == 0);
    CHECK(touching > 600);
  }

  // The body-frame result is the world-frame geometry: compare with the mesh moved to world.
  const RigidPose pose = RigidPose::at(motion, 123.4);
  TriangleMesh world = m;
  for (Vec3& p : world.vertices)
    p = pose.to_world(p);
  world.finalize();
  const MeshGrid body_grid(m, 0.03);
  int differ = 0, compared = 0;
  for (int i = 0; i < 3000; ++i) {
    const auto& tri = m.faces[static_cast<std::size_t>(uni(rng) * m.faces.size())];
    const Vec3 on = (m.vertices[tri[0]] + m.vertices[tri[1]] + m.vertices[tri[2]]) * (1.0 / 3.0);
    const Vec3 xw =
        pose.to_world(on) + Vec3{uni(rng) - 0.5, uni(rng) - 0.5, uni(rng) - 0.5} * (3 * r);
    const Found gb = query(body_grid, pose.to_body(xw), r), gw = brute(world, xw, r);
    bool marginal = false;
    for (std::size_t k = 0; k < gb.n; ++k)
      marginal |= gb.c[k].delta < 1e-9;
    for (std::size_t k = 0; k < gw.n; ++k)
      marginal |= gw.c[k].delta < 1e-9;
    if (marginal) continue;
    ++compared;
    bool same = gb.n == gw.n;
    for (std::size_t k = 0; same && k < gb.n; ++k) {
      const MeshContact w = pose.to_world(gb.c[k]);
      same = w.feature_id == gw.c[k].feature_id && std::abs(w.delta - gw.c[k].delta) < 1e-12 &&
             near(w.n, gw.c[k].n, 1e-10) && near(w.point, gw.c[k].point, 1e-12);
    }
    differ += !same;
  }
  CHECK(compared > 2500);
  CHECK(differ == 0);
}

TEST_CASE("RigidPose follows Wall::place: translation, rotation and helix", "[unit][mesh]") {
  Wall w;
  w.geometry = {WallType::disc, {0.01, 0.02, 0.1}, {0, 0, 1}, 0.02, -1e300, 1e300};
  w.motion.velocity = {0.0, 0.01, -0.01};
  w.motion.angular_velocity = 4.0;
  w.motion.axis = {0, 0, 1};
  w.motion.origin = {0, 0, 0.1};
  w.motion.start = 0.2;
  w.motion.end = 1.5;
  for (const double t : {0.0, 0.2, 0.5, 1.2, 1.5, 3.0}) {
    w.place(t);
    const RigidPose pose = RigidPose::at(w.motion, t);
    const Vec3 p = pose.to_world(w.geometry.point);
    CHECK((p.x == w.current.point.x && p.y == w.current.point.y && p.z == w.current.point.z));
    CHECK(near(pose.dir_to_world(w.geometry.normal), w.current.normal, 1e-15));
    CHECK(near(pose.origin(), w.current_origin, 0.0));
    const Vec3 q{0.03, -0.01, 0.2};
    CHECK(near(pose.surface_velocity(q), w.surface_velocity(q), 1e-15));
    CHECK(near(pose.angular_velocity(), w.angular_velocity(), 0.0));
    CHECK(near(pose.to_body(pose.to_world(q)), q, 1e-15));
    CHECK(near(pose.to_world(pose.to_body(q)), q, 1e-15));
  }
  // A non-unit axis is normalized; a contact maps to world coordinates.
  Motion m;
  m.angular_velocity = std::numbers::pi / 2;
  m.axis = {0, 0, 2};
  const RigidPose quarter = RigidPose::at(m, 1.0);
  CHECK(near(quarter.to_world({1, 0, 0}), {0, 1, 0}, 1e-15));
  MeshContact c;
  c.delta = 0.1;
  c.n = {1, 0, 0};
  c.point = {2, 0, 0};
  const MeshContact cw = quarter.to_world(c);
  CHECK(cw.delta == 0.1);
  CHECK(near(cw.n, {0, 1, 0}, 1e-15));
  CHECK(near(cw.point, {0, 2, 0}, 1e-15));
  Motion bad;
  bad.angular_velocity = 1.0;
  bad.axis = {0, 0, 0};
  CHECK_THROWS_AS(RigidPose::at(bad, 1.0), demcal::InvariantError);
}

TEST_CASE("Mesh topology: welding, feature ids, touching features, truncated output",
          "[unit][mesh]") {
  // Two triangles given with repeated corners (as in STL) weld into a 4-vertex quad.
  TriangleMesh q;
  q.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 0, 0}, {1, 1, 0}, {0, 1, 1e-9}};
  q.faces = {{0, 1, 2}, {3, 4, 5}};
  q.finalize(1e-6);
  CHECK(q.vertices.size() == 4);
  CHECK(q.cleanup.welded_vertices == 2);
  CHECK(q.edges.size() == 5);
  CHECK(q.cleanup.boundary_edges == 4);
  // The shared diagonal: edge between vertices 0 and 2, both faces, oriented.
  std::size_t diag = q.edges.size();
  for (std::size_t e = 0; e < q.edges.size(); ++e)
    if (q.edges[e][0] == 0 && q.edges[e][1] == 2) diag = e;
  REQUIRE(diag < q.edges.size());
  CHECK(q.edge_face_start[diag + 1] - q.edge_face_start[diag] == 2);
  CHECK(q.edge_oriented[diag] == 1);
  CHECK(q.vertex_oriented[0] == 0); // on the boundary
  CHECK(q.features_touch(q.face_feature(0), q.face_feature(1)));
  CHECK(q.features_touch(q.edge_feature(static_cast<std::uint32_t>(diag)), q.vertex_feature(2)));
  CHECK(!q.features_touch(q.vertex_feature(1), q.vertex_feature(3)));
  CHECK(q.vertex_feature(0) == q.faces.size() + q.edges.size());
  // finalize is idempotent.
  TriangleMesh again = q;
  again.finalize(1e-6);
  CHECK(again.vertices.size() == q.vertices.size());
  CHECK(again.faces == q.faces);

  // Duplicate faces are dropped; an out-of-range index is a programming error.
  TriangleMesh dup = q;
  dup.faces.push_back({q.faces[0][1], q.faces[0][2], q.faces[0][0]});
  dup.finalize();
  CHECK(dup.cleanup.duplicate_faces == 1);
  TriangleMesh broken;
  broken.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  broken.faces = {{0, 1, 3}};
  CHECK_THROWS_AS(broken.finalize(), demcal::InvariantError);
  CHECK_THROWS_AS(TriangleMesh{}.finalize(), InputError);

  // More contacts than room: the count is returned, the first max_out (by feature id) written.
  const MeshGrid box(make_box({0, 0, 0}, {0.1, 0.1, 0.1}, true, 1));
  std::array<MeshContact, 3> two{};
  const std::size_t n = box.contacts({0.01, 0.01, 0.01}, 0.02, two.data(), 2);
  CHECK(n == 3);
  CHECK(two[0].feature_id < two[1].feature_id);
  CHECK(box.contacts({0.01, 0.01, std::nan("")}, 0.02, two.data(), 2) == 0);
  CHECK_THROWS_AS(MeshGrid(make_box({0, 0, 0}, {1, 1, 1}, false), 0.0, MeshContactOptions{-1.0}),
                  InputError);
}
