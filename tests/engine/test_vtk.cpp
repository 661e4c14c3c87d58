// VTK snapshots: every file is parsed back by a small XML reader of its own (no VTK needed) and
// compared with the simulation it came from: points, cells, arrays and their components, the
// .pvd collections and their timesteps.
#include <catch2/catch.hpp>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>

#include "demcal/engine/mesh.hpp"
#include "demcal/engine/vtk.hpp"
#include "demcal/util/error.hpp"

using namespace demcal;
using namespace demcal::engine;

namespace {

// ---------------------------------------------------------------------------------------------
// A minimal, strict XML reader: elements, attributes (entities decoded; a raw '<' or an unknown
// entity is an error), text, balanced tags, and VTK's raw <AppendedData> block after its '_'.
// ---------------------------------------------------------------------------------------------

struct Xml {
  std::string name;
  std::map<std::string, std::string> attr;
  std::string text;
  std::vector<Xml> kids;

  std::vector<const Xml*> all(const std::string& n) const {
    std::vector<const Xml*> out;
    for (const Xml& k : kids)
      if (k.name == n) out.push_back(&k);
    return out;
  }
  const Xml* find(const std::string& n) const {
    const auto v = all(n);
    if (v.size() > 1) throw std::runtime_error("more than one <" + n + "> in <" + name + ">");
    return v.empty() ? nullptr : v.front();
  }
  const Xml& child(const std::string& n) const {
    const Xml* k = find(n);
    if (!k) throw std::runtime_error("<" + name + "> has no <" + n + ">");
    return *k;
  }
  const std::string& at(const std::string& key) const {
    const auto it = attr.find(key);
    if (it == attr.end()) throw std::runtime_error("<" + name + "> has no attribute " + key);
    return it->second;
  }
};

class XmlReader {
public:
  explicit XmlReader(const std::string& s) : s_(s) {}

