#pragma once
// Triangle-mesh walls: the geometry layer (docs/mesh.md).
//  - TriangleMesh: vertices and right-handed faces plus the topology derived by finalize()
//    (welded vertices, unit face normals, unique edges, edge->faces and vertex->faces,
//    pseudo-normals).
//  - STL import (ASCII and binary, auto-detected) and export, with validation: unreadable,
//    truncated, empty, non-finite, degenerate, inconsistently wound or inverted files are
//    demcal::InputError (exit status 2) naming the file and what is wrong.
//  - Procedural meshes (rectangle, disc, cylinder shell, box) whose normals point to the side where
//    the particles live.
//  - Sphere-mesh contact detection with feature classification (face, edge, vertex) and a dedupe
//    rule that neither double-counts a contact at shared edges and vertices nor misses one.
//  - MeshGrid: a uniform grid over the mesh in its body (reference) frame. Particles are moved into
//    the body frame with RigidPose::to_body, so a moving mesh is never re-binned and never misses a
//    particle, whatever the cell size.
// Everything is in the mesh's body frame (the configuration at t = 0), in metres.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "demcal/engine/vec3.hpp"
#include "demcal/engine/walls.hpp"

namespace demcal::engine {

/// Default weld tolerance of finalize() and read_stl(), relative to the bounding-box diagonal.
/// STL stores every facet's corners separately in float32 (about 6e-8 relative precision), so
/// copies of one corner may differ by an ulp; 1e-6 of the part's size merges them and nothing a DEM
/// particle could resolve (1 um on a 1 m part).
inline constexpr double kDefaultWeldTolerance = 1e-6;

/// A face is degenerate (zero area) when its height over its longest edge is below this ratio:
/// its normal, a cross product of two edges, would then carry a relative error above ~1e-6.
inline constexpr double kDegenerateHeightRatio = 1e-10;

/// What finalize() changed in the face and vertex lists, and what it found in the topology.
struct MeshCleanup {
  double weld_tolerance = kDefaultWeldTolerance; // relative tolerance used
  std::size_t input_vertices = 0;
  std::size_t input_faces = 0;
  std::size_t welded_vertices = 0;    // vertices merged into an earlier coincident one
  std::size_t unused_vertices = 0;    // vertices no face references (dropped)
  std::size_t degenerate_faces = 0;   // zero-area faces dropped (after welding)
  std::size_t duplicate_faces = 0;    // repeated faces (same vertices, same winding) dropped
  std::size_t boundary_edges = 0;     // edges with one face
  std::size_t nonmanifold_edges = 0;  // edges with three or more faces
  std::size_t inconsistent_edges = 0; // two-face edges traversed in the same direction by both
  std::uint32_t inconsistent_face_a = 0, inconsistent_face_b = 0; // the first such pair (message)
};

/// Local feature of a triangle (v0, v1, v2): its interior, edge k = (v_k, v_(k+1) mod 3) or
/// vertex k.
enum class MeshFeature : std::uint8_t { face = 0, edge0, edge1, edge2, vertex0, vertex1, vertex2 };

inline bool is_edge(MeshFeature f) {
  return f >= MeshFeature::edge0 && f <= MeshFeature::edge2;
}
inline bool is_vertex(MeshFeature f) {
  return f >= MeshFeature::vertex0;
}
/// Local index (0..2) of an edge or vertex feature.
inline int local_index(MeshFeature f) {
  return is_vertex(f) ? static_cast<int>(f) - 4 : static_cast<int>(f) - 1;
}

struct TriangleMesh {
  std::vector<Vec3> vertices;
  /// Vertex indices; the face normal follows the right-hand rule over (v0, v1, v2) and points to
  /// the side where particles live.
  std::vector<std::array<std::uint32_t, 3>> faces;

