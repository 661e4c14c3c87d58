#include "demcal/engine/vtk.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <numbers>
#include <utility>

#include "demcal/util/error.hpp"

namespace demcal::engine {

namespace {

// ---------------------------------------------------------------------------------------------
// Files: written to PATH.tmp, then closed and renamed onto PATH.
// ---------------------------------------------------------------------------------------------

class AtomicFile {
public:
  explicit AtomicFile(std::string path) : path_(std::move(path)), tmp_(path_ + ".tmp") {
    f_ = std::fopen(tmp_.c_str(), "wb");
    if (!f_) fail("cannot open for writing");
  }
  ~AtomicFile() {
    if (f_) {
      std::fclose(f_);
      std::remove(tmp_.c_str());
    }
  }
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(const char* data, std::size_t n) {
    if (n > 0 && std::fwrite(data, 1, n, f_) != n) fail("write failed");
  }
  void write(const std::string& s) { write(s.data(), s.size()); }
  /// Appends to `buf` until it is large, then writes it out.
  void spill(std::string& buf, bool force = false) {
    if (force || buf.size() >= (1u << 20)) {
      write(buf);
      buf.clear();
    }
  }
  void commit() {
    std::FILE* f = f_;
    f_ = nullptr;
    const bool bad = std::ferror(f) != 0;
    if (std::fclose(f) != 0 || bad) {
      const int err = errno;
      std::remove(tmp_.c_str());
      errno = err;
      fail("write failed");
    }
    if (std::rename(tmp_.c_str(), path_.c_str()) != 0) {
      const int err = errno;
      std::remove(tmp_.c_str());
      errno = err;
      fail("cannot replace the file");
    }
  }

private:
  [[noreturn]] void fail(const char* what) const {
    const int err = errno;
    throw InputError(path_ + ": " + what +
                     (err ? std::string(" (") + std::strerror(err) + ")" : ""));
  }
  std::string path_, tmp_;
  std::FILE* f_ = nullptr;
};

void write_text_file(const std::string& path, const std::string& text) {
  AtomicFile f(path);
  f.write(text);
  f.commit();
}

// ---------------------------------------------------------------------------------------------
// Formatting
// ---------------------------------------------------------------------------------------------

/// Text safe inside an XML attribute value (double quotes): markup characters as entities,
/// control characters (not allowed in XML 1.0 even as references) as '_'.
std::string xml_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
    case '&':
      out += "&amp;";
      break;
    case '<':
      out += "&lt;";
      break;
    case '>':
      out += "&gt;";
      break;
    case '"':
      out += "&quot;";
      break;
    case '\'':
      out += "&apos;";
      break;
    default:
      if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' && c != '\r')
        out += '_';
      else
        out += c;
    }
  }
  return out;
}

/// Shortest round-trip decimal form. Subnormals are written as (signed) zero: some standard
/// libraries' stream extraction, which VTK's ASCII reader uses, fail on them.
void append_number(std::string& s, double v) {
  if (std::fpclassify(v) == FP_SUBNORMAL) v = std::copysign(0.0, v);
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  s.append(buf, r.ptr);
}

void append_number(std::string& s, std::int64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  s.append(buf, r.ptr);
}

std::string number(double v) {
  std::string s;
  append_number(s, v);
  return s;
}

const char* type_name(VtkArray::Type t) {
  switch (t) {
  case VtkArray::Type::float64:
    return "Float64";
  case VtkArray::Type::int64:
    return "Int64";
  case VtkArray::Type::uint32:
    return "UInt32";
  case VtkArray::Type::int32:
    return "Int32";
  case VtkArray::Type::uint8:
    return "UInt8";
  }
  return "Float64";
}

std::size_t type_size(VtkArray::Type t) {
  switch (t) {
  case VtkArray::Type::float64:
  case VtkArray::Type::int64:
    return 8;
  case VtkArray::Type::uint32:
  case VtkArray::Type::int32:
    return 4;
  case VtkArray::Type::uint8:
    return 1;
  }
  return 8;
}

