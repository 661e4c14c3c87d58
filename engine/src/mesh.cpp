// Triangle-mesh geometry: topology, STL input/output, procedural meshes, sphere-mesh contacts,
// body-frame binning and rigid placement (mesh.hpp, docs/mesh.md).
#include "demcal/engine/mesh.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <string_view>
#include <unordered_map>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::engine {

namespace {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

/// Vector with inline storage for the per-query scratch of the contact search (no allocation in
/// the common case, no shared mutable state, so queries are thread-safe).
template <class T, std::size_t N> class SmallVec {
public:
  void push_back(const T& v) {
    if (heap_.empty() && n_ < N) {
      inline_[n_++] = v;
      return;
    }
    if (heap_.empty()) heap_.assign(inline_.begin(), inline_.begin() + static_cast<long>(n_));
    heap_.push_back(v);
    ++n_;
  }
  T* data() { return heap_.empty() ? inline_.data() : heap_.data(); }
  const T* data() const { return heap_.empty() ? inline_.data() : heap_.data(); }
  std::size_t size() const { return n_; }
  T* begin() { return data(); }
  T* end() { return data() + n_; }
  const T* begin() const { return data(); }
  const T* end() const { return data() + n_; }
  T& operator[](std::size_t i) { return data()[i]; }
  const T& operator[](std::size_t i) const { return data()[i]; }
  void resize_down(std::size_t n) {
    n_ = n;
    if (!heap_.empty()) heap_.resize(n);
  }

private:
  std::array<T, N> inline_;
  std::vector<T> heap_;
  std::size_t n_ = 0;
};

double component(const Vec3& v, int i) {
  return v[i];
}
void set_component(Vec3& v, int i, double value) {
  (i == 0 ? v.x : (i == 1 ? v.y : v.z)) = value;
}
Vec3 vmin(const Vec3& a, const Vec3& b) {
  return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)};
}
Vec3 vmax(const Vec3& a, const Vec3& b) {
  return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)};
}
double max_abs(const Vec3& a) {
  return std::max({std::abs(a.x), std::abs(a.y), std::abs(a.z)});
}

struct Box {
  Vec3 lo{}, hi{};
};
Box bounds(const std::vector<Vec3>& v) {
  Box b;
  if (v.empty()) return b;
  b.lo = b.hi = v[0];
  for (const Vec3& p : v) {
    b.lo = vmin(b.lo, p);
    b.hi = vmax(b.hi, p);
  }
  return b;
}

/// A unit vector perpendicular to the unit vector n that depends only on the line of n (u(-n) =
/// u(n)): the world axis least aligned with n, made orthogonal to it. Caps and shells built
/// around the same axis line, in either direction, then share their angular phase.
Vec3 any_perpendicular(const Vec3& n) {
  const double ax = std::abs(n.x), ay = std::abs(n.y), az = std::abs(n.z);
  Vec3 e{1.0, 0.0, 0.0};
  if (ay < ax && ay <= az)
    e = {0.0, 1.0, 0.0};
  else if (az < ax && az < ay)
    e = {0.0, 0.0, 1.0};
  return normalized(e - n * dot(n, e));
}

// ---------------------------------------------------------------------------------------------
// Welding
// ---------------------------------------------------------------------------------------------

struct CellKey {
  std::int64_t i, j, k;
  bool operator==(const CellKey& o) const { return i == o.i && j == o.j && k == o.k; }
};
struct CellKeyHash {
  std::size_t operator()(const CellKey& c) const {
    // Large odd multipliers (Teschner et al. 2003 spatial hashing) spread neighbouring cells.
    const auto h = static_cast<std::uint64_t>(c.i) * 73856093ULL ^
                   static_cast<std::uint64_t>(c.j) * 19349663ULL ^
                   static_cast<std::uint64_t>(c.k) * 83492791ULL;
    return static_cast<std::size_t>(h);
  }
};

/// Maps every vertex to the first earlier vertex within `tol` (Euclidean) or to itself. Cells of
/// size tol: a vertex within tol lies in one of the 27 cells around. The representative is the
/// lowest-numbered one within reach, so the result does not depend on hash order.
std::vector<Vec3> weld_vertices(const std::vector<Vec3>& in, double tol,
                                std::vector<std::uint32_t>& remap) {
  std::vector<Vec3> reps;
  remap.assign(in.size(), kNone);
  const Box b = bounds(in);
  // Below 1e-15 of the extent a tolerance is round-off anyway; it would also overflow the
  // 64-bit cell indices.
  if (!(tol > 1e-15 * norm(b.hi - b.lo))) {
    std::map<std::array<double, 3>, std::uint32_t> exact;
    for (std::size_t i = 0; i < in.size(); ++i) {
      const auto [it, fresh] =
          exact.try_emplace({in[i].x, in[i].y, in[i].z}, static_cast<std::uint32_t>(reps.size()));
      if (fresh) reps.push_back(in[i]);
      remap[i] = it->second;
    }
    return reps;
  }
  const double inv = 1.0 / tol;
  auto key = [&](const Vec3& p) {
    return CellKey{static_cast<std::int64_t>(std::floor((p.x - b.lo.x) * inv)),
                   static_cast<std::int64_t>(std::floor((p.y - b.lo.y) * inv)),
                   static_cast<std::int64_t>(std::floor((p.z - b.lo.z) * inv))};
  };
  std::unordered_map<CellKey, std::vector<std::uint32_t>, CellKeyHash> cells;
  const double tol2 = tol * tol;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const CellKey c = key(in[i]);
    std::uint32_t best = kNone;
    for (std::int64_t di = -1; di <= 1; ++di)
      for (std::int64_t dj = -1; dj <= 1; ++dj)
        for (std::int64_t dk = -1; dk <= 1; ++dk) {
          const auto it = cells.find({c.i + di, c.j + dj, c.k + dk});
          if (it == cells.end()) continue;
          for (const std::uint32_t r : it->second)
            if (r < best && norm2(reps[r] - in[i]) <= tol2) best = r;
        }
    if (best == kNone) {
      best = static_cast<std::uint32_t>(reps.size());
      reps.push_back(in[i]);
      cells[c].push_back(best);
    }
    remap[i] = best;
  }
  return reps;
}

bool degenerate_face(const std::array<std::uint32_t, 3>& t, const std::vector<Vec3>& p) {
  if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) return true;
  const Vec3 ab = p[t[1]] - p[t[0]], bc = p[t[2]] - p[t[1]], ca = p[t[0]] - p[t[2]];
  const double longest2 = std::max({norm2(ab), norm2(bc), norm2(ca)});
  // |ab x ac| = 2 area = height * longest edge, so the ratio below is height / longest edge.
  return !(norm(cross(ab, -ca)) > kDegenerateHeightRatio * longest2);
}

/// The face's vertex triple rotated so that the smallest index comes first (winding kept): two
/// faces with the same vertices and the same winding have the same key.
std::array<std::uint32_t, 3> canonical(const std::array<std::uint32_t, 3>& t) {
  const int m = t[0] < t[1] ? (t[0] < t[2] ? 0 : 2) : (t[1] < t[2] ? 1 : 2);
  return {t[m], t[(m + 1) % 3], t[(m + 2) % 3]};
}

int local_vertex(const std::array<std::uint32_t, 3>& t, std::uint32_t v) {
  return t[0] == v ? 0 : (t[1] == v ? 1 : (t[2] == v ? 2 : -1));
}

} // namespace

// ---------------------------------------------------------------------------------------------
// TriangleMesh
// ---------------------------------------------------------------------------------------------