  // ---- Derived by finalize(); stale after editing vertices or faces (call finalize() again). ----
  std::vector<Vec3> normals;                            // unit face normals
  std::vector<std::array<std::uint32_t, 3>> face_edges; // global id of local edge k of each face
  std::vector<std::array<std::uint32_t, 2>> edges;      // endpoints, edges[e][0] < edges[e][1]
  std::vector<std::uint32_t> edge_face_start;   // CSR: faces of edge e are edge_faces[start[e]..
  std::vector<std::uint32_t> edge_faces;        //      start[e+1]), ascending
  std::vector<std::uint32_t> vertex_face_start; // CSR: faces around vertex v, ascending
  std::vector<std::uint32_t> vertex_faces;
  /// Unit pseudo-normals (Baerentzen and Aanaes, IEEE TVCG 11(3), 2005) of the oriented features:
  /// an edge with exactly two consistently wound faces a, b has n_a + n_b; a vertex whose faces
  /// form one fan of such edges has the angle-weighted sum of its face normals. The sign of (x - q)
  /// . pseudo-normal tells on which side of the surface x lies when q, on that feature, is its
  /// closest point. Features that are not oriented (boundary, non-manifold) get zero.
  std::vector<Vec3> edge_normals;
  std::vector<Vec3> vertex_normals;
  std::vector<std::uint8_t> edge_oriented;   // 1 when edge_normals[e] is defined
  std::vector<std::uint8_t> vertex_oriented; // 1 when vertex_normals[v] is defined
  MeshCleanup cleanup;

  /// Welds vertices closer than weld_tolerance x (bounding-box diagonal) into the first of them
  /// (0, or below 1e-15: exact coincidence only), drops degenerate and duplicate faces and unused
  /// vertices (the order of what remains is kept), then builds the derived topology. Idempotent.
  /// Throws InputError when a coordinate is not finite or no face is left; InvariantError when a
  /// face references a vertex out of range.
  void finalize(double weld_tolerance = kDefaultWeldTolerance);
  /// True when the derived data matches the current vertex and face counts.
  bool finalized() const;

  /// Appends another mesh's vertices and faces (indices shifted); clears the derived data.
  void append(const TriangleMesh& other);
  /// Reverses every face's winding (the normals flip); clears the derived data.
  void flip();