void check_range(const VtkArray& a) {
  std::int64_t lo = std::numeric_limits<std::int64_t>::min(),
               hi = std::numeric_limits<std::int64_t>::max();
  if (a.type == VtkArray::Type::uint32) {
    lo = 0;
    hi = std::numeric_limits<std::uint32_t>::max();
  } else if (a.type == VtkArray::Type::int32) {
    lo = std::numeric_limits<std::int32_t>::min();
    hi = std::numeric_limits<std::int32_t>::max();
  } else if (a.type == VtkArray::Type::uint8) {
    lo = 0;
    hi = 255;
  }
  for (const std::int64_t v : a.integer)
    DEMCAL_ASSERT(v >= lo && v <= hi,
                  "VTK array \"" + a.name + "\": " + std::to_string(v) + " out of range");
}

template <class T> void append_raw(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

/// Appended raw block of one array: UInt64 byte count, then the values in native byte order.
std::string raw_block(const VtkArray& a) {
  const std::size_t n = a.values();
  std::string out;
  out.reserve(8 + n * type_size(a.type));
  append_raw(out, static_cast<std::uint64_t>(n * type_size(a.type)));
  switch (a.type) {
  case VtkArray::Type::float64:
    if (n > 0) out.append(reinterpret_cast<const char*>(a.real.data()), n * sizeof(double));
    break;
  case VtkArray::Type::int64:
    if (n > 0)
      out.append(reinterpret_cast<const char*>(a.integer.data()), n * sizeof(std::int64_t));
    break;
  case VtkArray::Type::uint32:
    for (const std::int64_t v : a.integer)
      append_raw(out, static_cast<std::uint32_t>(v));
    break;
  case VtkArray::Type::int32:
    for (const std::int64_t v : a.integer)
      append_raw(out, static_cast<std::int32_t>(v));
    break;
  case VtkArray::Type::uint8:
    for (const std::int64_t v : a.integer)
      append_raw(out, static_cast<std::uint8_t>(v));
    break;
  }
  return out;
}

/// Writes the polydata's XML with every array ASCII inline or appended raw.
class PolyDataWriter {
public:
  PolyDataWriter(AtomicFile& f, bool raw) : f_(f), raw_(raw) {}

  /// <DataArray .../> with the values inline (ASCII) or a reference to the appended block.
  /// `tuples_attr`: write NumberOfTuples (field data).
  void array(const std::string& indent, const VtkArray& a, bool tuples_attr = false) {
    buf_ += indent + "<DataArray type=\"" + type_name(a.type) + "\" Name=\"" + xml_escape(a.name) +
            "\"";
    if (a.components != 1) buf_ += " NumberOfComponents=\"" + std::to_string(a.components) + "\"";
    if (tuples_attr)
      buf_ += " NumberOfTuples=\"" + std::to_string(a.values() / std::size_t(a.components)) + "\"";
    if (raw_) {
      buf_ += " format=\"appended\" offset=\"" + std::to_string(offset_) + "\"/>\n";
      blocks_.push_back(raw_block(a));
      offset_ += blocks_.back().size();
      return;
    }
    buf_ += " format=\"ascii\">\n";
    const std::size_t n = a.values();
    const std::size_t per_line = a.components > 1 ? std::size_t(a.components) : 9;
    for (std::size_t i = 0; i < n; ++i) {
      if (i % per_line == 0) buf_ += indent + "  ";
      if (a.type == VtkArray::Type::float64)
        append_number(buf_, a.real[i]);
      else
        append_number(buf_, a.integer[i]);
      buf_ += (i + 1) % per_line == 0 || i + 1 == n ? '\n' : ' ';
      f_.spill(buf_);
    }
    buf_ += indent + "</DataArray>\n";
  }
  void text(const std::string& s) { buf_ += s; }
  void finish() {
    if (raw_) {
      buf_ += "  <AppendedData encoding=\"raw\">\n   _";
      f_.spill(buf_, true);
      for (const std::string& b : blocks_)
        f_.write(b);
      buf_ += "\n  </AppendedData>\n";
    }
    buf_ += "</VTKFile>\n";
    f_.spill(buf_, true);
  }

private:
  AtomicFile& f_;
  bool raw_;
  std::string buf_;
  std::vector<std::string> blocks_;
  std::size_t offset_ = 0;
};

bool all_finite(const VtkPolyData& d) {
  for (const Vec3& p : d.points)
    if (!is_finite(p)) return false;
  for (const auto* set : {&d.point_data, &d.cell_data})
    for (const VtkArray& a : *set)
      for (const double v : a.real)
        if (!std::isfinite(v)) return false;
  return std::isfinite(d.time);
}

VtkArray real_array(std::string name, int components, std::size_t tuples) {
  VtkArray a;
  a.name = std::move(name);
  a.components = components;
  a.real.reserve(tuples * std::size_t(components));
  return a;
}

VtkArray int_array(std::string name, VtkArray::Type type, std::size_t tuples) {
  VtkArray a;
  a.name = std::move(name);
  a.type = type;
  a.integer.reserve(tuples);
  return a;
}

void push(VtkArray& a, const Vec3& v) {
  a.real.insert(a.real.end(), {v.x, v.y, v.z});
}

/// A unit vector orthogonal to the unit vector n (fixed choice: from the axis least along n).
Vec3 perpendicular(const Vec3& n) {
  const double ax = std::abs(n.x), ay = std::abs(n.y), az = std::abs(n.z);
  const Vec3 e = ax <= ay && ax <= az ? Vec3{1, 0, 0} : (ay <= az ? Vec3{0, 1, 0} : Vec3{0, 0, 1});
  return normalized(e - n * dot(n, e));
}

/// Cell data `normal` of a triangulated patch: the unit right-hand normal of every triangle.
void add_triangle_normals(VtkPolyData& d) {
  VtkArray n = real_array("normal", 3, d.triangles.size());
  for (const auto& t : d.triangles) {
    const Vec3 &a = d.points[t[0]], &b = d.points[t[1]], &c = d.points[t[2]];
    push(n, normalized(cross(b - a, c - a)));
  }
  d.cell_data.push_back(std::move(n));
}

std::string sanitize(const std::string& name) {
  std::string s = name;
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) c = '_';
  return s.empty() ? std::string("wall") : s;
}