void TriangleMesh::finalize(double weld_tolerance) {
  if (!std::isfinite(weld_tolerance) || weld_tolerance < 0.0)
    throw InputError("mesh: the weld tolerance must be finite and >= 0, got " +
                     fmt_g(weld_tolerance, 6));
  MeshCleanup c;
  c.weld_tolerance = weld_tolerance;
  c.input_vertices = vertices.size();
  c.input_faces = faces.size();
  for (std::size_t i = 0; i < vertices.size(); ++i)
    if (!is_finite(vertices[i]))
      throw InputError("mesh: vertex " + std::to_string(i) + " has a non-finite coordinate");
  for (const auto& t : faces)
    for (const std::uint32_t v : t)
      DEMCAL_ASSERT(v < vertices.size(), "mesh face references a vertex out of range");
  DEMCAL_ASSERT(vertices.size() < kNone && faces.size() < kNone / 4, "mesh too large");

  // 1. Weld: STL repeats every corner per facet; shared corners must become shared vertices for
  //    the edges and the adjacency to exist.
  const Box b = bounds(vertices);
  std::vector<std::uint32_t> remap;
  std::vector<Vec3> welded = weld_vertices(vertices, weld_tolerance * norm(b.hi - b.lo), remap);
  c.welded_vertices = vertices.size() - welded.size();

  // 2. Faces: drop degenerate ones (no normal) and repeats (they would count a contact twice).
  std::vector<std::array<std::uint32_t, 3>> kept;
  kept.reserve(faces.size());
  std::set<std::array<std::uint32_t, 3>> seen;
  for (const auto& t0 : faces) {
    const std::array<std::uint32_t, 3> t{remap[t0[0]], remap[t0[1]], remap[t0[2]]};
    if (degenerate_face(t, welded)) {
      ++c.degenerate_faces;
      continue;
    }
    if (!seen.insert(canonical(t)).second) {
      ++c.duplicate_faces;
      continue;
    }
    kept.push_back(t);
  }

  // 3. Compact the vertices in their order, keeping only those a face uses.
  std::vector<std::uint32_t> renumber(welded.size(), kNone);
  for (const auto& t : kept)
    for (const std::uint32_t v : t)
      renumber[v] = 0;
  std::vector<Vec3> compact;
  compact.reserve(welded.size());
  for (std::size_t v = 0; v < welded.size(); ++v)
    if (renumber[v] != kNone) {
      renumber[v] = static_cast<std::uint32_t>(compact.size());
      compact.push_back(welded[v]);
    }
  c.unused_vertices = welded.size() - compact.size();
  for (auto& t : kept)
    for (auto& v : t)
      v = renumber[v];
  vertices = std::move(compact);
  faces = std::move(kept);
  if (faces.empty())
    throw InputError("mesh: no face is left after dropping " + std::to_string(c.degenerate_faces) +
                     " degenerate (zero-area) and " + std::to_string(c.duplicate_faces) +
                     " duplicate faces out of " + std::to_string(c.input_faces));

  const std::size_t nf = faces.size(), nv = vertices.size();
  // 4. Face normals (right-hand rule).
  normals.resize(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    const auto& t = faces[f];
    normals[f] =
        normalized(cross(vertices[t[1]] - vertices[t[0]], vertices[t[2]] - vertices[t[0]]));
  }

  // 5. Edges: sort the 3 F half-edges by their endpoint pair; ids follow (v_low, v_high).
  struct Half {
    std::uint32_t lo, hi, face;
    std::uint8_t k;
    bool forward; // traversed from lo to hi by this face
  };
  std::vector<Half> half;
  half.reserve(3 * nf);
  for (std::size_t f = 0; f < nf; ++f)
    for (std::uint8_t k = 0; k < 3; ++k) {
      const std::uint32_t a = faces[f][k], bb = faces[f][(k + 1) % 3];
      half.push_back({std::min(a, bb), std::max(a, bb), static_cast<std::uint32_t>(f), k, a < bb});
    }
  std::sort(half.begin(), half.end(), [](const Half& p, const Half& q) {
    return p.lo != q.lo ? p.lo < q.lo : (p.hi != q.hi ? p.hi < q.hi : p.face < q.face);
  });
  edges.clear();
  edge_face_start.clear();
  edge_faces.clear();
  face_edges.assign(nf, {kNone, kNone, kNone});
  std::vector<std::uint8_t> edge_consistent;
  for (std::size_t i = 0; i < half.size();) {
    std::size_t j = i;
    while (j < half.size() && half[j].lo == half[i].lo && half[j].hi == half[i].hi)
      ++j;
    const auto e = static_cast<std::uint32_t>(edges.size());
    edges.push_back({half[i].lo, half[i].hi});
    edge_face_start.push_back(static_cast<std::uint32_t>(edge_faces.size()));
    for (std::size_t h = i; h < j; ++h) {
      edge_faces.push_back(half[h].face);
      face_edges[half[h].face][half[h].k] = e;
    }
    const std::size_t count = j - i;
    bool consistent = false;
    if (count == 1)
      ++c.boundary_edges;
    else if (count > 2)
      ++c.nonmanifold_edges;
    else if (half[i].forward == half[i + 1].forward) {
      if (c.inconsistent_edges == 0) {
        c.inconsistent_face_a = half[i].face;
        c.inconsistent_face_b = half[i + 1].face;
      }
      ++c.inconsistent_edges;
    } else
      consistent = true;
    edge_consistent.push_back(consistent ? 1 : 0);
    i = j;
  }
  edge_face_start.push_back(static_cast<std::uint32_t>(edge_faces.size()));
  const std::size_t ne = edges.size();
  edge_normals.assign(ne, Vec3{});
  edge_oriented.assign(ne, 0);
  for (std::size_t e = 0; e < ne; ++e) {
    if (!edge_consistent[e]) continue;
    const Vec3 s =
        normals[edge_faces[edge_face_start[e]]] + normals[edge_faces[edge_face_start[e] + 1]];
    // A fold onto itself (normals opposite) has no side; it stays two-sided.
    if (norm(s) > 1e-12) {
      edge_normals[e] = normalized(s);
      edge_oriented[e] = 1;
    }
  }

  // 6. Vertex -> faces (ascending) and vertex pseudo-normals.
  vertex_face_start.assign(nv + 1, 0);
  for (const auto& t : faces)
    for (const std::uint32_t v : t)
      ++vertex_face_start[v + 1];
  for (std::size_t v = 0; v < nv; ++v)
    vertex_face_start[v + 1] += vertex_face_start[v];
  vertex_faces.assign(3 * nf, 0);
  {
    std::vector<std::uint32_t> fill(vertex_face_start.begin(), vertex_face_start.end() - 1);
    for (std::size_t f = 0; f < nf; ++f)
      for (const std::uint32_t v : faces[f])
        vertex_faces[fill[v]++] = static_cast<std::uint32_t>(f);
  }
  vertex_normals.assign(nv, Vec3{});
  vertex_oriented.assign(nv, 0);
  std::vector<std::uint8_t> reached;
  std::vector<std::uint32_t> stack;
  for (std::size_t v = 0; v < nv; ++v) {
    const std::uint32_t* fv = vertex_faces.data() + vertex_face_start[v];
    const std::size_t m = vertex_face_start[v + 1] - vertex_face_start[v];
    // Oriented iff every edge at v is oriented and the faces form a single fan (connected
    // through those edges): then the one-ring is a disc and the angle-weighted pseudo-normal
    // tells the side (Baerentzen and Aanaes 2005, theorem 1).
    bool ok = true;
    for (std::size_t i = 0; i < m && ok; ++i) {
      const auto& t = faces[fv[i]];
      const int lv = local_vertex(t, static_cast<std::uint32_t>(v));
      ok = edge_oriented[face_edges[fv[i]][lv]] && edge_oriented[face_edges[fv[i]][(lv + 2) % 3]];
    }
    if (!ok) continue;
    reached.assign(m, 0);
    stack.assign(1, 0);
    reached[0] = 1;
    std::size_t count = 1;
    while (!stack.empty()) {
      const std::uint32_t i = stack.back();
      stack.pop_back();
      const auto& t = faces[fv[i]];
      const int lv = local_vertex(t, static_cast<std::uint32_t>(v));
      for (const int k : {lv, (lv + 2) % 3}) {
        const std::uint32_t e = face_edges[fv[i]][k];
        for (std::uint32_t h = edge_face_start[e]; h < edge_face_start[e + 1]; ++h) {
          const std::uint32_t g = edge_faces[h];
          const auto pos = static_cast<std::size_t>(std::lower_bound(fv, fv + m, g) - fv);
          if (pos < m && fv[pos] == g && !reached[pos]) {
            reached[pos] = 1;
            ++count;
            stack.push_back(static_cast<std::uint32_t>(pos));
          }
        }
      }
    }
    if (count != m) continue;
    Vec3 s{};
    for (std::size_t i = 0; i < m; ++i) {
      const auto& t = faces[fv[i]];
      const int lv = local_vertex(t, static_cast<std::uint32_t>(v));
      const Vec3 e1 = vertices[t[(lv + 1) % 3]] - vertices[v];
      const Vec3 e2 = vertices[t[(lv + 2) % 3]] - vertices[v];
      s += normals[fv[i]] * std::atan2(norm(cross(e1, e2)), dot(e1, e2));
    }
    if (norm(s) > 1e-12) {
      vertex_normals[v] = normalized(s);
      vertex_oriented[v] = 1;
    }
  }
  cleanup = c;
}