  // ---- Feature ids, unique over the mesh: faces [0, F), edges [F, F+E), vertices [F+E, ...). ----
  std::uint64_t face_feature(std::uint32_t f) const { return f; }
  std::uint64_t edge_feature(std::uint32_t e) const { return faces.size() + e; }
  std::uint64_t vertex_feature(std::uint32_t v) const { return faces.size() + edges.size() + v; }
  /// Whether the closures of two features (face, edge or vertex ids) share a vertex. Use it to
  /// carry a contact's tangential history when the sphere moves onto a neighbouring feature (from
  /// one triangle of a flat patch to the next) instead of restarting it.
  bool features_touch(std::uint64_t a, std::uint64_t b) const;
};

/// Signed volume enclosed by the faces, (1/6) sum_f (a - o) . ((b - o) x (c - o)) with o the
/// vertex centroid (divergence theorem; o reduces round-off and cancels for a closed mesh).
/// Positive for a closed mesh whose normals point outwards.
double signed_volume(const TriangleMesh& mesh);

/// Closed: every edge has exactly two faces that traverse it in opposite directions (a
/// consistently oriented 2-manifold without boundary). Requires a finalized mesh.
bool is_closed(const TriangleMesh& mesh);

/// Where the particles are relative to a closed mesh: outside a solid body (normals outward,
/// positive volume) or inside a closed container (normals inward, negative volume).
enum class MeshSide { outside, inside };

/// Throws InputError, naming `source`, when a finalized mesh cannot be a one-sided wall: two faces
/// wound against each other across an edge ("inconsistent winding"), or a closed mesh whose signed
/// volume has the wrong sign for `side` ("inverted").
void validate_orientation(const TriangleMesh& mesh, const std::string& source, MeshSide side);

// ------------------------------------------------------------------------------------------
// STL
// ------------------------------------------------------------------------------------------

struct StlOptions {
  double scale = 1.0; // multiplies every coordinate: 1e-3 for a file in millimetres (demcal: m)
  double weld_tolerance = kDefaultWeldTolerance; // relative to the bounding-box diagonal
  bool flip = false; // reverse the winding after the checks (a CAD solid used as a container)
  MeshSide side = MeshSide::outside; // expected sign of the volume if the mesh is closed
  bool reject_degenerate = false;    // zero-area facets: an error instead of dropped and counted
};

enum class StlFormat { ascii, binary };

struct StlReport {
  StlFormat format = StlFormat::ascii;
  std::string name;          // ASCII solid name or the binary header (trailing blanks trimmed)
  std::size_t triangles = 0; // facets in the file
  std::size_t normals_checked = 0;     // facets with a usable stored normal
  std::size_t normals_disagreeing = 0; // of those, pointing against the vertex winding
  MeshCleanup cleanup;
  bool closed = false;
  double volume = 0.0; // signed volume after scale and flip [m^3]
};

/// Reads an ASCII ("solid ... facet normal ... outer loop vertex ...") or binary (80-byte header,
/// uint32 count, 50-byte records) STL. The format is told by the size: a file of exactly
/// 84 + 50 n bytes with n in its count field is binary even if its header starts with "solid";
/// otherwise a file starting with "solid" is parsed as ASCII. The vertex winding (right-hand
/// rule) is authoritative; stored normals are only checked against it. Errors (InputError, with
/// the path): unreadable, empty, truncated or malformed, no triangles, non-finite coordinates,
/// only degenerate triangles (or any, with reject_degenerate), most stored normals against the
/// winding ("inverted or inconsistent winding"), faces wound against each other across an edge,
/// a closed mesh with the wrong volume sign for options.side ("inverted").
TriangleMesh read_stl(const std::string& path, const StlOptions& options = {},
                      StlReport* report = nullptr);

/// Writes every face with its winding normal; coordinates in shortest round-trip form, so an ASCII
/// file reads back bit for bit. Throws InputError when the file cannot be written.
void write_stl_ascii(const TriangleMesh& mesh, const std::string& path,
                     const std::string& name = "demcal");
/// Binary STL (float32: about 7 significant digits). The header starts with "demcal", never with
/// "solid", so that naive readers do not mistake it for ASCII.
void write_stl_binary(const TriangleMesh& mesh, const std::string& path,
                      const std::string& name = "demcal");

// ------------------------------------------------------------------------------------------
// Procedural meshes (finalized; invalid arguments are InputError naming the function)
// ------------------------------------------------------------------------------------------

/// Rectangle of size_u x size_v centred at `center` in the plane of `normal`; u is u_dir made
/// orthogonal to the normal, v = normal x u. nu x nv cells, two triangles each, normal = +normal.
TriangleMesh make_rectangle(const Vec3& center, const Vec3& normal, const Vec3& u_dir,
                            double size_u, double size_v, int nu, int nv);
/// Polygonal disc (vertices on the circle: inscribed) with `segments` sectors and `rings`
/// concentric rings, facing +normal (one-sided, unlike the analytic disc wall).
TriangleMesh make_disc(const Vec3& center, const Vec3& normal, double radius, int segments,
                       int rings);
/// Cylinder shell (no caps) around `axis` through `center`, z in [z_min, z_max] measured along the
/// axis from the centre; inward_normals for the inner wall of a vessel (particles inside). The
/// angular phase depends only on the axis line (not its sign), so make_disc caps with the same
/// segments weld onto its rims.
TriangleMesh make_cylinder_shell(const Vec3& center, const Vec3& axis, double radius, double z_min,
                                 double z_max, int segments, int layers, bool inward_normals);
/// Axis-aligned closed box [lo, hi], each side split into divisions x divisions cells. Normals
/// outward (a solid: particles outside), or inward (a container: particles inside).
TriangleMesh make_box(const Vec3& lo, const Vec3& hi, bool inward, int divisions = 1);

// ------------------------------------------------------------------------------------------
// Sphere-mesh contact
// ------------------------------------------------------------------------------------------

struct TrianglePoint {
  Vec3 point;
  MeshFeature feature;
};

/// Closest point of triangle (a, b, c) to p and the Voronoi region it lies in (Ericson, Real-Time
/// Collision Detection, 2005, section 5.1.5): vertex regions are tested first, then edge
/// regions, then the interior. Points on a region boundary go to the lower-dimensional feature.
TrianglePoint closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

/// One contact of a sphere with a mesh, in the mesh's body frame.
struct MeshContact {
  double delta = 0.0;                      // overlap r - distance [m], > 0
  Vec3 n{};                                // unit normal from the sphere centre towards the mesh
  Vec3 point{};                            // contact point on the mesh surface
  std::uint32_t face = 0;                  // the feature's lowest-numbered face
  MeshFeature feature = MeshFeature::face; // the feature, local to `face`
  std::uint64_t feature_id = 0; // unique over the mesh (TriangleMesh::*_feature), for histories
};

struct MeshContactOptions {
  /// Accepted contacts whose normals differ by less than this angle [rad] are one contact: the
  /// deepest is kept. Always at least 1e-6 rad, which merges the copies a flat triangulated patch
  /// gives for a sphere exactly over a shared edge or vertex. The default merges facets of a
  /// tessellated concave surface (the inner wall of a vessel), where two face contacts would
  /// otherwise double the force in a band along every edge, and keeps both contacts in a real
  /// groove; see docs/mesh.md for the choice.
  double merge_angle = 0.17453292519943295; // 10 degrees
};

/// Contacts of the sphere (x, r) with the faces `candidates` of a finalized mesh (no repeats, any
/// order: the result does not depend on it; faces farther than r may be included; every face
/// within r must be), resolved by the dedupe rule:
///  1. Per face f: the closest point q_f of x on f and its feature (closest_point_on_triangle).
///     Faces with |x - q_f| >= r give nothing.
///  2. Face feature: accepted iff x is on the front side, s = (x - v0) . n_f >= 0 (one-sided, as
///     the analytic plane): delta = r - s, n = -n_f, point = x - s n_f, exactly the plane's.
///  3. Edge e (reported by any of its faces): accepted iff every face of e has its closest point on
///     the closed edge (feature e or one of e's endpoints; in exact arithmetic each face then
///     reports e itself, i.e. q is a local minimum of the distance over all faces around it) and,
///     if e is oriented, (x - q) . pseudo-normal >= 0 (not from behind a concave edge; boundary
///     and non-manifold edges are two-sided, like the rim of a disc). The point is recomputed on
///     the canonical segment (v_low -> v_high) so that every face reporting e gives the same
///     contact.
///  4. Vertex v: accepted iff every face around v reports v, and, if v is oriented,
///     (x - v) . pseudo-normal >= 0.
///  5. Accepted contacts are taken deepest first (ties: lower feature id); one whose normal is
///     within merge_angle of an already kept one is the same contact and is dropped.
/// Consequences: over a flat patch exactly one contact, equal to the analytic plane's (the
/// neighbour's edge contact fails rule 3 because the face under x reports its interior; copies
/// over a shared edge or vertex are merged by rule 5); one edge (or vertex) contact on a convex
/// ridge (corner); one face contact per wall in a concave groove or corner sharper than
/// merge_angle. Writes the first min(n, max_out) contacts in ascending feature id and returns n.
std::size_t resolve_mesh_contacts(const TriangleMesh& mesh, const Vec3& x, double r,
                                  const std::uint32_t* candidates, std::size_t n_candidates,
                                  MeshContact* out, std::size_t max_out,
                                  const MeshContactOptions& options = {});

/// Reference: resolve_mesh_contacts over every face (O(faces); tests and tiny meshes).
std::size_t mesh_contacts_brute_force(const TriangleMesh& mesh, const Vec3& x, double r,
                                      MeshContact* out, std::size_t max_out,
                                      const MeshContactOptions& options = {});

/// Uniform grid over the mesh's bounding box in the body frame; each cell lists the faces whose
/// bounding box overlaps it. A query visits the cells overlapped by the sphere's box [x - r, x + r]
/// (clamped into the grid: the cell map is monotone, so two overlapping boxes always share a
/// cell, and a face within r of x always has its box overlapping the sphere's), so the result
/// equals mesh_contacts_brute_force for any cell size. Immutable after construction: contacts()
/// may be called from many threads.
class MeshGrid {
public:
  /// Takes a copy of the mesh and finalizes it (with its recorded weld tolerance). cell_size <= 0:
  /// the mean edge length; pass about the particle diameter when the particles are larger than
  /// the triangles. The cell is coarsened when the grid would exceed max(4096, 64 faces) cells or
  /// the face lists 64 entries per face (a tiny cell costs memory, never correctness).
  explicit MeshGrid(TriangleMesh mesh, double cell_size = 0.0, MeshContactOptions options = {});