std::string snapshot_number(std::size_t k) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06zu", k);
  return buf;
}

} // namespace

// ---------------------------------------------------------------------------------------------
// PolyData
// ---------------------------------------------------------------------------------------------

void write_vtk_polydata(const VtkPolyData& d, const std::string& path, VtkEncoding encoding) {
  const std::size_t np = d.points.size(), nv = d.vertices ? np : 0, nt = d.triangles.size();
  for (const auto& t : d.triangles)
    for (const std::uint32_t i : t)
      DEMCAL_ASSERT(i < np, path + ": triangle vertex " + std::to_string(i) + " of " +
                                std::to_string(np) + " points");
  auto check = [&](const VtkArray& a, std::size_t tuples, const char* where) {
    DEMCAL_ASSERT(a.components >= 1, path + ": array \"" + a.name + "\" has no components");
    DEMCAL_ASSERT(a.values() == tuples * std::size_t(a.components),
                  path + ": " + where + " array \"" + a.name + "\" holds " +
                      std::to_string(a.values()) + " values, not " + std::to_string(tuples) +
                      " x " + std::to_string(a.components));
    if (a.type != VtkArray::Type::float64) check_range(a);
  };
  for (const VtkArray& a : d.point_data)
    check(a, np, "point");
  for (const VtkArray& a : d.cell_data)
    check(a, nv + nt, "cell");

  const bool raw = encoding == VtkEncoding::raw || !all_finite(d);
  AtomicFile f(path);
  PolyDataWriter w(f, raw);
  const char* order = std::endian::native == std::endian::little ? "LittleEndian" : "BigEndian";
  w.text(std::string("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" "
                     "byte_order=\"") +
         order + "\" header_type=\"UInt64\">\n  <PolyData>\n    <FieldData>\n");
  VtkArray time;
  time.name = "TimeValue";
  time.real = {d.time};
  w.array("      ", time, true);
  w.text("    </FieldData>\n    <Piece NumberOfPoints=\"" + std::to_string(np) +
         "\" NumberOfVerts=\"" + std::to_string(nv) +
         "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"" + std::to_string(nt) +
         "\">\n");
  const std::string in = "        ";
  if (!d.point_data.empty()) {
    w.text("      <PointData>\n");
    for (const VtkArray& a : d.point_data)
      w.array(in, a);
    w.text("      </PointData>\n");
  }
  if (!d.cell_data.empty()) {
    w.text("      <CellData>\n");
    for (const VtkArray& a : d.cell_data)
      w.array(in, a);
    w.text("      </CellData>\n");
  }
  {
    VtkArray pts = real_array("Points", 3, np);
    for (const Vec3& p : d.points)
      push(pts, p);
    w.text("      <Points>\n");
    w.array(in, pts);
    w.text("      </Points>\n");
  }
  if (nv > 0) {
    VtkArray conn = int_array("connectivity", VtkArray::Type::int64, nv);
    VtkArray off = int_array("offsets", VtkArray::Type::int64, nv);
    for (std::size_t i = 0; i < nv; ++i) {
      conn.integer.push_back(static_cast<std::int64_t>(i));
      off.integer.push_back(static_cast<std::int64_t>(i + 1));
    }
    w.text("      <Verts>\n");
    w.array(in, conn);
    w.array(in, off);
    w.text("      </Verts>\n");
  }
  if (nt > 0) {
    VtkArray conn = int_array("connectivity", VtkArray::Type::int64, 3 * nt);
    VtkArray off = int_array("offsets", VtkArray::Type::int64, nt);
    for (std::size_t i = 0; i < nt; ++i) {
      for (const std::uint32_t v : d.triangles[i])
        conn.integer.push_back(v);
      off.integer.push_back(static_cast<std::int64_t>(3 * (i + 1)));
    }
    w.text("      <Polys>\n");
    w.array(in, conn);
    w.array(in, off);
    w.text("      </Polys>\n");
  }
  w.text("    </Piece>\n  </PolyData>\n");
  w.finish();
  f.commit();
}