bool TriangleMesh::finalized() const {
  return !faces.empty() && normals.size() == faces.size() && face_edges.size() == faces.size() &&
         vertex_face_start.size() == vertices.size() + 1 &&
         edge_face_start.size() == edges.size() + 1 && vertex_normals.size() == vertices.size();
}

namespace {
void clear_derived(TriangleMesh& m) {
  m.normals.clear();
  m.face_edges.clear();
  m.edges.clear();
  m.edge_face_start.clear();
  m.edge_faces.clear();
  m.vertex_face_start.clear();
  m.vertex_faces.clear();
  m.edge_normals.clear();
  m.vertex_normals.clear();
  m.edge_oriented.clear();
  m.vertex_oriented.clear();
}
} // namespace

void TriangleMesh::append(const TriangleMesh& other) {
  DEMCAL_ASSERT(vertices.size() + other.vertices.size() < kNone, "mesh too large");
  const auto shift = static_cast<std::uint32_t>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const auto& t : other.faces)
    faces.push_back({t[0] + shift, t[1] + shift, t[2] + shift});
  clear_derived(*this);
}

void TriangleMesh::flip() {
  for (auto& t : faces)
    std::swap(t[1], t[2]);
  clear_derived(*this);
}

bool TriangleMesh::features_touch(std::uint64_t a, std::uint64_t b) const {
  DEMCAL_ASSERT(finalized(), "features_touch needs a finalized mesh");
  auto verts = [&](std::uint64_t id, std::array<std::uint32_t, 3>& out) -> int {
    const std::uint64_t nf = faces.size(), ne = edges.size(), nv = vertices.size();
    if (id < nf) {
      out = faces[id];
      return 3;
    }
    if (id < nf + ne) {
      out[0] = edges[id - nf][0];
      out[1] = edges[id - nf][1];
      return 2;
    }
    if (id < nf + ne + nv) {
      out[0] = static_cast<std::uint32_t>(id - nf - ne);
      return 1;
    }
    return 0;
  };
  std::array<std::uint32_t, 3> va{}, vb{};
  const int na = verts(a, va), nb = verts(b, vb);
  for (int i = 0; i < na; ++i)
    for (int j = 0; j < nb; ++j)
      if (va[i] == vb[j]) return true;
  return false;
}

double signed_volume(const TriangleMesh& mesh) {
  if (mesh.vertices.empty()) return 0.0;
  Vec3 o{};
  for (const Vec3& p : mesh.vertices)
    o += p;
  o *= 1.0 / static_cast<double>(mesh.vertices.size());
  double six_v = 0.0;
  for (const auto& t : mesh.faces) {
    const Vec3 a = mesh.vertices[t[0]] - o, b = mesh.vertices[t[1]] - o,
               c = mesh.vertices[t[2]] - o;
    six_v += dot(a, cross(b, c));
  }
  return six_v / 6.0;
}

bool is_closed(const TriangleMesh& mesh) {
  DEMCAL_ASSERT(mesh.finalized(), "is_closed needs a finalized mesh");
  const MeshCleanup& c = mesh.cleanup;
  return c.boundary_edges == 0 && c.nonmanifold_edges == 0 && c.inconsistent_edges == 0;
}

void validate_orientation(const TriangleMesh& mesh, const std::string& source, MeshSide side) {
  DEMCAL_ASSERT(mesh.finalized(), "validate_orientation needs a finalized mesh");
  const MeshCleanup& c = mesh.cleanup;
  if (c.inconsistent_edges > 0)
    throw InputError(source + ": inconsistent winding: " + std::to_string(c.inconsistent_edges) +
                     " edge(s) are traversed in the same direction by both of their faces (first: "
                     "faces " +
                     std::to_string(c.inconsistent_face_a) + " and " +
                     std::to_string(c.inconsistent_face_b) +
                     "), so the faces do not all point to one side; fix the winding in the CAD "
                     "export");
  if (!is_closed(mesh)) return;
  const double v = signed_volume(mesh);
  if (side == MeshSide::outside && v < 0.0)
    throw InputError(source + ": inverted: the mesh is closed and its signed volume is " +
                     fmt_g(v, 6) +
                     " m^3 < 0, so its faces point inwards; particles are expected outside (a "
                     "solid body). Reverse the winding, or, for a container, read it with side "
                     "'inside'");
  if (side == MeshSide::inside && v > 0.0)
    throw InputError(source +
                     ": inverted for a container: the mesh is closed and its signed "
                     "volume is " +
                     fmt_g(v, 6) +
                     " m^3 > 0, so its faces point outwards, but particles are expected inside; "
                     "read it with flip");
}

// ---------------------------------------------------------------------------------------------
// STL
// ---------------------------------------------------------------------------------------------

namespace {

struct RawStl {
  std::vector<std::array<Vec3, 3>> corners;
  std::vector<Vec3> normals;        // stored normals
  std::vector<std::uint8_t> usable; // stored normal finite and non-zero
  std::string name;
};

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const auto ca = static_cast<unsigned char>(a[i]), cb = static_cast<unsigned char>(b[i]);
    if (std::tolower(ca) != std::tolower(cb)) return false;
  }
  return true;
}

bool is_space(char ch) {
  return ch == ' ' || ch == '\t' || ch == '\n' || ch == '\r' || ch == '\f' || ch == '\v';
}

std::string printable(std::string_view tok) {
  std::string s;
  for (const char ch : tok.substr(0, 40)) {
    const auto u = static_cast<unsigned char>(ch);
    s += (u >= 32 && u < 127) ? ch : '?';
  }
  return tok.size() > 40 ? s + "..." : s;
}

class AsciiParser {
public:
  AsciiParser(std::string_view text, const std::string& path) : s_(text), path_(path) {}

