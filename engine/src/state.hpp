#pragma once
// Engine-internal state shared by the integrator and the force kernels.
#include <cstdint>
#include <cstring>
#include <omp.h>
#include <string>
#include <type_traits>
#include <vector>

#include "demcal/engine/simulation.hpp"

namespace demcal::engine {

/// Force and torques of one listed pair: f acts on i (-f on j), ti on i, tj on j.
struct PairForce {
  Vec3 f, ti, tj;
};

/// Particles per block of the wall-force and energy reductions. Fixed (not per thread), so the
/// summation order, and hence the result, does not depend on the thread count. Small enough that
/// a bed of a few thousand spheres splits into enough blocks to balance the threads.
inline constexpr std::size_t kBlock = 128;

/// Below this many spheres the loops run on one thread: the fork/join of a parallel region costs
/// more than a small system's work (results do not depend on the thread count either way).
inline constexpr std::size_t kParallelMin = 512;

/// Threads of a step's loops over n spheres: all of OpenMP's, or one below kParallelMin.
int loop_threads(std::size_t n);

/// Inside a parallel region: f(r) for every r in [0, ranges), each on one thread of the team, all
/// of them even when the team is smaller than asked for (OMP_DYNAMIC, OMP_THREAD_LIMIT). The loops
/// that split their work into per-thread ranges (the neighbour build, the mesh near lists, the
/// pair chunks) take their ranges through it.
template <class F> void each_range(std::size_t ranges, const F& f) {
  for (auto r = static_cast<std::size_t>(omp_get_thread_num()); r < ranges;
       r += static_cast<std::size_t>(omp_get_num_threads()))
    f(r);
}

/// Boundaries of `parts` contiguous ranges of the items [0, items) of about equal cost, where
/// cost(a) is the cost of the items before a (non-decreasing, cost(0) = 0): range t is
/// [split[t], split[t + 1]). Each thread of a loop takes its range, about the same one every
/// step (its data stay in its cache, as with a static schedule) but balanced by work: in the
/// spheres' spatial order the bottom of a bed, compressed by the weight above it, has more
/// touching pairs than its top, and with equal counts of spheres the thread with the bottom held
/// the other at the barrier. Which thread computes an item never changes its result.
template <class Cost>
std::vector<std::size_t> balanced_split(std::size_t items, std::size_t parts, const Cost& cost) {
  std::vector<std::size_t> split(parts + 1, items);
  split[0] = 0;
  const double total = static_cast<double>(cost(items));
  std::size_t a = 0;
  for (std::size_t t = 1; t < parts; ++t) {
    const double target = total * static_cast<double>(t) / static_cast<double>(parts);
    while (a < items && static_cast<double>(cost(a)) < target)
      ++a;
    split[t] = a;
  }
  return split;
}

/// Contacts one sphere may have with one mesh at a time (a corner of three faces, plus margin).
inline constexpr std::size_t kMeshSlots = 4;
inline constexpr std::uint64_t kNoFeature = ~std::uint64_t{0};

struct WallSums {
  Vec3 f, t;
};

/// Raw serialisation of vectors of trivially copyable values (checkpoints): length, then bytes.
template <class T> void put(std::vector<char>& out, const std::vector<T>& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  const std::uint64_t n = v.size();
  const char* p = reinterpret_cast<const char*>(&n);
  out.insert(out.end(), p, p + sizeof n);
  const char* d = reinterpret_cast<const char*>(v.data());
  out.insert(out.end(), d, d + n * sizeof(T));
}
template <class T> void put_value(std::vector<char>& out, const T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  const char* p = reinterpret_cast<const char*>(&v);
  out.insert(out.end(), p, p + sizeof v);
}
/// Reads what put() wrote; false if the buffer is too short (a truncated file).
template <class T> bool get(const char*& in, const char* end, std::vector<T>& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  std::uint64_t n = 0;
  if (end - in < static_cast<std::ptrdiff_t>(sizeof n)) return false;
  std::memcpy(&n, in, sizeof n);
  in += sizeof n;
  if (n > static_cast<std::uint64_t>(end - in) / sizeof(T)) return false;
  v.resize(n);
  // An empty vector's data() may be null, and memcpy from or to null is undefined even for
  // zero bytes (C11 7.24.1p2), which UBSan reports.
  if (n > 0) std::memcpy(static_cast<void*>(v.data()), in, n * sizeof(T));
  in += n * sizeof(T);
  return true;
}
template <class T> bool get_value(const char*& in, const char* end, T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  if (end - in < static_cast<std::ptrdiff_t>(sizeof v)) return false;
  std::memcpy(&v, in, sizeof v);
  in += sizeof v;
  return true;
}

/// Energy-budget accounts [J] (docs/physics.md, "Energy budget"), as increments of one step (per
/// sphere row, per block) and as totals since t = 0 (EngineState::energy): the dissipation of the
/// normal dashpots, of the tangential dashpots while sticking and of rolling resistance; the work
/// the bodies did on the tangential elements (spring, dashpot, slider) and on the normal springs
/// of plastic laws (Law::plastic); the work of moving walls and meshes on the particles.
struct EnergyLedger {
  double normal_damping = 0.0, tangential_damping = 0.0, rolling = 0.0;
  double tangential_work = 0.0, spring_work = 0.0, wall_work = 0.0;
  EnergyLedger& operator+=(const EnergyLedger& o) {
    normal_damping += o.normal_damping;
    tangential_damping += o.tangential_damping;
    rolling += o.rolling;
    tangential_work += o.tangential_work;
    spring_work += o.spring_work;
    wall_work += o.wall_work;
    return *this;
  }
};

/// Energy stored in the contacts [J]: all of it, the tangential springs' part, and the normal part
/// of contacts whose law is plastic.
struct StoredEnergy {
  double total = 0.0, tangential = 0.0, plastic_normal = 0.0;
};

/// Per mesh, the faces near each sphere (Verlet list of sphere-mesh contacts, docs/mesh.md "Near
/// lists"): faces[start[i] .. start[i + 1]) are the faces within r_i + skin of sphere i, in the
/// body frame of `pose`, at the positions of the last neighbour-list build. While every sphere has
/// moved less than skin/2 (the pair list's own rebuild rule) and the mesh's pose has moved every
/// sphere centre less than skin/2 in the body frame (Simulation::Impl::meshes_moved), each
/// sphere is less than skin from where its list was built, so every face it touches is listed.
/// lo and hi bound the spheres' centres at the build: the pose's motion is only measured there.
struct MeshNearList {
  std::vector<std::uint32_t> start, faces;
  RigidPose pose;
  Vec3 lo, hi;
  std::size_t count(std::size_t i) const { return start[i + 1] - start[i]; }
};

/// Per sphere, the walls that may touch it before the next rebuild (Simulation::Impl::walls_near):
/// walls[start[i] .. start[i + 1]) in ascending order, a wall that moves at all for every sphere,
/// a fixed one where it is within r + skin of the sphere at the build. The wall contact histories
/// are aligned with `walls`, as the pair histories are with the neighbour list, so a sphere far
/// from every wall costs one offset instead of a history slot per wall.
struct WallNearList {
  std::vector<std::uint32_t> start, walls;
};

struct EngineState {
  Particles p;
  std::vector<Wall> walls;
  std::vector<MeshWall> meshes;
  std::vector<Material> materials;
  NeighborList list;
  std::vector<MeshNearList> mesh_near; // one per mesh, rebuilt with the neighbour list
  // The walls near each sphere (rebuilt with the neighbour list and when a wall's motion is
  // re-planned); the force loop tests only these.
  WallNearList wall_near;
  bool mesh_near_lists = true; // NeighborOptions::mesh_near_lists
  std::vector<PairForce> pair_force;
  std::vector<WallSums> block_sums; // blocks x walls
  Vec3 gravity;
  double dt = 0.0;
  double time = 0.0;
  long step = 0;
  // Energy budget: totals since t = 0, the state at t = 0 they are measured from, and whether the
  // current force evaluation ends a time step (only then are its increments booked).
  EnergyLedger energy;
  double energy_initial = 0.0;
  StoredEnergy stored_initial;
  double energy_removed = 0.0; // energy carried away by removed bodies (Simulation::remove_bodies)
  bool book_energy = false;
};

/// Contacts of sphere i with mesh q from its near list (at most max_out written, the count
/// returned): the same as MeshGrid::contacts at the sphere's body-frame position, without the grid
/// query, and without even the transform for the spheres nowhere near the mesh.
inline std::size_t near_mesh_contacts(const EngineState& s, std::size_t q, std::size_t i,
                                      MeshContact* out, std::size_t max_out) {
  const MeshWall& mw = s.meshes[q];
  if (!s.mesh_near_lists)
    return mw.grid->contacts(mw.pose.to_body(s.p.x[i]), s.p.r[i], out, max_out);
  const MeshNearList& nl = s.mesh_near[q];
  const std::uint32_t a = nl.start[i], n = nl.start[i + 1] - a;
  if (n == 0) return 0;
  return mw.grid->contacts_among(mw.pose.to_body(s.p.x[i]), s.p.r[i], nl.faces.data() + a, n, out,
                                 max_out);
}

/// Type-erased interface of the templated force loop; one virtual call per step, not per contact.
class ForceKernel {
public:
  virtual ~ForceKernel() = default;
  /// Fills p.f and p.t (contacts, walls, gravity) and the walls' force and torque. With the energy
  /// budget, adds this step's increments to s.energy when s.book_energy is set.
  virtual void compute(EngineState& s) = 0;
  /// Carries contact histories from the old lists to the new ones after a rebuild; order[new] =
  /// old.
  virtual void remap(const NeighborList& old_list, const NeighborList& new_list,
                     const WallNearList& old_walls, const WallNearList& new_walls,
                     const std::vector<std::uint32_t>& order, std::size_t n_meshes) = 0;
  /// The same for the wall histories alone, when the near walls change between rebuilds (a wall's
  /// motion re-planned); the spheres keep their slots.
  virtual void remap_walls(const WallNearList& old_walls, const WallNearList& new_walls) = 0;
  /// Wall history slots held per law that serves walls (the same for each); 0 when none does. A
  /// checkpoint's wall near list must have this many entries.
  virtual std::size_t wall_slots() const = 0;
  virtual StoredEnergy stored_energy(const EngineState& s) const = 0;
  /// Contact histories to and from a checkpoint (raw bytes of trivially copyable structs).
  virtual void save(std::vector<char>& out) const = 0;
  virtual void load(const char*& in, const char* end) = 0;
  /// Identifies the laws, so a checkpoint is only loaded into the same kernel.
  virtual std::string signature() const = 0;
  virtual std::size_t active_contacts() const = 0;
  /// Shortest contact time over the material pairs present, at the given speed [s].
  virtual double min_contact_time(const EngineState& s, double speed) const = 0;
};

} // namespace demcal::engine
