#pragma once
// VTK XML snapshots that ParaView opens (docs/vtk.md):
//  - write_vtk_spheres: one point per sphere (contact element) with radius, id, body, velocity,
//    angular_velocity, material and the body axis, so a Glyph (sphere, scale by radius, factor 2)
//    shows the true shapes, both spheres of a pair at their true positions;
//  - write_vtk_bodies: one point per body at its centre of mass with orientation and mass;
//  - write_vtk_mesh / write_vtk_wall: the triangles of a mesh wall at its current pose, or a
//    tessellated patch of an analytic wall, with the unit face normal as cell data;
//  - VtkSeries: numbered snapshots plus ParaView collection files (.pvd) carrying the simulated
//    time of every snapshot, so a run opens as an animation.
// Files are VTK XML PolyData (.vtp, version 1.0, header_type UInt64). ASCII data are written in
// shortest round-trip form (17 significant digits at most: every double reads back bit for bit);
// "raw" puts the arrays into an appended, uncompressed, base64-free binary block in native byte
// order. VTK's ASCII reader stops at "nan" or "inf", so a file that holds a non-finite number is
// always written raw, whatever was asked (the numbers of a run that blew up stay readable).
// A file is written to PATH.tmp, closed and renamed onto PATH, so a reader never sees half a file.
// Errors writing it are demcal::InputError naming the path.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "demcal/engine/simulation.hpp"

namespace demcal::engine {

enum class VtkEncoding { ascii, raw };

/// A named data array of a VtkPolyData: `tuples x components` values, the real ones in `real`
/// (Float64) or the integer ones in `integer` (written as `type`).
struct VtkArray {
  enum class Type { float64, int64, uint32, int32, uint8 };
  std::string name;
  Type type = Type::float64;
  int components = 1;
  std::vector<double> real;          // Float64 values
  std::vector<std::int64_t> integer; // values of the integer types (range-checked on writing)