  RawStl parse() {
    RawStl raw;
    expect("solid");
    raw.name = rest_of_line();
    for (;;) {
      std::string_view tok;
      if (!next(tok))
        fail("unexpected end of file: 'endsolid' missing after " +
             std::to_string(raw.corners.size()) + " facet(s) (truncated file?)");
      if (iequals(tok, "endsolid")) {
        rest_of_line();
        if (!next(tok)) break;
        if (iequals(tok, "solid")) { // some exporters concatenate solids
          rest_of_line();
          continue;
        }
        fail("unexpected '" + printable(tok) + "' after 'endsolid'");
      }
      if (!iequals(tok, "facet"))
        fail("expected 'facet' or 'endsolid', found '" + printable(tok) + "'");
      expect("normal");
      const Vec3 n = vec3("facet normal");
      expect("outer");
      expect("loop");
      std::array<Vec3, 3> c;
      for (int k = 0; k < 3; ++k) {
        expect("vertex");
        c[k] = vec3("vertex");
        if (!is_finite(c[k]))
          fail("facet " + std::to_string(raw.corners.size()) +
               " has a non-finite vertex coordinate");
      }
      std::string_view end;
      if (!next(end))
        fail("unexpected end of file inside facet " + std::to_string(raw.corners.size()) +
             " (truncated file?)");
      if (iequals(end, "vertex"))
        fail("facet " + std::to_string(raw.corners.size()) +
             " has more than 3 vertices (only triangles are supported)");
      if (!iequals(end, "endloop")) fail("expected 'endloop', found '" + printable(end) + "'");
      expect("endfacet");
      raw.corners.push_back(c);
      raw.normals.push_back(n);
      raw.usable.push_back(is_finite(n) && norm2(n) > 0.0 ? 1 : 0);
    }
    return raw;
  }

private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(path_ + ": ASCII STL, line " + std::to_string(line_) + ": " + what);
  }
  void skip_space() {
    while (pos_ < s_.size() && is_space(s_[pos_])) {
      if (s_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  bool next(std::string_view& tok) {
    skip_space();
    if (pos_ >= s_.size()) return false;
    const std::size_t start = pos_;
    while (pos_ < s_.size() && !is_space(s_[pos_]))
      ++pos_;
    tok = s_.substr(start, pos_ - start);
    return true;
  }
  std::string rest_of_line() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t'))
      ++pos_;
    const std::size_t start = pos_;
    while (pos_ < s_.size() && s_[pos_] != '\n')
      ++pos_;
    std::string_view r = s_.substr(start, pos_ - start);
    while (!r.empty() && is_space(r.back()))
      r.remove_suffix(1);
    return std::string(r);
  }
  void expect(std::string_view word) {
    std::string_view tok;
    if (!next(tok))
      fail("unexpected end of file, expected '" + std::string(word) + "' (truncated file?)");
    if (!iequals(tok, word))
      fail("expected '" + std::string(word) + "', found '" + printable(tok) + "'");
  }
  double number(const char* what) {
    std::string_view tok;
    if (!next(tok)) fail(std::string("unexpected end of file in a ") + what + " (truncated file?)");
    std::string_view t = tok;
    if (!t.empty() && t.front() == '+') t.remove_prefix(1); // from_chars takes no '+'
    double v = 0.0;
    const auto res = std::from_chars(t.data(), t.data() + t.size(), v);
    if (res.ec != std::errc() || res.ptr != t.data() + t.size())
      fail(std::string("expected a number in a ") + what + ", found '" + printable(tok) + "'");
    return v;
  }
  Vec3 vec3(const char* what) {
    const double x = number(what), y = number(what), z = number(what);
    return {x, y, z};
  }

  std::string_view s_;
  const std::string& path_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
};

std::uint32_t read_u32(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
double read_f32(const unsigned char* p) {
  return static_cast<double>(std::bit_cast<float>(read_u32(p))); // STL is little-endian
}
void put_u32(std::string& out, std::uint32_t u) {
  for (int i = 0; i < 4; ++i)
    out.push_back(static_cast<char>((u >> (8 * i)) & 0xffu));
}
void put_f32(std::string& out, double v) {
  put_u32(out, std::bit_cast<std::uint32_t>(static_cast<float>(v)));
}

RawStl parse_binary(const std::string& data, const std::string& path) {
  RawStl raw;
  const auto* u = reinterpret_cast<const unsigned char*>(data.data());
  std::string header(data.data(), 80);
  header = header.substr(0, header.find('\0'));
  while (!header.empty() && is_space(header.back()))
    header.pop_back();
  raw.name = header;
  const std::uint32_t n = read_u32(u + 80);
  raw.corners.resize(n);
  raw.normals.resize(n);
  raw.usable.resize(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    const unsigned char* rec = u + 84 + 50 * static_cast<std::size_t>(i);
    const Vec3 nn{read_f32(rec), read_f32(rec + 4), read_f32(rec + 8)};
    for (int k = 0; k < 3; ++k) {
      const unsigned char* q = rec + 12 + 12 * k;
      raw.corners[i][k] = {read_f32(q), read_f32(q + 4), read_f32(q + 8)};
      if (!is_finite(raw.corners[i][k]))
        throw InputError(path + ": binary STL, facet " + std::to_string(i) +
                         " has a non-finite vertex coordinate");
    }
    raw.normals[i] = nn;
    raw.usable[i] = is_finite(nn) && norm2(nn) > 0.0 ? 1 : 0;
  }
  return raw;
}

bool starts_with_solid(const std::string& data) {
  std::size_t i = 0;
  while (i < data.size() && is_space(data[i]))
    ++i;
  return data.size() - i >= 5 && iequals(std::string_view(data).substr(i, 5), "solid");
}

std::string solid_name(const std::string& name) {
  std::string s;
  for (const char ch : name)
    s += (ch == '\n' || ch == '\r') ? ' ' : ch;
  return s.empty() ? "demcal" : s;
}

std::string num(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v); // shortest round-trip form
  return std::string(buf, res.ptr);
}

void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(path + ": cannot open the STL file for writing");
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw InputError(path + ": error while writing the STL file");
}

Vec3 winding_normal(const TriangleMesh& m, std::size_t f) {
  const auto& t = m.faces[f];
  return normalized(
      cross(m.vertices[t[1]] - m.vertices[t[0]], m.vertices[t[2]] - m.vertices[t[0]]));
}

} // namespace

TriangleMesh read_stl(const std::string& path, const StlOptions& options, StlReport* report) {
  if (!std::isfinite(options.scale) || options.scale <= 0.0)
    throw InputError(path + ": STL scale must be finite and > 0, got " + fmt_g(options.scale, 6));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the STL file for reading");
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path + ": read error in the STL file");
  if (data.empty()) throw InputError(path + ": empty file, not an STL");

  // Binary iff the size matches the count field exactly: a binary header may well begin with
  // "solid", while in an ASCII file bytes 80..83 are text, a count of at least 0x20202020
  // triangles (27 GB), which the size cannot match.
  bool binary = false;
  std::string size_note;
  if (data.size() >= 84) {
    const std::uint64_t n = read_u32(reinterpret_cast<const unsigned char*>(data.data()) + 80);
    const std::uint64_t expected = 84 + 50 * n;
    binary = expected == data.size();
    size_note = "its count field announces " + std::to_string(n) + " triangles (" +
                std::to_string(expected) + " bytes) but the file has " +
                std::to_string(data.size()) + " bytes";
  }
  RawStl raw;
  StlFormat format = StlFormat::binary;
  if (binary) {
    raw = parse_binary(data, path);
  } else if (starts_with_solid(data)) {
    format = StlFormat::ascii;
    try {
      raw = AsciiParser(data, path).parse();
    } catch (const InputError& e) {
      if (size_note.empty()) throw;
      throw InputError(std::string(e.what()) + " (nor is it a binary STL: " + size_note + ")");
    }
  } else if (data.size() < 84) {
    throw InputError(path + ": not an STL file: it does not start with 'solid' (ASCII) and is " +
                     std::to_string(data.size()) + " bytes, shorter than a binary header (84)");
  } else {
    throw InputError(path + ": truncated or corrupt binary STL: " + size_note);
  }
  const std::size_t ntri = raw.corners.size();
  if (ntri == 0) throw InputError(path + ": the STL contains no triangles");

  // Stored normals vs the right-hand winding, before any flip: the two disagree for most facets
  // when the exporter reversed one of them, and the file then does not say which side is out.
  std::size_t checked = 0, against = 0;
  for (std::size_t i = 0; i < ntri; ++i) {
    if (!raw.usable[i]) continue;
    const auto& c = raw.corners[i];
    const Vec3 w = cross(c[1] - c[0], c[2] - c[0]);
    if (norm2(w) == 0.0) continue;
    ++checked;
    if (dot(w, raw.normals[i]) < 0.0) ++against;
  }
  if (checked > 0 && 2 * against > checked)
    throw InputError(path + ": inverted or inconsistent winding: " + std::to_string(against) +
                     " of " + std::to_string(checked) +
                     " stored facet normals point against the right-hand vertex winding");

  TriangleMesh mesh;
  mesh.vertices.reserve(3 * ntri);
  mesh.faces.reserve(ntri);
  for (std::size_t i = 0; i < ntri; ++i) {
    const auto v0 = static_cast<std::uint32_t>(mesh.vertices.size());
    for (const Vec3& p : raw.corners[i])
      mesh.vertices.push_back(p * options.scale);
    if (options.flip)
      mesh.faces.push_back({v0, v0 + 2, v0 + 1});
    else
      mesh.faces.push_back({v0, v0 + 1, v0 + 2});
  }
  try {
    mesh.finalize(options.weld_tolerance);
  } catch (const InputError& e) {
    throw InputError(path + ": " + e.what());
  }
  if (options.reject_degenerate && mesh.cleanup.degenerate_faces > 0)
    throw InputError(path + ": " + std::to_string(mesh.cleanup.degenerate_faces) + " of " +
                     std::to_string(ntri) + " facets are degenerate (zero area)");
  validate_orientation(mesh, path, options.side);
  if (report) {
    report->format = format;
    report->name = raw.name;
    report->triangles = ntri;
    report->normals_checked = checked;
    report->normals_disagreeing = against;
    report->cleanup = mesh.cleanup;
    report->closed = is_closed(mesh);
    report->volume = signed_volume(mesh);
  }
  return mesh;
}