// ---------------------------------------------------------------------------------------------
// Particles
// ---------------------------------------------------------------------------------------------

VtkPolyData vtk_spheres(const Simulation& sim) {
  const Particles& p = sim.particles();
  const Bodies& b = sim.bodies();
  const std::size_t n = p.size();
  VtkPolyData d;
  d.time = sim.time();
  d.vertices = true;
  d.points.reserve(n);
  VtkArray radius = real_array("radius", 1, n);
  VtkArray id = int_array("id", VtkArray::Type::int64, n);
  VtkArray body = int_array("body", VtkArray::Type::uint32, n);
  VtkArray vel = real_array("velocity", 3, n);
  VtkArray spin = real_array("angular_velocity", 3, n);
  VtkArray mat = int_array("material", VtkArray::Type::int32, n);
  VtkArray axis = real_array("axis", 3, n);
  for (std::size_t i = 0; i < b.size(); ++i) {
    const Vec3 ax = b.spherical(i) ? Vec3{} : rotate(b.q[i], Vec3{0.0, 0.0, 1.0});
    for (std::size_t c = 0; c < b.spheres[i]; ++c) {
      const std::size_t k = b.slot[i][c];
      DEMCAL_ASSERT(k < n, "sphere slot out of range");
      d.points.push_back(p.x[k]);
      radius.real.push_back(p.r[k]);
      id.integer.push_back(p.id[k]);
      body.integer.push_back(static_cast<std::int64_t>(i));
      push(vel, p.v[k]);
      push(spin, p.w[k]);
      mat.integer.push_back(p.material[k]);
      push(axis, ax);
    }
  }
  DEMCAL_ASSERT(d.points.size() == n, "the bodies do not list every sphere once");
  d.point_data = {std::move(radius), std::move(id),  std::move(body), std::move(vel),
                  std::move(spin),   std::move(mat), std::move(axis)};
  return d;
}