  Xml document() {
    skip_ws();
    if (s_.compare(pos_, 5, "<?xml") == 0) {
      const std::size_t e = s_.find("?>", pos_);
      if (e == std::string::npos) fail("unterminated XML declaration");
      pos_ = e + 2;
    }
    skip_ws();
    Xml root = element();
    skip_ws();
    if (pos_ != s_.size()) fail("content after the root element");
    return root;
  }
  const std::string& appended() const { return appended_; }

private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("XML: " + what + " at byte " + std::to_string(pos_));
  }
  bool more() const { return pos_ < s_.size(); }
  void skip_ws() {
    while (more() && std::isspace(static_cast<unsigned char>(s_[pos_])))
      ++pos_;
  }
  void expect(char c) {
    if (!more() || s_[pos_] != c) fail(std::string("expected '") + c + "'");
    ++pos_;
  }
  std::string name() {
    const std::size_t b = pos_;
    while (more() && (std::isalnum(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '_' ||
                      s_[pos_] == ':' || s_[pos_] == '-' || s_[pos_] == '.'))
      ++pos_;
    if (pos_ == b) fail("expected a name");
    return s_.substr(b, pos_ - b);
  }
  std::string decode(const std::string& raw) const {
    std::string out;
    for (std::size_t i = 0; i < raw.size(); ++i) {
      if (raw[i] == '<') fail("raw '<' in text or attribute");
      if (raw[i] != '&') {
        out += raw[i];
        continue;
      }
      const std::size_t e = raw.find(';', i);
      if (e == std::string::npos) fail("unterminated entity");
      const std::string ent = raw.substr(i + 1, e - i - 1);
      static const std::map<std::string, char> known = {
          {"amp", '&'}, {"lt", '<'}, {"gt", '>'}, {"quot", '"'}, {"apos", '\''}};
      const auto it = known.find(ent);
      if (it == known.end()) fail("unknown entity &" + ent + ";");
      out += it->second;
      i = e;
    }
    return out;
  }
  Xml element() {
    Xml x;
    expect('<');
    x.name = name();
    for (;;) {
      skip_ws();
      if (s_.compare(pos_, 2, "/>") == 0) {
        pos_ += 2;
        return x;
      }
      if (more() && s_[pos_] == '>') {
        ++pos_;
        break;
      }
      const std::string key = name();
      skip_ws();
      expect('=');
      skip_ws();
      expect('"');
      const std::size_t e = s_.find('"', pos_);
      if (e == std::string::npos) fail("unterminated attribute");
      if (!x.attr.emplace(key, decode(s_.substr(pos_, e - pos_))).second)
        fail("duplicate attribute " + key);
      pos_ = e + 1;
    }
    if (x.name == "AppendedData") {
      skip_ws();
      expect('_');
      const std::size_t e = s_.rfind("</AppendedData>");
      if (e == std::string::npos || e < pos_) fail("unterminated AppendedData");
      appended_ = s_.substr(pos_, e - pos_);
      pos_ = e;
    } else {
      std::string raw;
      while (more() && s_.compare(pos_, 2, "</") != 0) {
        if (s_[pos_] == '<') {
          x.kids.push_back(element());
        } else {
          raw += s_[pos_++];
        }
      }
      x.text = decode(raw);
    }
    if (s_.compare(pos_, 2, "</") != 0) fail("<" + x.name + "> is not closed");
    pos_ += 2;
    if (name() != x.name) fail("</...> does not match <" + x.name + ">");
    skip_ws();
    expect('>');
    return x;
  }

  const std::string& s_;
  std::size_t pos_ = 0;
  std::string appended_;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// ---------------------------------------------------------------------------------------------
// .vtp and .pvd on top of it
// ---------------------------------------------------------------------------------------------

struct Arr {
  std::string type, format;
  int components = 1;
  std::vector<double> v;
};

template <class T> std::vector<double> decode_raw(const std::string& block) {
  if (block.size() % sizeof(T) != 0) throw std::runtime_error("ragged raw block");
  std::vector<double> out(block.size() / sizeof(T));
  for (std::size_t i = 0; i < out.size(); ++i) {
    T t;
    std::memcpy(&t, block.data() + i * sizeof(T), sizeof(T));
    out[i] = static_cast<double>(t);
  }
  return out;
}

Arr read_array(const Xml& a, const std::string& appended) {
  if (a.name != "DataArray") throw std::runtime_error("<" + a.name + "> where a DataArray was due");
  Arr r;
  r.type = a.at("type");
  r.format = a.at("format");
  if (a.attr.count("NumberOfComponents")) r.components = std::stoi(a.at("NumberOfComponents"));
  if (r.format == "ascii") {
    const char* p = a.text.c_str();
    for (;;) {
      while (*p && std::isspace(static_cast<unsigned char>(*p)))
        ++p;
      if (!*p) break;
      char* end = nullptr;
      const double v = std::strtod(p, &end);
      if (end == p || (*end && !std::isspace(static_cast<unsigned char>(*end))))
        throw std::runtime_error("bad number in " + a.at("Name"));
      r.v.push_back(v);
      p = end;
    }
  } else if (r.format == "appended") {
    const std::size_t off = std::stoull(a.at("offset"));
    std::uint64_t bytes = 0;
    if (off + 8 > appended.size()) throw std::runtime_error("offset past the appended data");
    std::memcpy(&bytes, appended.data() + off, 8);
    if (off + 8 + bytes > appended.size()) throw std::runtime_error("block past the data");
    const std::string block = appended.substr(off + 8, bytes);
    if (r.type == "Float64")
      r.v = decode_raw<double>(block);
    else if (r.type == "Int64")
      r.v = decode_raw<std::int64_t>(block);
    else if (r.type == "UInt32")
      r.v = decode_raw<std::uint32_t>(block);
    else if (r.type == "Int32")
      r.v = decode_raw<std::int32_t>(block);
    else if (r.type == "UInt8")
      r.v = decode_raw<std::uint8_t>(block);
    else
      throw std::runtime_error("unexpected type " + r.type);
  } else {
    throw std::runtime_error("unexpected format " + r.format);
  }
  return r;
}

struct Vtp {
  std::size_t points = 0, verts = 0, polys = 0;
  double time = std::numeric_limits<double>::quiet_NaN();
  std::map<std::string, Arr> point_data, cell_data;
  Arr xyz, vconn, voff, pconn, poff;

  Vec3 point(std::size_t i) const { return {xyz.v[3 * i], xyz.v[3 * i + 1], xyz.v[3 * i + 2]}; }
  Vec3 vec(const Arr& a, std::size_t i) const {
    return {a.v[3 * i], a.v[3 * i + 1], a.v[3 * i + 2]};
  }
  const Arr& pd(const std::string& name, const std::string& type, int components) const {
    INFO("point data array " << name);
    REQUIRE(point_data.count(name) == 1);
    const Arr& a = point_data.at(name);
    CHECK(a.type == type);
    REQUIRE(a.components == components);
    return a;
  }
  const Arr& cd(const std::string& name, const std::string& type, int components) const {
    INFO("cell data array " << name);
    REQUIRE(cell_data.count(name) == 1);
    const Arr& a = cell_data.at(name);
    CHECK(a.type == type);
    REQUIRE(a.components == components);
    return a;
  }
};

std::map<std::string, Arr> read_arrays(const Xml* parent, const std::string& appended,
                                       std::size_t tuples) {
  std::map<std::string, Arr> out;
  if (!parent) return out;
  for (const Xml& a : parent->kids) {
    Arr r = read_array(a, appended);
    INFO("array " << a.at("Name"));
    REQUIRE(r.v.size() == tuples * std::size_t(r.components));
    REQUIRE(out.emplace(a.at("Name"), std::move(r)).second);
  }
  return out;
}

void read_cells(const Xml* cells, const std::string& appended, std::size_t count, Arr& conn,
                Arr& off) {
  if (count == 0) return;
  REQUIRE(cells != nullptr);
  REQUIRE(cells->kids.size() == 2);
  for (const Xml& a : cells->kids) {
    Arr r = read_array(a, appended);
    CHECK(r.type == "Int64");
    if (a.at("Name") == "connectivity") {
      conn = std::move(r);
    } else {
      REQUIRE(a.at("Name") == "offsets");
      off = std::move(r);
    }
  }
  REQUIRE(off.v.size() == count);
  REQUIRE(off.v.back() == static_cast<double>(conn.v.size()));
}

Vtp read_vtp(const std::string& path) {
  INFO("file " << path);
  const std::string text = slurp(path);
  XmlReader reader(text);
  Xml root;
  REQUIRE_NOTHROW(root = reader.document());
  REQUIRE(root.name == "VTKFile");
  CHECK(root.at("type") == "PolyData");
  CHECK(root.at("header_type") == "UInt64");
  CHECK(root.at("byte_order") == "LittleEndian"); // the test machines are little-endian
  const Xml& poly = root.child("PolyData");
  const std::string& app = reader.appended();
  Vtp f;
  const Xml& fd = poly.child("FieldData");
  REQUIRE(fd.kids.size() == 1);
  CHECK(fd.kids[0].at("Name") == "TimeValue");
  CHECK(fd.kids[0].at("NumberOfTuples") == "1");
  const Arr t = read_array(fd.kids[0], app);
  REQUIRE(t.v.size() == 1);
  f.time = t.v[0];
  REQUIRE(poly.all("Piece").size() == 1);
  const Xml& piece = poly.child("Piece");
  f.points = std::stoul(piece.at("NumberOfPoints"));
  f.verts = std::stoul(piece.at("NumberOfVerts"));
  f.polys = std::stoul(piece.at("NumberOfPolys"));
  CHECK(piece.at("NumberOfLines") == "0");
  CHECK(piece.at("NumberOfStrips") == "0");
  f.point_data = read_arrays(piece.find("PointData"), app, f.points);
  f.cell_data = read_arrays(piece.find("CellData"), app, f.verts + f.polys);
  const Xml& pts = piece.child("Points");
  REQUIRE(pts.kids.size() == 1);
  f.xyz = read_array(pts.kids[0], app);
  CHECK(f.xyz.type == "Float64");
  REQUIRE(f.xyz.components == 3);
  REQUIRE(f.xyz.v.size() == 3 * f.points);
  read_cells(piece.find("Verts"), app, f.verts, f.vconn, f.voff);
  read_cells(piece.find("Polys"), app, f.polys, f.pconn, f.poff);
  return f;
}

struct PvdEntry {
  double timestep;
  int part;
  std::string name, file;
};

std::vector<PvdEntry> read_pvd(const std::string& path) {
  INFO("file " << path);
  const std::string text = slurp(path);
  XmlReader reader(text);
  Xml root;
  REQUIRE_NOTHROW(root = reader.document());
  REQUIRE(root.name == "VTKFile");
  CHECK(root.at("type") == "Collection");
  std::vector<PvdEntry> out;
  for (const Xml* d : root.child("Collection").all("DataSet"))
    out.push_back(
        {std::stod(d->at("timestep")), std::stoi(d->at("part")), d->at("name"), d->at("file")});
  return out;
}

// ---------------------------------------------------------------------------------------------
// The scene: three free spheres, one pair, a floor, a spinning cylinder and a moving mesh.
// ---------------------------------------------------------------------------------------------

constexpr double kPairRadius = 1e-3, kPairAspect = 1.5, kDensity = 2500.0;
const char* const kMeshName = "side<&\"wall\">";

SimulationSetup scene() {
  SimulationSetup st;
  st.materials = {{"p", 1e7, 0.3, kDensity, false}, {"steel", 2e11 / 2.6, 0.3, 7800.0, false}};
  Interaction pp, ps;
  pp.material_a = pp.material_b = "p";
  ps.material_a = "p";
  ps.material_b = "steel";
  st.interactions = {pp, ps};
  st.particles.add(3, {0.004, 0.0, 0.003}, {0.1, 0.0, -0.05}, {0.0, 2.0, 0.0}, 1e-3, kDensity, 0);
  st.particles.add(5, {-0.003, 0.002, 0.004}, {0.0, -0.2, 0.0}, {1.0, 0.0, 0.0}, 1.2e-3, kDensity,
                   0);
  st.particles.add(8, {0.0, -0.004, 0.006}, {0.0, 0.0, 0.0}, {0.0, 0.0, 7.0}, 0.8e-3, kDensity, 0);
  PairParticle q;
  q.id = 20;
  q.x = {0.001, 0.004, 0.009};
  q.v = {0.0, 0.05, 0.0};
  q.w = {300.0, -200.0, 500.0}; // fast enough to turn the axis visibly
  q.axis = normalized(Vec3{1.0, 1.0, 1.0});
  q.radius = kPairRadius;
  q.aspect_ratio = kPairAspect;
  q.material = 0;
  st.pairs = {q};

  Wall floor;
  floor.name = "floor";
  floor.material = 1;
  floor.geometry.type = WallType::plane;
  Wall drum;
  drum.name = "drum";
  drum.material = 1;
  drum.geometry.type = WallType::cylinder;
  drum.geometry.radius = 0.02;
  drum.geometry.axial_min = -0.005;
  drum.geometry.axial_max = 0.03;
  drum.motion.angular_velocity = 30.0;
  st.walls = {floor, drum};

  MeshWall side;
  side.name = kMeshName;
  side.material = 1;
  side.grid = std::make_shared<const MeshGrid>(
      make_rectangle({-0.012, 0.0, 0.008}, {1, 0, 0}, {0, 1, 0}, 0.02, 0.016, 3, 2));
  side.motion.velocity = {0.5, 0.1, 0.0};
  side.motion.angular_velocity = 40.0;
  side.motion.axis = {0, 0, 1};
  side.motion.origin = {-0.012, 0.0, 0.008};
  st.meshes = {side};

  st.domain = {{-0.05, -0.05, -0.05}, {0.05, 0.05, 0.05}};
  st.time_step.dt = 1e-6;
  return st;
}

bool close(double a, double b) {
  return std::abs(a - b) <= 1e-9 * std::max({std::abs(a), std::abs(b), 1e-6});
}
bool close(const Vec3& a, const Vec3& b) {
  return close(a.x, b.x) && close(a.y, b.y) && close(a.z, b.z);
}

std::filesystem::path scratch(const std::string& name) {
  const auto dir = std::filesystem::path(DEMCAL_BINARY_DIR) / "test_vtk_tmp" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

void no_temporaries(const std::filesystem::path& dir) {
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    INFO(e.path());
    CHECK(e.path().extension() != ".tmp");
  }
}

} // namespace

TEST_CASE("Sphere snapshots hold every sphere, pairs at their true positions", "[unit][vtk]") {
  Simulation sim(scene());
  for (int k = 0; k < 300; ++k)
    sim.step();
  const Particles& p = sim.particles();
  const Bodies& b = sim.bodies();
  REQUIRE(p.size() == 5);
  const auto dir = scratch("spheres");
  const VtkEncoding encoding = GENERATE(VtkEncoding::ascii, VtkEncoding::raw);
  const std::string path = (dir / "s.vtp").string();
  write_vtk_spheres(sim, path, encoding);
  no_temporaries(dir);
  const Vtp f = read_vtp(path);
  CHECK(f.xyz.format == (encoding == VtkEncoding::ascii ? "ascii" : "appended"));
  REQUIRE(f.points == 5);
  CHECK(f.verts == 5);
  CHECK(f.polys == 0);
  CHECK(f.time == sim.time());
  CHECK(f.vconn.v == std::vector<double>{0, 1, 2, 3, 4});
  const Arr& radius = f.pd("radius", "Float64", 1);
  const Arr& id = f.pd("id", "Int64", 1);
  const Arr& body = f.pd("body", "UInt32", 1);
  const Arr& vel = f.pd("velocity", "Float64", 3);
  const Arr& spin = f.pd("angular_velocity", "Float64", 3);
  const Arr& mat = f.pd("material", "Int32", 1);
  const Arr& axis = f.pd("axis", "Float64", 3);

  // Every sphere of the simulation is one point, matched by id and position.
  std::set<std::size_t> used;
  for (std::size_t k = 0; k < p.size(); ++k) {
    INFO("sphere slot " << k << " id " << p.id[k]);
    std::size_t hit = f.points;
    for (std::size_t i = 0; i < f.points; ++i)
      if (id.v[i] == static_cast<double>(p.id[k]) && close(f.point(i), p.x[k])) hit = i;
    REQUIRE(hit < f.points);
    CHECK(used.insert(hit).second);
    CHECK(close(radius.v[hit], p.r[k]));
    CHECK(body.v[hit] == static_cast<double>(p.body[k]));
    CHECK(close(f.vec(vel, hit), p.v[k]));
    CHECK(close(f.vec(spin, hit), p.w[k]));
    CHECK(mat.v[hit] == p.material[k]);
  }

  // The pair: two points with its id, d = 2 r (AR - 1) apart along the axis array, centred on the
  // body, the axis rotated away from its initial direction.
  std::vector<std::size_t> pair;
  for (std::size_t i = 0; i < f.points; ++i) {
    const Vec3 a = f.vec(axis, i);
    if (id.v[i] == 20.0) {
      pair.push_back(i);
    } else {
      CHECK(a.x == 0.0);
      CHECK(a.y == 0.0);
      CHECK(a.z == 0.0);
    }
  }
  REQUIRE(pair.size() == 2);
  const std::size_t bi = 3; // bodies: the three free spheres, then the pair
  REQUIRE(b.id[bi] == 20);
  const Vec3 x0 = f.point(pair[0]), x1 = f.point(pair[1]);
  const Vec3 ax = f.vec(axis, pair[0]);
  CHECK(close(ax, f.vec(axis, pair[1])));
  CHECK(close(ax, rotate(b.q[bi], Vec3{0, 0, 1})));
  CHECK(std::abs(norm(ax) - 1.0) < 1e-12);
  const double d = 2.0 * kPairRadius * (kPairAspect - 1.0);
  CHECK(std::abs(norm(x1 - x0) - d) < 1e-12 * d);
  CHECK(std::abs(std::abs(dot(x1 - x0, ax)) - d) < 1e-9 * d);
  CHECK(close((x0 + x1) * 0.5, b.x[bi]));
  CHECK(norm(ax - normalized(Vec3{1, 1, 1})) > 1e-3);
}

TEST_CASE("Body snapshots hold centres of mass, orientations and masses", "[unit][vtk]") {
  Simulation sim(scene());
  for (int k = 0; k < 200; ++k)
    sim.step();
  const Bodies& b = sim.bodies();
  const auto dir = scratch("bodies");
  const VtkEncoding encoding = GENERATE(VtkEncoding::ascii, VtkEncoding::raw);
  const std::string path = (dir / "b.vtp").string();
  write_vtk_bodies(sim, path, encoding);
  const Vtp f = read_vtp(path);
  REQUIRE(f.points == 4);
  CHECK(f.verts == 4);
  const Arr& id = f.pd("id", "Int64", 1);
  const Arr& spheres = f.pd("spheres", "UInt8", 1);
  const Arr& vel = f.pd("velocity", "Float64", 3);
  const Arr& spin = f.pd("angular_velocity", "Float64", 3);
  const Arr& axis = f.pd("axis", "Float64", 3);
  const Arr& orient = f.pd("orientation", "Float64", 4);
  const Arr& mass = f.pd("mass", "Float64", 1);
  f.pd("material", "Int32", 1);
  const std::map<std::int64_t, double> radius = {{3, 1e-3}, {5, 1.2e-3}, {8, 0.8e-3}};
  for (std::size_t i = 0; i < f.points; ++i) {
    const auto pid = static_cast<std::int64_t>(id.v[i]);
    INFO("body id " << pid);
    std::size_t k = b.size();
    for (std::size_t j = 0; j < b.size(); ++j)
      if (b.id[j] == pid) k = j;
    REQUIRE(k < b.size());
    CHECK(close(f.point(i), b.x[k]));
    CHECK(close(f.vec(vel, i), b.v[k]));
    CHECK(close(f.vec(spin, i), b.w[k]));
    const Quat& q = b.q[k];
    CHECK(close(orient.v[4 * i], q.w));
    CHECK(close(orient.v[4 * i + 1], q.x));
    CHECK(close(orient.v[4 * i + 2], q.y));
    CHECK(close(orient.v[4 * i + 3], q.z));
    if (pid == 20) {
      CHECK(spheres.v[i] == 2);
      const double d = 2.0 * kPairRadius * (kPairAspect - 1.0);
      CHECK(close(mass.v[i], pair_mass_properties(kPairRadius, d, kDensity).mass));
      CHECK(close(f.vec(axis, i), rotate(q, Vec3{0, 0, 1})));
      CHECK(std::abs(q.w) < 0.999); // really turned
    } else {
      CHECK(spheres.v[i] == 1);
      const double r = radius.at(pid);
      CHECK(close(mass.v[i], kDensity * 4.0 / 3.0 * std::numbers::pi * r * r * r));
      CHECK(norm(f.vec(axis, i)) == 0.0);
    }
  }
}

TEST_CASE("A mesh snapshot is its triangles at the current pose", "[unit][vtk]") {
  Simulation sim(scene());
  for (int k = 0; k < 400; ++k)
    sim.step();
  const MeshWall& m = sim.meshes()[0];
  const TriangleMesh& mesh = m.grid->mesh();
  const auto dir = scratch("mesh");
  const VtkEncoding encoding = GENERATE(VtkEncoding::ascii, VtkEncoding::raw);
  const std::string path = (dir / "m.vtp").string();
  write_vtk_mesh(m, path, encoding);
  const Vtp f = read_vtp(path);
  REQUIRE(f.points == mesh.vertices.size());
  REQUIRE(f.polys == mesh.faces.size());
  REQUIRE(f.polys == 12);
  CHECK(f.verts == 0);
  CHECK(f.time == sim.time());
  // Closed-form pose, independent of RigidPose: origin translated, rotated about z through it.
  const double t = sim.time(), theta = 40.0 * t;
  const Vec3 o0{-0.012, 0.0, 0.008}, o = o0 + Vec3{0.5, 0.1, 0.0} * t;
  for (std::size_t j = 0; j < f.points; ++j) {
    INFO("vertex " << j);
    const Vec3 expect = o + rotate(mesh.vertices[j] - o0, Vec3{0, 0, 1}, theta);
    CHECK(norm(f.point(j) - expect) < 1e-15);
    CHECK(close(f.point(j), m.pose.to_world(mesh.vertices[j])));
  }
  const Arr& normal = f.cd("normal", "Float64", 3);
  for (std::size_t c = 0; c < f.polys; ++c) {
    INFO("face " << c);
    for (int v = 0; v < 3; ++v)
      CHECK(f.pconn.v[3 * c + v] == mesh.faces[c][v]);
    CHECK(f.poff.v[c] == 3.0 * (c + 1));
    CHECK(close(f.vec(normal, c), rotate(mesh.normals[c], Vec3{0, 0, 1}, theta)));
    CHECK(close(f.vec(normal, c), m.pose.dir_to_world(mesh.normals[c])));
  }
  CHECK(f.vec(normal, 0).y == Approx(std::sin(theta)).epsilon(1e-9)); // (1, 0, 0) turned
}

TEST_CASE("Analytic walls are written as tessellated patches", "[unit][vtk]") {
  const auto dir = scratch("walls");
  SECTION("plane: a square of side extent around the wall point") {
    Wall w;
    w.name = "tilted";
    w.geometry.type = WallType::plane;
    w.geometry.point = {0.1, -0.2, 0.3};
    w.geometry.normal = normalized(Vec3{0.2, -0.5, 1.0});
    w.place(0.0);
    write_vtk_wall(w, (dir / "plane.vtp").string(), 0.4);
    const Vtp f = read_vtp((dir / "plane.vtp").string());
    REQUIRE(f.points == 4);
    REQUIRE(f.polys == 2);
    const Vec3 n = w.current.normal;
    for (std::size_t i = 0; i < 4; ++i) {
      CHECK(std::abs(dot(f.point(i) - w.current.point, n)) < 1e-15);
      CHECK(norm(f.point(i) - w.current.point) == Approx(0.2 * std::sqrt(2.0)).epsilon(1e-12));
      CHECK(norm(f.point((i + 1) % 4) - f.point(i)) == Approx(0.4).epsilon(1e-12));
    }
    const Arr& normal = f.cd("normal", "Float64", 3);
    for (std::size_t c = 0; c < 2; ++c)
      CHECK(norm(f.vec(normal, c) - n) < 1e-12);
  }
  SECTION("a spinning plane's patch turns with it") {
    Wall w;
    w.geometry.type = WallType::plane;
    w.geometry.point = {0.0, 0.0, 0.1};
    w.motion.angular_velocity = 2.0;
    w.motion.origin = {0.0, 0.0, 0.1};
    w.place(0.0);
    const VtkPolyData a = vtk_wall(w, 1.0);
    w.place(0.3);
    const VtkPolyData b = vtk_wall(w, 1.0);
    const Vec3 ea = a.points[1] - a.points[0], eb = b.points[1] - b.points[0];
    CHECK(std::atan2(cross(ea, eb).z, dot(ea, eb)) == Approx(0.6).epsilon(1e-12));
  }
  SECTION("disc: a fan at the true radius") {
    Wall w;
    w.geometry.type = WallType::disc;
    w.geometry.point = {0.0, 0.01, 0.02};
    w.geometry.normal = normalized(Vec3{0.0, 1.0, 1.0});
    w.geometry.radius = 0.01;
    w.place(0.0);
    write_vtk_wall(w, (dir / "disc.vtp").string(), 5.0, VtkEncoding::raw);
    const Vtp f = read_vtp((dir / "disc.vtp").string());
    REQUIRE(f.points == 1 + std::size_t(kVtkWallSegments));
    REQUIRE(f.polys == std::size_t(kVtkWallSegments));
    CHECK(close(f.point(0), w.current.point));
    for (std::size_t i = 1; i < f.points; ++i) {
      CHECK(norm(f.point(i) - w.current.point) == Approx(0.01).epsilon(1e-12));
      CHECK(std::abs(dot(f.point(i) - w.current.point, w.current.normal)) < 1e-15);
    }
    const Arr& normal = f.cd("normal", "Float64", 3);
    for (std::size_t c = 0; c < f.polys; ++c) {
      CHECK(f.pconn.v[3 * c] == 0.0);
      CHECK(norm(f.vec(normal, c) - w.current.normal) < 1e-12);
    }
  }
  SECTION("cylinder: the shell clipped to +-extent, normals inwards") {
    Wall w;
    w.geometry.type = WallType::cylinder;
    w.geometry.point = {0.01, 0.0, 0.0};
    w.geometry.normal = {0.0, 0.0, 1.0};
    w.geometry.radius = 0.05;
    w.geometry.axial_min = -0.02;
    w.place(0.0); // axial_max unbounded: clipped to +extent
    write_vtk_wall(w, (dir / "cyl.vtp").string(), 0.1);
    const Vtp f = read_vtp((dir / "cyl.vtp").string());
    REQUIRE(f.points == 2 * std::size_t(kVtkWallSegments));
    REQUIRE(f.polys == 2 * std::size_t(kVtkWallSegments));
    std::set<double> heights;
    for (std::size_t i = 0; i < f.points; ++i) {
      const Vec3 r = f.point(i) - w.current.point;
      heights.insert(r.z);
      CHECK(std::hypot(r.x, r.y) == Approx(0.05).epsilon(1e-12));
    }
    CHECK(heights == std::set<double>{-0.02, 0.1});
    const Arr& normal = f.cd("normal", "Float64", 3);
    for (std::size_t c = 0; c < f.polys; ++c) {
      Vec3 centroid{};
      for (int v = 0; v < 3; ++v)
        centroid += f.point(static_cast<std::size_t>(f.pconn.v[3 * c + v])) * (1.0 / 3.0);
      const Vec3 radial = normalized(Vec3{centroid.x - 0.01, centroid.y, 0.0});
      CHECK(std::abs(norm(f.vec(normal, c)) - 1.0) < 1e-12);
      CHECK(dot(f.vec(normal, c), radial) < -0.99); // towards the axis
    }
    w.geometry.axial_min = 0.5; // entirely beyond the extent: an empty, valid file
    w.place(0.0);
    write_vtk_wall(w, (dir / "empty.vtp").string(), 0.1);
    const Vtp e = read_vtp((dir / "empty.vtp").string());
    CHECK(e.points == 0);
    CHECK(e.polys == 0);
  }
  SECTION("the extent must be positive") {
    Wall w;
    w.place(0.0);
    CHECK_THROWS_AS(vtk_wall(w, 0.0), InputError);
    CHECK_THROWS_AS(vtk_wall(w, std::numeric_limits<double>::quiet_NaN()), InputError);
  }
}

TEST_CASE("A series lists every snapshot with its time in the collections", "[unit][vtk]") {
  Simulation sim(scene());
  const auto dir = scratch("series") / "nested";
  std::vector<double> times;
  std::vector<std::string> names;
  {
    VtkSeries series(dir.string(), "run");
    REQUIRE(series.write(sim));
    times.push_back(sim.time());
    CHECK_FALSE(series.write(sim)); // nothing new
    for (int s = 0; s < 3; ++s) {
      for (int k = 0; k < 40; ++k)
        sim.step();
      REQUIRE(series.write(sim));
      times.push_back(sim.time());
    }
    CHECK(series.snapshots() == 4);
    names = series.wall_names();
    series.finish();
    CHECK_THROWS_AS(series.write(sim), InvariantError);
  }
  REQUIRE(names == std::vector<std::string>{"floor", "drum", "side___wall__"});
  const std::vector<std::string> kinds = {"spheres", "bodies", "floor", "drum", "side___wall__"};
  const std::vector<PvdEntry> all = read_pvd((dir / "run.pvd").string());
  REQUIRE(all.size() == 4 * kinds.size());
  for (std::size_t part = 0; part < kinds.size(); ++part) {
    INFO("part " << part << " (" << kinds[part] << ")");
    std::vector<const PvdEntry*> mine;
    for (const PvdEntry& e : all)
      if (e.part == static_cast<int>(part)) mine.push_back(&e);
    REQUIRE(mine.size() == 4);
    const std::vector<PvdEntry> own = read_pvd((dir / ("run_" + kinds[part] + ".pvd")).string());
    REQUIRE(own.size() == 4);
    for (std::size_t k = 0; k < 4; ++k) {
      CHECK(mine[k]->name == kinds[part]);
      CHECK(mine[k]->timestep == times[k]);
      if (k > 0) CHECK(mine[k]->timestep > mine[k - 1]->timestep);
      CHECK(own[k].file == mine[k]->file);
      CHECK(own[k].timestep == mine[k]->timestep);
      CHECK(own[k].part == 0);
      const bool is_static = kinds[part] == "floor";
      const std::string expect = "run_" + kinds[part] + "_00000" +
                                 std::to_string(is_static ? 0 : static_cast<int>(k)) + ".vtp";
      CHECK(mine[k]->file == expect);
      REQUIRE(std::filesystem::exists(dir / mine[k]->file));
      const Vtp f = read_vtp((dir / mine[k]->file).string());
      if (!is_static) CHECK(f.time == times[k]);
      CHECK(f.points > 0);
    }
  }
  // The last sphere snapshot is the simulation's final state.
  const Vtp last = read_vtp((dir / "run_spheres_000003.vtp").string());
  REQUIRE(last.points == sim.particles().size());
  const Arr& id = last.pd("id", "Int64", 1);
  for (std::size_t k = 0; k < sim.particles().size(); ++k) {
    bool found = false;
    for (std::size_t i = 0; i < last.points; ++i)
      found = found || (id.v[i] == static_cast<double>(sim.particles().id[k]) &&
                        close(last.point(i), sim.particles().x[k]));
    CHECK(found);
  }
  // The spinning drum's shell turned between snapshots; the moving mesh moved.
  const Vtp d0 = read_vtp((dir / "run_drum_000000.vtp").string());
  const Vtp d3 = read_vtp((dir / "run_drum_000003.vtp").string());
  const Vec3 r0{d0.point(0).x, d0.point(0).y, 0.0}, r3{d3.point(0).x, d3.point(0).y, 0.0};
  CHECK(std::atan2(cross(r0, r3).z, dot(r0, r3)) == Approx(30.0 * times[3]).epsilon(1e-9));
  const Vtp m3 = read_vtp((dir / "run_side___wall___000003.vtp").string());
  CHECK(
      close(m3.point(0), sim.meshes()[0].pose.to_world(sim.meshes()[0].grid->mesh().vertices[0])));
  no_temporaries(dir);
}

TEST_CASE("Names are escaped, non-finite numbers go raw, errors name the path", "[unit][vtk]") {
  const auto dir = scratch("edge");
  VtkPolyData d;
  d.time = 0.25;
  d.points = {{0.0, 0.0, 0.0}, {1.0, std::numeric_limits<double>::quiet_NaN(), 2.0}};
  d.vertices = true;
  VtkArray a;
  a.name = "we<ird> & \"odd\" 'name'";
  a.real = {1.0, std::numeric_limits<double>::infinity()};
  d.point_data.push_back(a);
  VtkArray small;
  small.name = "small";
  small.type = VtkArray::Type::uint8;
  small.integer = {0, 255};
  d.point_data.push_back(small);

  SECTION("a non-finite value switches an ASCII file to raw, and reads back") {
    write_vtk_polydata(d, (dir / "nan.vtp").string(), VtkEncoding::ascii);
    const Vtp f = read_vtp((dir / "nan.vtp").string());
    CHECK(f.xyz.format == "appended");
    CHECK(std::isnan(f.point(1).y));
    REQUIRE(f.point_data.count(a.name) == 1);
    CHECK(std::isinf(f.point_data.at(a.name).v[1]));
    CHECK(f.point_data.at("small").v == std::vector<double>{0, 255});
    CHECK(f.time == 0.25);
  }
  SECTION("finite data stay ASCII, in shortest round-trip form") {
    d.points[1].y = 0.1;
    d.point_data[0].real[1] = 1.0 / 3.0;
    write_vtk_polydata(d, (dir / "ok.vtp").string(), VtkEncoding::ascii);
    const Vtp f = read_vtp((dir / "ok.vtp").string());
    CHECK(f.xyz.format == "ascii");
    CHECK(f.point(1).y == 0.1);
    CHECK(f.point_data.at(a.name).v[1] == 1.0 / 3.0); // bit for bit
    CHECK(slurp((dir / "ok.vtp").string()).find("0.1 2") != std::string::npos);
  }
  SECTION("a prefix with markup is escaped in the collection") {
    Simulation sim(scene());
    {
      VtkSeries s(dir.string(), "r&d<1>", {VtkEncoding::raw, 0.5, false, false});
      s.write(sim);
      CHECK(s.wall_extent() == 0.5);
    }
    const std::vector<PvdEntry> e = read_pvd((dir / "r&d<1>.pvd").string());
    REQUIRE(e.size() == 4); // spheres, floor, drum, mesh
    CHECK(e[0].file == "r&d<1>_spheres_000000.vtp");
    CHECK(e[3].name == "side___wall__");
    CHECK(std::filesystem::exists(dir / e[3].file));
  }
  SECTION("invalid arrays are programming errors") {
    d.point_data[1].integer[1] = 256;
    CHECK_THROWS_AS(write_vtk_polydata(d, (dir / "x.vtp").string()), InvariantError);
    d.point_data[1].integer = {1};
    CHECK_THROWS_AS(write_vtk_polydata(d, (dir / "x.vtp").string()), InvariantError);
  }
  SECTION("unwritable paths are input errors naming the path") {
    const std::string bad = (dir / "no_such_dir" / "x.vtp").string();
    CHECK_THROWS_AS(write_vtk_polydata(d, bad), InputError);
    CHECK_THROWS_WITH(write_vtk_polydata(d, bad), Catch::Contains(bad));
    std::ofstream((dir / "plain_file").string()) << "x";
    const std::string under_file = (dir / "plain_file" / "sub").string();
    CHECK_THROWS_AS(VtkSeries(under_file, "run"), InputError);
    CHECK_THROWS_WITH(VtkSeries(under_file, "run"), Catch::Contains(under_file));
    CHECK_THROWS_AS(VtkSeries(dir.string(), "a/b"), InputError);
    CHECK_THROWS_AS(VtkSeries(dir.string(), ""), InputError);
  }
  no_temporaries(dir);
}