void write_stl_ascii(const TriangleMesh& mesh, const std::string& path, const std::string& name) {
  const std::string sname = solid_name(name);
  std::string out = "solid " + sname + "\n";
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const Vec3 n = winding_normal(mesh, f);
    out += "  facet normal " + num(n.x) + " " + num(n.y) + " " + num(n.z) + "\n    outer loop\n";
    for (const std::uint32_t v : mesh.faces[f]) {
      const Vec3& p = mesh.vertices[v];
      out += "      vertex " + num(p.x) + " " + num(p.y) + " " + num(p.z) + "\n";
    }
    out += "    endloop\n  endfacet\n";
  }
  out += "endsolid " + sname + "\n";
  write_file(path, out);
}

void write_stl_binary(const TriangleMesh& mesh, const std::string& path, const std::string& name) {
  DEMCAL_ASSERT(mesh.faces.size() <= std::numeric_limits<std::uint32_t>::max(),
                "too many faces for a binary STL");
  std::string header = "demcal binary STL: " + solid_name(name);
  header.resize(80, '\0');
  std::string out = header;
  out.reserve(84 + 50 * mesh.faces.size());
  put_u32(out, static_cast<std::uint32_t>(mesh.faces.size()));
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const Vec3 n = winding_normal(mesh, f);
    put_f32(out, n.x);
    put_f32(out, n.y);
    put_f32(out, n.z);
    for (const std::uint32_t v : mesh.faces[f]) {
      put_f32(out, mesh.vertices[v].x);
      put_f32(out, mesh.vertices[v].y);
      put_f32(out, mesh.vertices[v].z);
    }
    out.push_back('\0'); // attribute byte count
    out.push_back('\0');
  }
  write_file(path, out);
}

// ---------------------------------------------------------------------------------------------
// Procedural meshes
// ---------------------------------------------------------------------------------------------

namespace {

[[noreturn]] void bad(const char* fn, const std::string& what) {
  throw InputError(std::string(fn) + ": " + what);
}
Vec3 unit_arg(const char* fn, const char* what, const Vec3& v) {
  if (!is_finite(v) || norm(v) <= 0.0)
    bad(fn, std::string(what) + " must be a finite non-zero vector");
  return normalized(v);
}
void positive_arg(const char* fn, const char* what, double v) {
  if (!std::isfinite(v) || v <= 0.0)
    bad(fn, std::string(what) + " must be finite and > 0, got " + fmt_g(v, 6));
}
void count_arg(const char* fn, const char* what, int v, int lo) {
  if (v < lo || v > (1 << 14))
    bad(fn, std::string(what) + " must be in [" + std::to_string(lo) + ", 16384], got " +
                std::to_string(v));
}
void point_arg(const char* fn, const char* what, const Vec3& v) {
  if (!is_finite(v)) bad(fn, std::string(what) + " must be finite");
}

/// Appends the two triangles of quad (p00, p10, p11, p01), counter-clockwise seen from the side
/// its normal points to; reversed when `flip`.
void quad(TriangleMesh& m, std::uint32_t p00, std::uint32_t p10, std::uint32_t p11,
          std::uint32_t p01, bool flip) {
  if (flip) {
    m.faces.push_back({p00, p11, p10});
    m.faces.push_back({p00, p01, p11});
  } else {
    m.faces.push_back({p00, p10, p11});
    m.faces.push_back({p00, p11, p01});
  }
}

} // namespace

TriangleMesh make_rectangle(const Vec3& center, const Vec3& normal, const Vec3& u_dir,
                            double size_u, double size_v, int nu, int nv) {
  const char* fn = "make_rectangle";
  point_arg(fn, "center", center);
  const Vec3 n = unit_arg(fn, "normal", normal);
  const Vec3 ud = unit_arg(fn, "u_dir", u_dir);
  positive_arg(fn, "size_u", size_u);
  positive_arg(fn, "size_v", size_v);
  count_arg(fn, "nu", nu, 1);
  count_arg(fn, "nv", nv, 1);
  const Vec3 uo = ud - n * dot(n, ud);
  if (norm(uo) < 1e-9) bad(fn, "u_dir is parallel to the normal");
  const Vec3 u = normalized(uo), v = cross(n, u); // (u, v, n) right-handed: u x v = n
  TriangleMesh m;
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) {
      const double a = -0.5 * size_u + size_u * i / nu, b = -0.5 * size_v + size_v * j / nv;
      m.vertices.push_back(center + u * a + v * b);
    }
  auto id = [&](int i, int j) { return static_cast<std::uint32_t>(j * (nu + 1) + i); };
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i)
      quad(m, id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1), false);
  m.finalize();
  return m;
}

TriangleMesh make_disc(const Vec3& center, const Vec3& normal, double radius, int segments,
                       int rings) {
  const char* fn = "make_disc";
  point_arg(fn, "center", center);
  const Vec3 n = unit_arg(fn, "normal", normal);
  positive_arg(fn, "radius", radius);
  count_arg(fn, "segments", segments, 3);
  count_arg(fn, "rings", rings, 1);
  const Vec3 u = any_perpendicular(n), v = cross(n, u);
  TriangleMesh m;
  m.vertices.push_back(center);
  for (int k = 1; k <= rings; ++k) {
    const double rho = radius * k / rings;
    for (int j = 0; j < segments; ++j) {
      const double th = 2.0 * std::numbers::pi * j / segments;
      m.vertices.push_back(center + (u * (rho * std::cos(th)) + v * (rho * std::sin(th))));
    }
  }
  auto id = [&](int k, int j) {
    return static_cast<std::uint32_t>(1 + (k - 1) * segments + (j % segments));
  };
  for (int j = 0; j < segments; ++j)
    m.faces.push_back({0, id(1, j), id(1, j + 1)});
  for (int k = 2; k <= rings; ++k)
    for (int j = 0; j < segments; ++j)
      quad(m, id(k - 1, j), id(k, j), id(k, j + 1), id(k - 1, j + 1), false);
  m.finalize();
  return m;
}

TriangleMesh make_cylinder_shell(const Vec3& center, const Vec3& axis, double radius, double z_min,
                                 double z_max, int segments, int layers, bool inward_normals) {
  const char* fn = "make_cylinder_shell";
  point_arg(fn, "center", center);
  const Vec3 a = unit_arg(fn, "axis", axis);
  positive_arg(fn, "radius", radius);
  if (!std::isfinite(z_min) || !std::isfinite(z_max) || !(z_max > z_min))
    bad(fn, "z_max must be greater than z_min, both finite");
  count_arg(fn, "segments", segments, 3);
  count_arg(fn, "layers", layers, 1);
  const Vec3 u = any_perpendicular(a), v = cross(a, u); // (a, u, v) right-handed: v x a = u
  TriangleMesh m;
  for (int k = 0; k <= layers; ++k) {
    const Vec3 c = center + a * (z_min + (z_max - z_min) * k / layers);
    for (int j = 0; j < segments; ++j) {
      const double th = 2.0 * std::numbers::pi * j / segments;
      m.vertices.push_back(c + (u * (radius * std::cos(th)) + v * (radius * std::sin(th))));
    }
  }
  auto id = [&](int j, int k) { return static_cast<std::uint32_t>(k * segments + (j % segments)); };
  // (p(j+1) - p(j)) x axis points radially outwards (tangent x axis = radial for (a, u, v)).
  for (int k = 0; k < layers; ++k)
    for (int j = 0; j < segments; ++j)
      quad(m, id(j, k), id(j + 1, k), id(j + 1, k + 1), id(j, k + 1), inward_normals);
  m.finalize();
  return m;
}