  std::size_t values() const { return type == Type::float64 ? real.size() : integer.size(); }
};

/// A PolyData piece: points, optionally one vertex cell per point (points then render without a
/// glyph), triangles, point and cell data (cells are the vertices, then the triangles, in VTK's
/// order), and the simulated time as the field data array TimeValue (read by ParaView when the
/// .vtp files are opened without the .pvd).
struct VtkPolyData {
  double time = 0.0;
  std::vector<Vec3> points;
  bool vertices = false;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<VtkArray> point_data;
  std::vector<VtkArray> cell_data;
};

/// Writes a VtkPolyData as a .vtp file. Arrays whose size is not tuples x components, triangles
/// referencing a missing point and integers out of their type's range are InvariantError; the
/// file not being writable is InputError naming the path.
void write_vtk_polydata(const VtkPolyData& data, const std::string& path,
                        VtkEncoding encoding = VtkEncoding::ascii);

/// One point per sphere, at its centre, in body order (body 0's spheres first; a pair's two
/// spheres in body-frame order), independent of the engine's spatial reordering. Point data:
///   radius (Float64) [m], id (Int64, the body's user id: both spheres of a pair share it),
///   body (UInt32, body index), velocity (3) [m/s] and angular_velocity (3) [rad/s] of the sphere
///   centre, material (Int32, index into Simulation::materials()), axis (3): the body axis in the
///   world frame, rotate(q, z) for a pair and (0, 0, 0) for a free sphere.
void write_vtk_spheres(const Simulation& sim, const std::string& path,
                       VtkEncoding encoding = VtkEncoding::ascii);

/// The points of write_vtk_spheres (tests and other writers).
VtkPolyData vtk_spheres(const Simulation& sim);

/// One point per body at its centre of mass, in body order. Point data: id (Int64), spheres
/// (UInt8: 1 free sphere, 2 pair), material (Int32), velocity (3), angular_velocity (3), axis (3)
/// (as for spheres), orientation (4: the body-to-world quaternion w, x, y, z; the identity for a
/// free sphere, whose orientation is not tracked), mass (Float64) [kg].
void write_vtk_bodies(const Simulation& sim, const std::string& path,
                      VtkEncoding encoding = VtkEncoding::ascii);
VtkPolyData vtk_bodies(const Simulation& sim);

/// The triangles of a mesh wall at its current pose (pose.to_world of every vertex), with cell
/// data normal (3): the unit face normal in the world frame, pointing to where particles live.
void write_vtk_mesh(const MeshWall& wall, const std::string& path,
                    VtkEncoding encoding = VtkEncoding::ascii);
VtkPolyData vtk_mesh(const MeshWall& wall);

/// Segments of the tessellated circle of an analytic disc or cylinder (cylinders: one layer).
inline constexpr int kVtkWallSegments = 96;

/// A tessellated patch of an analytic wall at its current placement (Wall::place), with cell
/// data normal (3), the unit normal of each triangle pointing to where particles live:
///  - plane: a square of side `extent` centred on the wall point (two triangles);
///  - disc: a fan of kVtkWallSegments triangles (the true radius; `extent` is not used);
///  - cylinder: the shell between axial_min and axial_max clipped to [-extent, extent] along the
///    axis from the wall point, kVtkWallSegments x 2 triangles, normals inwards (an empty file
///    when the clipped range is empty).
/// The in-plane directions turn with the wall's rotation, so a spinning plane, disc or cylinder
/// is seen to spin. extent must be finite and > 0 (InputError).
void write_vtk_wall(const Wall& wall, const std::string& path, double extent,
                    VtkEncoding encoding = VtkEncoding::ascii);
VtkPolyData vtk_wall(const Wall& wall, double extent);

struct VtkSeriesOptions {
  VtkEncoding encoding = VtkEncoding::ascii;
  /// Side of plane patches and half-length of cylinders (write_vtk_wall). <= 0: twice the
  /// diagonal of the bounding box of the spheres, mesh vertices and wall points at the first
  /// snapshot (1 m when that box is a point), then fixed for the series.
  double wall_extent = 0.0;
  bool bodies = true; // also <prefix>_bodies_<k>.vtp
  /// A wall or mesh whose motion never moves (Motion::moving() false) is written once, as
  /// snapshot 0, and every snapshot of the collections refers to that file. true: rewrite it at
  /// every snapshot.
  bool rewrite_static_walls = false;
};

/// A time series of snapshots in `dir` (created with its parents):
///   <prefix>_spheres_<k>.vtp, <prefix>_bodies_<k>.vtp, <prefix>_<wall>_<k>.vtp per analytic
///   wall and mesh wall, k = 000000, 000001, ... (the snapshot number, zero-padded to 6 digits);
///   <prefix>.pvd: every file of every snapshot with its simulated time (timestep attribute),
///   one part (a named block in ParaView) per kind, numbered in the order spheres, bodies (when
///   written), analytic walls, meshes; and one collection per kind, <prefix>_spheres.pvd,
///   <prefix>_bodies.pvd, <prefix>_<wall>.pvd, to open the spheres alone for a Glyph.
/// <wall> is the wall's name with every character other than letters, digits, '-', '_' and '.'
/// replaced by '_' ("wall" if empty); a name equal to "spheres" or "bodies" or to an earlier
/// wall's gets "_<index>" appended (index in walls then meshes). The collections are rewritten
/// after every snapshot, so they are complete even when the run is killed.
class VtkSeries {
public:
  /// InputError when the directory cannot be created or the prefix is empty or holds a '/'.
  VtkSeries(std::string dir, std::string prefix, VtkSeriesOptions options = {});
  /// Calls finish(), swallowing errors.
  ~VtkSeries();
  VtkSeries(const VtkSeries&) = delete;
  VtkSeries& operator=(const VtkSeries&) = delete;

  /// Writes one snapshot of the simulation's current state. Returns false (and writes nothing)
  /// when the simulation has not advanced since the last snapshot (same steps() and time()).
  /// The walls and meshes must be those of the first snapshot (InvariantError otherwise).
  bool write(const Simulation& sim);
  /// Writes the collections for the last time; idempotent. write() after finish() is an
  /// InvariantError.
  void finish();

  std::size_t snapshots() const { return times_.size(); }
  const std::string& directory() const { return dir_; }
  /// "<prefix>.pvd" in the directory.
  std::string collection_path() const;
  /// File name stems of the walls (analytic walls, then meshes), known after the first write().
  const std::vector<std::string>& wall_names() const { return wall_names_; }
  double wall_extent() const { return extent_; }

private:
  struct Track {
    std::string stem;               // "<prefix>_<kind>"
    std::vector<std::string> files; // per snapshot (static walls repeat the first)
    bool rewrite = true;
  };
  void write_collections() const;

  std::string dir_, prefix_;
  VtkSeriesOptions options_;
  double extent_ = 0.0;
  std::vector<std::string> wall_names_;
  std::vector<Track> tracks_; // spheres, bodies (if any), walls, meshes
  std::vector<double> times_;
  long last_step_ = -1;
  bool finished_ = false;
};

} // namespace demcal::engine