  /// Contacts of the sphere (x_body, r), x_body in the body frame (RigidPose::to_body). Writes the
  /// first min(n, max_out) in ascending feature id and returns n. Non-finite input gives 0.
  std::size_t contacts(const Vec3& x_body, double r, MeshContact* out, std::size_t max_out) const;

  /// Contacts of the sphere (x_body, r) among the given candidate faces, which must include every
  /// face within r of x_body (a near list, below): the same result as contacts(), since the
  /// resolution decides every feature canonically whatever the candidates' order or surplus.
  std::size_t contacts_among(const Vec3& x_body, double r, const std::uint32_t* candidates,
                             std::size_t n_candidates, MeshContact* out, std::size_t max_out) const;

  /// Appends to out the faces whose closest point lies within `reach` of x_body (distance <
  /// reach), each once, and returns how many it appended. With reach = r + skin this is the
  /// sphere's near list: while x_body moves less than skin in the body frame, every face the
  /// sphere touches is on it (docs/mesh.md, "Near lists").
  std::size_t near_faces(const Vec3& x_body, double reach, std::vector<std::uint32_t>& out) const;

  /// Faces listed in the cells overlapped by the box [lo, hi] (ascending, no repeats): a superset
  /// of the faces that intersect the box.
  void faces_near(const Vec3& lo, const Vec3& hi, std::vector<std::uint32_t>& out) const;