TriangleMesh make_box(const Vec3& lo, const Vec3& hi, bool inward, int divisions) {
  const char* fn = "make_box";
  point_arg(fn, "lo", lo);
  point_arg(fn, "hi", hi);
  if (!(hi.x > lo.x && hi.y > lo.y && hi.z > lo.z)) bad(fn, "hi must exceed lo in x, y and z");
  count_arg(fn, "divisions", divisions, 1);
  const int nd = divisions;
  // One coordinate list per axis, shared by the sides, so the seams coincide exactly.
  std::array<std::vector<double>, 3> coord;
  for (int ax = 0; ax < 3; ++ax)
    for (int i = 0; i <= nd; ++i)
      coord[ax].push_back(i == nd ? component(hi, ax)
                                  : component(lo, ax) +
                                        (component(hi, ax) - component(lo, ax)) * i / nd);
  TriangleMesh m;
  for (int ax = 0; ax < 3; ++ax)
    for (int side = 0; side < 2; ++side) {
      // (e_b, e_c, e_a) right-handed: quads counter-clockwise in (b, c) face +e_a.
      const int b = (ax + 1) % 3, c = (ax + 2) % 3;
      const auto base = static_cast<std::uint32_t>(m.vertices.size());
      for (int j = 0; j <= nd; ++j)
        for (int i = 0; i <= nd; ++i) {
          Vec3 p;
          set_component(p, ax, side ? component(hi, ax) : component(lo, ax));
          set_component(p, b, coord[b][i]);
          set_component(p, c, coord[c][j]);
          m.vertices.push_back(p);
        }
      auto id = [&](int i, int j) { return base + static_cast<std::uint32_t>(j * (nd + 1) + i); };
      const bool flip = (side == 0) != inward; // outward: -e_a on the low side
      for (int j = 0; j < nd; ++j)
        for (int i = 0; i < nd; ++i)
          quad(m, id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1), flip);
    }
  m.finalize();
  return m;
}

// ---------------------------------------------------------------------------------------------
// Contacts
// ---------------------------------------------------------------------------------------------

TrianglePoint closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b,
                                        const Vec3& c) {
  // Ericson 2005, 5.1.5 (ClosestPtPointTriangle): the Voronoi regions are told by the signs of
  // dot products and of the barycentric numerators va, vb, vc, vertex regions first.
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {a, MeshFeature::vertex0};
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0.0 && d4 <= d3) return {b, MeshFeature::vertex1};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return {a + ab * (d1 / (d1 - d3)), MeshFeature::edge0};
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0.0 && d5 <= d6) return {c, MeshFeature::vertex2};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return {a + ac * (d2 / (d2 - d6)), MeshFeature::edge2};
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
    return {b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))), MeshFeature::edge1};
  const double denom = 1.0 / (va + vb + vc);
  return {a + ab * (vb * denom) + ac * (vc * denom), MeshFeature::face};
}

namespace {

MeshFeature edge_of(int k) {
  return static_cast<MeshFeature>(1 + k);
}
MeshFeature vertex_of(int k) {
  return static_cast<MeshFeature>(4 + k);
}

TrianglePoint classify(const TriangleMesh& m, std::uint32_t f, const Vec3& x) {
  const auto& t = m.faces[f];
  return closest_point_on_triangle(x, m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]);
}

/// Rule 3: every face of edge e has its closest point on the closed edge.
bool edge_is_local_minimum(const TriangleMesh& m, std::uint32_t e, const Vec3& x) {
  for (std::uint32_t h = m.edge_face_start[e]; h < m.edge_face_start[e + 1]; ++h) {
    const std::uint32_t g = m.edge_faces[h];
    const auto& fe = m.face_edges[g];
    const int k = fe[0] == e ? 0 : (fe[1] == e ? 1 : 2);
    const MeshFeature got = classify(m, g, x).feature;
    if (got != edge_of(k) && got != vertex_of(k) && got != vertex_of((k + 1) % 3)) return false;
  }
  return true;
}

/// Rule 4: every face around vertex v reports v.
bool vertex_is_local_minimum(const TriangleMesh& m, std::uint32_t v, const Vec3& x) {
  for (std::uint32_t h = m.vertex_face_start[v]; h < m.vertex_face_start[v + 1]; ++h) {
    const std::uint32_t g = m.vertex_faces[h];
    if (classify(m, g, x).feature != vertex_of(local_vertex(m.faces[g], v))) return false;
  }
  return true;
}

/// Contact with a point q of an edge or vertex feature whose side is told by `pseudo` (zero:
/// two-sided). Returns false when out of reach or behind an oriented feature.
bool point_contact(const Vec3& x, double r, const Vec3& q, bool oriented, const Vec3& pseudo,
                   const Vec3& fallback_normal, MeshContact& c) {
  const Vec3 w = q - x;
  const double d2 = norm2(w);
  if (d2 >= r * r) return false;
  if (oriented && dot(w, pseudo) > 0.0) return false; // (x - q) . N < 0: behind the surface
  const double d = std::sqrt(d2);
  c.delta = r - d;
  c.n = d > 0.0 ? w * (1.0 / d) : -(oriented ? pseudo : fallback_normal);
  c.point = q;
  return true;
}

} // namespace

std::size_t resolve_mesh_contacts(const TriangleMesh& mesh, const Vec3& x, double r,
                                  const std::uint32_t* candidates, std::size_t n_candidates,
                                  MeshContact* out, std::size_t max_out,
                                  const MeshContactOptions& options) {
  DEMCAL_ASSERT(mesh.finalized(), "mesh contacts need a finalized mesh");
  if (!is_finite(x) || !std::isfinite(r) || !(r > 0.0)) return 0;
  SmallVec<MeshContact, 16> found;
  SmallVec<std::uint32_t, 32> seen_edges, seen_vertices;
  auto seen = [](const auto& list, std::uint32_t id) {
    return std::find(list.begin(), list.end(), id) != list.end();
  };
  for (std::size_t i = 0; i < n_candidates; ++i) {
    const std::uint32_t f = candidates[i];
    const auto& t = mesh.faces[f];
    const Vec3& nf = mesh.normals[f];
    const Vec3& a = mesh.vertices[t[0]];
    const double s = dot(x - a, nf); // signed distance to the face's plane
    if (s >= r || s <= -r) continue; // the whole face is out of reach
    const TrianglePoint cp =
        closest_point_on_triangle(x, a, mesh.vertices[t[1]], mesh.vertices[t[2]]);
    if (norm2(cp.point - x) >= r * r) continue;
    MeshContact c;
    if (cp.feature == MeshFeature::face) {
      // Rule 2: the analytic plane's expressions, one-sided.
      if (s < 0.0) continue;
      c.delta = r - s;
      c.n = -nf;
      c.point = x - nf * s;
      c.face = f;
      c.feature = MeshFeature::face;
      c.feature_id = mesh.face_feature(f);
      found.push_back(c);
    } else if (is_edge(cp.feature)) {
      const std::uint32_t e = mesh.face_edges[f][local_index(cp.feature)];
      if (seen(seen_edges, e)) continue;
      seen_edges.push_back(e);
      if (!edge_is_local_minimum(mesh, e, x)) continue;
      // Canonical segment v_low -> v_high: the same point whichever face reported the edge.
      const Vec3& p0 = mesh.vertices[mesh.edges[e][0]];
      const Vec3 ev = mesh.vertices[mesh.edges[e][1]] - p0;
      const double tt = std::clamp(dot(x - p0, ev) / norm2(ev), 0.0, 1.0);
      const std::uint32_t g = mesh.edge_faces[mesh.edge_face_start[e]];
      if (!point_contact(x, r, p0 + ev * tt, mesh.edge_oriented[e] != 0, mesh.edge_normals[e],
                         mesh.normals[g], c))
        continue;
      const auto& ge = mesh.face_edges[g];
      c.face = g;
      c.feature = edge_of(ge[0] == e ? 0 : (ge[1] == e ? 1 : 2));
      c.feature_id = mesh.edge_feature(e);
      found.push_back(c);
    } else {
      const std::uint32_t v = t[local_index(cp.feature)];
      if (seen(seen_vertices, v)) continue;
      seen_vertices.push_back(v);
      if (!vertex_is_local_minimum(mesh, v, x)) continue;
      const std::uint32_t g = mesh.vertex_faces[mesh.vertex_face_start[v]];
      if (!point_contact(x, r, mesh.vertices[v], mesh.vertex_oriented[v] != 0,
                         mesh.vertex_normals[v], mesh.normals[g], c))
        continue;
      c.face = g;
      c.feature = vertex_of(local_vertex(mesh.faces[g], v));
      c.feature_id = mesh.vertex_feature(v);
      found.push_back(c);
    }
  }

  // Rule 5: deepest first; a contact within merge_angle of a kept one is the same contact.
  std::sort(found.begin(), found.end(), [](const MeshContact& p, const MeshContact& q) {
    return p.delta != q.delta ? p.delta > q.delta : p.feature_id < q.feature_id;
  });
  const double cos_merge = std::cos(std::max(options.merge_angle, 1e-6));
  std::size_t kept = 0;
  for (std::size_t i = 0; i < found.size(); ++i) {
    bool same = false;
    for (std::size_t k = 0; k < kept && !same; ++k)
      same = dot(found[k].n, found[i].n) >= cos_merge;
    if (!same) found[kept++] = found[i];
  }
  found.resize_down(kept);
  std::sort(found.begin(), found.end(),
            [](const MeshContact& p, const MeshContact& q) { return p.feature_id < q.feature_id; });
  std::copy_n(found.begin(), std::min(kept, max_out), out);
  return kept;
}