void write_vtk_spheres(const Simulation& sim, const std::string& path, VtkEncoding encoding) {
  write_vtk_polydata(vtk_spheres(sim), path, encoding);
}

VtkPolyData vtk_bodies(const Simulation& sim) {
  const Bodies& b = sim.bodies();
  const std::size_t n = b.size();
  VtkPolyData d;
  d.time = sim.time();
  d.vertices = true;
  d.points = b.x;
  VtkArray id = int_array("id", VtkArray::Type::int64, n);
  VtkArray spheres = int_array("spheres", VtkArray::Type::uint8, n);
  VtkArray mat = int_array("material", VtkArray::Type::int32, n);
  VtkArray vel = real_array("velocity", 3, n);
  VtkArray spin = real_array("angular_velocity", 3, n);
  VtkArray axis = real_array("axis", 3, n);
  VtkArray orient = real_array("orientation", 4, n);
  VtkArray mass = real_array("mass", 1, n);
  for (std::size_t i = 0; i < n; ++i) {
    id.integer.push_back(b.id[i]);
    spheres.integer.push_back(b.spheres[i]);
    mat.integer.push_back(b.material[i]);
    push(vel, b.v[i]);
    push(spin, b.w[i]);
    push(axis, b.spherical(i) ? Vec3{} : rotate(b.q[i], Vec3{0.0, 0.0, 1.0}));
    const Quat& q = b.q[i];
    orient.real.insert(orient.real.end(), {q.w, q.x, q.y, q.z});
    mass.real.push_back(b.m[i]);
  }
  d.point_data = {std::move(id),   std::move(spheres), std::move(mat),    std::move(vel),
                  std::move(spin), std::move(axis),    std::move(orient), std::move(mass)};
  return d;
}

void write_vtk_bodies(const Simulation& sim, const std::string& path, VtkEncoding encoding) {
  write_vtk_polydata(vtk_bodies(sim), path, encoding);
}

// ---------------------------------------------------------------------------------------------
// Walls
// ---------------------------------------------------------------------------------------------

VtkPolyData vtk_mesh(const MeshWall& wall) {
  DEMCAL_ASSERT(wall.grid != nullptr, "mesh wall \"" + wall.name + "\" has no mesh");
  const TriangleMesh& m = wall.grid->mesh();
  DEMCAL_ASSERT(m.finalized(), "mesh wall \"" + wall.name + "\" is not finalized");
  VtkPolyData d;
  d.time = wall.time;
  d.points.reserve(m.vertices.size());
  for (const Vec3& v : m.vertices)
    d.points.push_back(wall.pose.to_world(v));
  d.triangles = m.faces;
  VtkArray n = real_array("normal", 3, m.faces.size());
  for (const Vec3& nb : m.normals)
    push(n, wall.pose.dir_to_world(nb));
  d.cell_data.push_back(std::move(n));
  return d;
}

void write_vtk_mesh(const MeshWall& wall, const std::string& path, VtkEncoding encoding) {
  write_vtk_polydata(vtk_mesh(wall), path, encoding);
}