  const TriangleMesh& mesh() const { return mesh_; }
  const MeshContactOptions& options() const { return options_; }
  double cell_size() const { return cell_; }
  std::array<std::uint32_t, 3> dims() const { return dims_; }
  Vec3 lower() const { return lo_; }
  Vec3 upper() const { return hi_; }
  std::size_t entries() const { return cell_faces_.size(); }

private:
  struct Range {
    std::uint32_t lo[3], hi[3];
  };
  std::uint32_t cell_coord(double v, int axis) const;
  bool cell_range(const Vec3& lo, const Vec3& hi, Range& out) const;
  /// Calls visit(face) once for every face listed in the cells overlapped by the box of a sphere
  /// (x_body, reach) (defined and used in mesh.cpp only).
  template <class Visit>
  void for_each_candidate(const Vec3& x_body, double reach, Visit&& visit) const;

  TriangleMesh mesh_;
  MeshContactOptions options_;
  Vec3 lo_{}, hi_{};
  double cell_ = 1.0, inv_cell_ = 1.0;
  double pad_ = 0.0;
  std::array<std::uint32_t, 3> dims_{1, 1, 1};
  std::vector<std::uint32_t> cell_start_; // CSR over cells, x fastest
  std::vector<std::uint32_t> cell_faces_;
  std::vector<std::array<std::uint32_t, 3>> face_first_cell_; // lowest cell of each face's range
};

// ------------------------------------------------------------------------------------------
// Rigid placement
// ------------------------------------------------------------------------------------------

/// Pose of a rigid mesh at time t under a Motion, with the same closed form as Wall::place:
///   x_world = origin(t) + R(theta) (x_body - origin0),   origin(t) = origin0 + offset + velocity
///   t_a, theta = angle0 + angular_velocity t_a about the unit axis through origin(t), t_a =
///   Motion::active_time.
/// R is Rodrigues' rotation (vec3.hpp rotate(), same expression, cos/sin cached), so a point gives
/// bit for bit what Wall::place gives for a unit axis.
class RigidPose {
public:
  RigidPose() = default;
  RigidPose(const Vec3& origin0, const Vec3& origin, const Vec3& axis, double angle,
            const Vec3& velocity = {}, double angular_velocity = 0.0);
  /// Pose and rigid velocity of a Motion at time t (velocity zero outside its active window, as
  /// Wall::surface_velocity). Throws InvariantError for a rotation about a zero axis.
  static RigidPose at(const Motion& motion, double t);

  Vec3 to_body(const Vec3& x_world) const;
  Vec3 to_world(const Vec3& x_body) const;
  Vec3 dir_to_world(const Vec3& d_body) const;
  Vec3 dir_to_body(const Vec3& d_world) const;
  /// A body-frame contact in world coordinates (point and normal rotated, overlap unchanged).
  MeshContact to_world(const MeshContact& c) const;
  /// Velocity of the mesh surface at a world point: velocity + omega axis x (p - origin(t)).
  Vec3 surface_velocity(const Vec3& p_world) const;
  /// Angular velocity vector (zero when the motion is inactive).
  Vec3 angular_velocity() const { return axis_ * omega_; }

  const Vec3& origin0() const { return origin0_; }
  const Vec3& origin() const { return origin_; }
  const Vec3& axis() const { return axis_; }
  double angle() const { return angle_; }
  const Vec3& velocity() const { return velocity_; }

private:
  Vec3 rotate_fwd(const Vec3& v) const;
  Vec3 rotate_inv(const Vec3& v) const;

  Vec3 origin0_{}, origin_{};
  Vec3 axis_{0.0, 0.0, 1.0};
  double angle_ = 0.0, cos_ = 1.0, sin_ = 0.0;
  Vec3 velocity_{};
  double omega_ = 0.0;
};

} // namespace demcal::engine