std::size_t mesh_contacts_brute_force(const TriangleMesh& mesh, const Vec3& x, double r,
                                      MeshContact* out, std::size_t max_out,
                                      const MeshContactOptions& options) {
  std::vector<std::uint32_t> all(mesh.faces.size());
  for (std::size_t f = 0; f < all.size(); ++f)
    all[f] = static_cast<std::uint32_t>(f);
  return resolve_mesh_contacts(mesh, x, r, all.data(), all.size(), out, max_out, options);
}

// ---------------------------------------------------------------------------------------------
// MeshGrid
// ---------------------------------------------------------------------------------------------

MeshGrid::MeshGrid(TriangleMesh mesh, double cell_size, MeshContactOptions options)
    : mesh_(std::move(mesh)), options_(options) {
  if (!std::isfinite(options_.merge_angle) || options_.merge_angle < 0.0)
    throw InputError("mesh contact: merge_angle must be finite and >= 0 rad, got " +
                     fmt_g(options_.merge_angle, 6));
  if (!std::isfinite(cell_size))
    throw InputError("mesh grid: the cell size must be finite, got " + fmt_g(cell_size, 6));
  mesh_.finalize(mesh_.cleanup.weld_tolerance);
  const std::size_t nf = mesh_.faces.size();

  const Box b = bounds(mesh_.vertices);
  const double diag = norm(b.hi - b.lo); // > 0: there is a non-degenerate face
  // Padding of every face box, and of the grid: round-off in the query box of a sphere that just
  // touches a face must not move the box off the face's box.
  pad_ = 1e-9 * diag;
  lo_ = b.lo - Vec3{pad_, pad_, pad_};
  hi_ = b.hi + Vec3{pad_, pad_, pad_};
  const Vec3 ext = hi_ - lo_;
  const double max_ext = max_abs(ext);

  double h = cell_size;
  if (!(h > 0.0)) {
    double sum = 0.0;
    for (const auto& e : mesh_.edges)
      sum += norm(mesh_.vertices[e[1]] - mesh_.vertices[e[0]]);
    h = sum / static_cast<double>(mesh_.edges.size());
  }
  h = std::max(h, max_ext * 0x1p-20); // at most 2^20 cells per axis: the products stay finite
  const double max_cells = std::min(std::max(4096.0, 64.0 * static_cast<double>(nf)), 0x1p24);
  const double max_entries = 64.0 * static_cast<double>(nf) + 4096.0;
  for (;;) {
    double total = 1.0;
    for (int ax = 0; ax < 3; ++ax) {
      const double n = std::max(1.0, std::ceil(component(ext, ax) / h));
      dims_[ax] = static_cast<std::uint32_t>(n);
      total *= n;
    }
    if (total > max_cells) {
      h *= std::max(1.01, std::cbrt(total / max_cells));
      continue;
    }
    cell_ = h;
    inv_cell_ = 1.0 / h;
    double entries = 0.0;
    for (std::size_t f = 0; f < nf; ++f) {
      const auto& t = mesh_.faces[f];
      const Vec3 flo = vmin(vmin(mesh_.vertices[t[0]], mesh_.vertices[t[1]]), mesh_.vertices[t[2]]);
      const Vec3 fhi = vmax(vmax(mesh_.vertices[t[0]], mesh_.vertices[t[1]]), mesh_.vertices[t[2]]);
      Range rg{};
      cell_range(flo - Vec3{pad_, pad_, pad_}, fhi + Vec3{pad_, pad_, pad_}, rg);
      entries += static_cast<double>(rg.hi[0] - rg.lo[0] + 1) * (rg.hi[1] - rg.lo[1] + 1) *
                 (rg.hi[2] - rg.lo[2] + 1);
    }
    if (entries > max_entries) {
      h *= 1.5;
      continue;
    }
    break;
  }

  const std::size_t ncell = static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2];
  cell_start_.assign(ncell + 1, 0);
  std::vector<Range> ranges(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    const auto& t = mesh_.faces[f];
    const Vec3 flo = vmin(vmin(mesh_.vertices[t[0]], mesh_.vertices[t[1]]), mesh_.vertices[t[2]]);
    const Vec3 fhi = vmax(vmax(mesh_.vertices[t[0]], mesh_.vertices[t[1]]), mesh_.vertices[t[2]]);
    cell_range(flo - Vec3{pad_, pad_, pad_}, fhi + Vec3{pad_, pad_, pad_}, ranges[f]);
  }
  auto cell_id = [&](std::uint32_t i, std::uint32_t j, std::uint32_t k) {
    return (static_cast<std::size_t>(k) * dims_[1] + j) * dims_[0] + i;
  };
  for (std::size_t f = 0; f < nf; ++f) {
    const Range& rg = ranges[f];
    for (std::uint32_t k = rg.lo[2]; k <= rg.hi[2]; ++k)
      for (std::uint32_t j = rg.lo[1]; j <= rg.hi[1]; ++j)
        for (std::uint32_t i = rg.lo[0]; i <= rg.hi[0]; ++i)
          ++cell_start_[cell_id(i, j, k) + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c)
    cell_start_[c + 1] += cell_start_[c];
  cell_faces_.assign(cell_start_[ncell], 0);
  std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  face_first_cell_.resize(nf);
  for (std::size_t f = 0; f < nf; ++f) // ascending faces in every cell
    face_first_cell_[f] = {ranges[f].lo[0], ranges[f].lo[1], ranges[f].lo[2]};
  for (std::size_t f = 0; f < nf; ++f) {
    const Range& rg = ranges[f];
    for (std::uint32_t k = rg.lo[2]; k <= rg.hi[2]; ++k)
      for (std::uint32_t j = rg.lo[1]; j <= rg.hi[1]; ++j)
        for (std::uint32_t i = rg.lo[0]; i <= rg.hi[0]; ++i)
          cell_faces_[fill[cell_id(i, j, k)]++] = static_cast<std::uint32_t>(f);
  }
}