VtkPolyData vtk_wall(const Wall& wall, double extent) {
  if (!(std::isfinite(extent) && extent > 0.0))
    throw InputError("VTK output of wall \"" + wall.name +
                     "\": the extent must be finite and > 0, not " + number(extent));
  const WallGeometry& g = wall.current;
  const Vec3 n = normalized(g.normal);
  // In-plane directions: a fixed perpendicular of the reference normal, turned with the wall.
  Vec3 u = perpendicular(normalized(wall.geometry.normal));
  if (wall.motion.angular_velocity != 0.0)
    u = rotate(u, wall.motion.axis,
               wall.motion.angular_velocity * wall.motion.active_time(wall.time));
  u = normalized(u - n * dot(n, u));
  if (norm2(u) < 0.5) u = perpendicular(n);
  const Vec3 v = cross(n, u);

  VtkPolyData d;
  d.time = wall.time;
  const int segs = kVtkWallSegments;
  auto rim = [&](int k) {
    const double a = 2.0 * std::numbers::pi * (k % segs) / segs;
    return u * std::cos(a) + v * std::sin(a);
  };
  switch (g.type) {
  case WallType::plane: {
    const double h = 0.5 * extent;
    for (const auto& c : {std::pair{-h, -h}, std::pair{h, -h}, std::pair{h, h}, std::pair{-h, h}})
      d.points.push_back(g.point + u * c.first + v * c.second);
    d.triangles = {{0, 1, 2}, {0, 2, 3}};
    break;
  }
  case WallType::disc: {
    d.points.push_back(g.point);
    for (int k = 0; k < segs; ++k)
      d.points.push_back(g.point + rim(k) * g.radius);
    for (int k = 0; k < segs; ++k)
      d.triangles.push_back(
          {0, static_cast<std::uint32_t>(1 + k), static_cast<std::uint32_t>(1 + (k + 1) % segs)});
    break;
  }
  case WallType::cylinder: {
    const double lo = std::max(g.axial_min, -extent), hi = std::min(g.axial_max, extent);
    if (!(hi > lo)) break;
    for (const double s : {lo, hi}) {
      for (int k = 0; k < segs; ++k)
        d.points.push_back(g.point + n * s + rim(k) * g.radius);
    }
    // Quad k: (k, lo), (k+1, lo), (k+1, hi), (k, hi); wound so the normal points at the axis.
    for (int k = 0; k < segs; ++k) {
      const auto a = static_cast<std::uint32_t>(k), b = static_cast<std::uint32_t>((k + 1) % segs);
      const auto up = static_cast<std::uint32_t>(segs);
      d.triangles.push_back({a, a + up, b + up});
      d.triangles.push_back({a, b + up, b});
    }
    break;
  }
  }
  add_triangle_normals(d);
  return d;
}

void write_vtk_wall(const Wall& wall, const std::string& path, double extent,
                    VtkEncoding encoding) {
  write_vtk_polydata(vtk_wall(wall, extent), path, encoding);
}

// ---------------------------------------------------------------------------------------------
// Series
// ---------------------------------------------------------------------------------------------

VtkSeries::VtkSeries(std::string dir, std::string prefix, VtkSeriesOptions options)
    : dir_(std::move(dir)), prefix_(std::move(prefix)), options_(options) {
  if (prefix_.empty() || prefix_.find('/') != std::string::npos)
    throw InputError("VTK series \"" + prefix_ + "\": the prefix must be a file name");
  if (dir_.empty()) dir_ = ".";
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec || !std::filesystem::is_directory(dir_))
    throw InputError(dir_ + ": cannot create the VTK output directory" +
                     (ec ? ": " + ec.message() : std::string()));
}

VtkSeries::~VtkSeries() {
  try {
    finish();
  } catch (...) { // NOLINT(bugprone-empty-catch): a destructor must not throw
  }
}

std::string VtkSeries::collection_path() const {
  return dir_ + "/" + prefix_ + ".pvd";
}

bool VtkSeries::write(const Simulation& sim) {
  DEMCAL_ASSERT(!finished_, "VtkSeries::write after finish()");
  if (!times_.empty() && sim.steps() == last_step_ && sim.time() == times_.back()) return false;
  const std::vector<Wall>& walls = sim.walls();
  const std::vector<MeshWall>& meshes = sim.meshes();
  const std::size_t fixed = options_.bodies ? 2 : 1;
  if (tracks_.empty()) {
    tracks_.push_back({prefix_ + "_spheres", {}, true});
    if (options_.bodies) tracks_.push_back({prefix_ + "_bodies", {}, true});
    std::vector<std::string> used = {"spheres", "bodies"};
    auto add = [&](const std::string& name, bool moving, std::size_t index) {
      std::string s = sanitize(name);
      while (std::find(used.begin(), used.end(), s) != used.end())
        s += "_" + std::to_string(index);
      used.push_back(s);
      wall_names_.push_back(s);
      tracks_.push_back({prefix_ + "_" + s, {}, moving || options_.rewrite_static_walls});
    };
    for (std::size_t i = 0; i < walls.size(); ++i)
      add(walls[i].name, walls[i].motion.moving(), i);
    for (std::size_t i = 0; i < meshes.size(); ++i)
      add(meshes[i].name, meshes[i].motion.moving(), walls.size() + i);

    extent_ = options_.wall_extent;
    if (!(extent_ > 0.0 && std::isfinite(extent_))) {
      Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
      auto grow = [&](const Vec3& x, double r) {
        if (!is_finite(x) || !std::isfinite(r)) return;
        lo = {std::min(lo.x, x.x - r), std::min(lo.y, x.y - r), std::min(lo.z, x.z - r)};
        hi = {std::max(hi.x, x.x + r), std::max(hi.y, x.y + r), std::max(hi.z, x.z + r)};
      };
      const Particles& p = sim.particles();
      for (std::size_t i = 0; i < p.size(); ++i)
        grow(p.x[i], p.r[i]);
      for (const MeshWall& m : meshes)
        if (m.grid)
          for (const Vec3& x : m.grid->mesh().vertices)
            grow(m.pose.to_world(x), 0.0);
      for (const Wall& w : walls)
        grow(w.current.point, 0.0);
      const double diag = hi.x >= lo.x ? norm(hi - lo) : 0.0;
      extent_ = diag > 0.0 && std::isfinite(diag) ? 2.0 * diag : 1.0;
    }
  }
  DEMCAL_ASSERT(tracks_.size() == fixed + walls.size() + meshes.size(),
                "VtkSeries::write: the walls changed since the first snapshot");

  const std::size_t k = times_.size();
  std::vector<std::string> files(tracks_.size());
  for (std::size_t t = 0; t < tracks_.size(); ++t) {
    Track& tr = tracks_[t];
    if (k > 0 && !tr.rewrite) {
      files[t] = tr.files.front();
      continue;
    }
    files[t] = tr.stem + "_" + snapshot_number(k) + ".vtp";
    const std::string path = dir_ + "/" + files[t];
    if (t == 0) {
      write_vtk_spheres(sim, path, options_.encoding);
    } else if (t < fixed) {
      write_vtk_bodies(sim, path, options_.encoding);
    } else if (t - fixed < walls.size()) {
      write_vtk_wall(walls[t - fixed], path, extent_, options_.encoding);
    } else {
      write_vtk_mesh(meshes[t - fixed - walls.size()], path, options_.encoding);
    }
  }
  for (std::size_t t = 0; t < tracks_.size(); ++t)
    tracks_[t].files.push_back(std::move(files[t]));
  times_.push_back(sim.time());
  last_step_ = sim.steps();
  write_collections();
  return true;
}

void VtkSeries::write_collections() const {
  const char* order = std::endian::native == std::endian::little ? "LittleEndian" : "BigEndian";
  const std::string head = std::string("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" "
                                       "version=\"0.1\" byte_order=\"") +
                           order + "\">\n  <Collection>\n";
  const std::string tail = "  </Collection>\n</VTKFile>\n";
  auto entry = [&](std::size_t k, std::size_t part, const Track& tr) {
    const std::string kind = tr.stem.substr(prefix_.size() + 1);
    return "    <DataSet timestep=\"" + number(times_[k]) + "\" group=\"\" part=\"" +
           std::to_string(part) + "\" name=\"" + xml_escape(kind) + "\" file=\"" +
           xml_escape(tr.files[k]) + "\"/>\n";
  };
  std::string all = head;
  for (std::size_t k = 0; k < times_.size(); ++k)
    for (std::size_t t = 0; t < tracks_.size(); ++t)
      all += entry(k, t, tracks_[t]);
  write_text_file(collection_path(), all + tail);
  for (const Track& tr : tracks_) {
    std::string one = head;
    for (std::size_t k = 0; k < times_.size(); ++k)
      one += entry(k, 0, tr);
    write_text_file(dir_ + "/" + tr.stem + ".pvd", one + tail);
  }
}

void VtkSeries::finish() {
  if (finished_) return;
  write_collections();
  finished_ = true;
}

} // namespace demcal::engine