std::uint32_t MeshGrid::cell_coord(double v, int axis) const {
  // Monotone in v (rounding of a difference and of a product by a positive constant is
  // monotone), and clamped: overlapping intervals always share a cell.
  const double t = (v - component(lo_, axis)) * inv_cell_;
  if (!(t > 0.0)) return 0;
  const double top = static_cast<double>(dims_[axis] - 1);
  return t >= top ? dims_[axis] - 1 : static_cast<std::uint32_t>(t);
}

bool MeshGrid::cell_range(const Vec3& lo, const Vec3& hi, Range& out) const {
  if (hi.x < lo_.x || hi.y < lo_.y || hi.z < lo_.z || lo.x > hi_.x || lo.y > hi_.y || lo.z > hi_.z)
    return false;
  for (int ax = 0; ax < 3; ++ax) {
    out.lo[ax] = cell_coord(component(lo, ax), ax);
    out.hi[ax] = cell_coord(component(hi, ax), ax);
  }
  return true;
}

template <class Visit>
void MeshGrid::for_each_candidate(const Vec3& x_body, double reach, Visit&& visit) const {
  // The sphere's box, widened by the face padding and by the round-off of x +- reach.
  const double m = reach * (1.0 + 1e-12) + pad_ + 1e-15 * max_abs(x_body);
  Range rg{};
  if (!cell_range(x_body - Vec3{m, m, m}, x_body + Vec3{m, m, m}, rg)) return;
  // Each face is taken once, in the first visited cell of its own range (per axis the larger of
  // its first cell and the query's), so no sort or set is needed.
  for (std::uint32_t k = rg.lo[2]; k <= rg.hi[2]; ++k)
    for (std::uint32_t j = rg.lo[1]; j <= rg.hi[1]; ++j)
      for (std::uint32_t i = rg.lo[0]; i <= rg.hi[0]; ++i) {
        const std::size_t c = (static_cast<std::size_t>(k) * dims_[1] + j) * dims_[0] + i;
        for (std::uint32_t h = cell_start_[c]; h < cell_start_[c + 1]; ++h) {
          const std::uint32_t f = cell_faces_[h];
          const auto& first = face_first_cell_[f];
          if (std::max(first[0], rg.lo[0]) == i && std::max(first[1], rg.lo[1]) == j &&
              std::max(first[2], rg.lo[2]) == k)
            visit(f);
        }
      }
}

std::size_t MeshGrid::contacts(const Vec3& x_body, double r, MeshContact* out,
                               std::size_t max_out) const {
  if (!is_finite(x_body) || !std::isfinite(r) || !(r > 0.0)) return 0;
  // The order of the candidates does not matter: resolve_mesh_contacts decides every feature
  // canonically and sorts its output.
  SmallVec<std::uint32_t, 128> cand;
  for_each_candidate(x_body, r, [&](std::uint32_t f) { cand.push_back(f); });
  const std::size_t n = cand.size();
  if (n == 0) return 0; // most particles: nowhere near the mesh
  return resolve_mesh_contacts(mesh_, x_body, r, cand.data(), n, out, max_out, options_);
}

std::size_t MeshGrid::contacts_among(const Vec3& x_body, double r, const std::uint32_t* candidates,
                                     std::size_t n_candidates, MeshContact* out,
                                     std::size_t max_out) const {
  if (n_candidates == 0) return 0;
  return resolve_mesh_contacts(mesh_, x_body, r, candidates, n_candidates, out, max_out, options_);
}

std::size_t MeshGrid::near_faces(const Vec3& x_body, double reach,
                                 std::vector<std::uint32_t>& out) const {
  if (!is_finite(x_body) || !std::isfinite(reach) || !(reach > 0.0)) return 0;
  const std::size_t before = out.size();
  const double reach2 = reach * reach;
  for_each_candidate(x_body, reach, [&](std::uint32_t f) {
    const auto& t = mesh_.faces[f];
    const Vec3& a = mesh_.vertices[t[0]];
    const double sd = dot(x_body - a, mesh_.normals[f]);
    if (sd >= reach || sd <= -reach) return;
    const TrianglePoint cp =
        closest_point_on_triangle(x_body, a, mesh_.vertices[t[1]], mesh_.vertices[t[2]]);
    if (norm2(cp.point - x_body) < reach2) out.push_back(f);
  });
  return out.size() - before;
}

void MeshGrid::faces_near(const Vec3& lo, const Vec3& hi, std::vector<std::uint32_t>& out) const {
  out.clear();
  Range rg{};
  if (!is_finite(lo) || !is_finite(hi) ||
      !cell_range(lo - Vec3{pad_, pad_, pad_}, hi + Vec3{pad_, pad_, pad_}, rg))
    return;
  for (std::uint32_t k = rg.lo[2]; k <= rg.hi[2]; ++k)
    for (std::uint32_t j = rg.lo[1]; j <= rg.hi[1]; ++j)
      for (std::uint32_t i = rg.lo[0]; i <= rg.hi[0]; ++i) {
        const std::size_t c = (static_cast<std::size_t>(k) * dims_[1] + j) * dims_[0] + i;
        out.insert(out.end(), cell_faces_.begin() + cell_start_[c],
                   cell_faces_.begin() + cell_start_[c + 1]);
      }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
}

// ---------------------------------------------------------------------------------------------
// RigidPose
// ---------------------------------------------------------------------------------------------

RigidPose::RigidPose(const Vec3& origin0, const Vec3& origin, const Vec3& axis, double angle,
                     const Vec3& velocity, double angular_velocity)
    : origin0_(origin0), origin_(origin), angle_(angle), velocity_(velocity),
      omega_(angular_velocity) {
  // A unit axis is used as given, so that points match Wall::place bit for bit.
  const double a2 = norm2(axis);
  if (a2 == 1.0)
    axis_ = axis;
  else if (a2 > 0.0 && std::isfinite(a2))
    axis_ = normalized(axis);
  else {
    DEMCAL_ASSERT(angle == 0.0 && angular_velocity == 0.0, "rotation about a zero axis");
    axis_ = {0.0, 0.0, 1.0};
  }
  cos_ = std::cos(angle);
  sin_ = std::sin(angle);
}

RigidPose RigidPose::at(const Motion& motion, double t) {
  const double ta = motion.active_time(t);
  const bool active = motion.active(t);
  return RigidPose(motion.origin, motion.origin + motion.offset + motion.velocity * ta, motion.axis,
                   motion.angle0 + motion.angular_velocity * ta, active ? motion.velocity : Vec3{},
                   active ? motion.angular_velocity : 0.0);
}

Vec3 RigidPose::rotate_fwd(const Vec3& v) const {
  // rotate() of vec3.hpp with cos and sin cached: v c + (k x v) s + k (k . v)(1 - c).
  return v * cos_ + cross(axis_, v) * sin_ + axis_ * (dot(axis_, v) * (1.0 - cos_));
}
Vec3 RigidPose::rotate_inv(const Vec3& v) const {
  // The transpose: the same with -theta (cos even, sin odd).
  return v * cos_ - cross(axis_, v) * sin_ + axis_ * (dot(axis_, v) * (1.0 - cos_));
}
Vec3 RigidPose::to_body(const Vec3& x_world) const {
  return origin0_ + rotate_inv(x_world - origin_);
}
Vec3 RigidPose::to_world(const Vec3& x_body) const {
  return origin_ + rotate_fwd(x_body - origin0_);
}
Vec3 RigidPose::dir_to_world(const Vec3& d_body) const {
  return rotate_fwd(d_body);
}
Vec3 RigidPose::dir_to_body(const Vec3& d_world) const {
  return rotate_inv(d_world);
}
MeshContact RigidPose::to_world(const MeshContact& c) const {
  MeshContact w = c;
  w.n = rotate_fwd(c.n);
  w.point = to_world(c.point);
  return w;
}
Vec3 RigidPose::surface_velocity(const Vec3& p_world) const {
  return velocity_ + cross(axis_ * omega_, p_world - origin_);
}

} // namespace demcal::engine
