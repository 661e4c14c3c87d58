#include "demcal/engine/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <numeric>
#include <omp.h>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "force_kernel.hpp"
#include "kernel_factory.hpp"

namespace demcal::engine {

int loop_threads(std::size_t n) {
  return n >= kParallelMin ? omp_get_max_threads() : 1;
}

const char* to_string(RunStatus s) {
  switch (s) {
  case RunStatus::completed:
    return "completed";
  case RunStatus::nan:
    return "nan";
  case RunStatus::blowup:
    return "blowup";
  case RunStatus::lost_particles:
    return "lost_particles";
  }
  return "unknown";
}

double rayleigh_time(double radius, double density, double shear_modulus, double poisson) {
  return std::numbers::pi * radius * std::sqrt(density / shear_modulus) /
         (0.1631 * poisson + 0.8766);
}

struct Simulation::Impl {
  EngineState s;
  Bodies b;
  Domain domain;
  TimeStepOptions ts_opt;
  NeighborOptions nb_opt;
  FailureOptions fail_opt;
  CellGrid grid;
  std::unique_ptr<ForceKernel> kernel;
  TimeStepReport ts_report;
  double skin = 0.0;
  double ke_limit = 0.0;
  int threads = 1;
  bool energy_budget = false;

  void rebuild();
  void build_mesh_near();
  WallNearList walls_near() const;
  void replan_walls_near();
  bool meshes_moved() const;
  void place_spheres(std::size_t body);
  void reduce_and_kick(double h);
  void apply_threads() const {
    if (omp_get_max_threads() != threads) omp_set_num_threads(threads);
  }
};

namespace {

double max_speed(const Particles& p) {
  double v2 = 0.0;
  for (const Vec3& v : p.v)
    v2 = std::max(v2, norm2(v));
  return std::sqrt(v2);
}

/// Largest surface speed any wall reaches inside the domain.
double max_wall_speed(const std::vector<Wall>& walls, const std::vector<MeshWall>& meshes,
                      const Domain& d) {
  double vmax = 0.0;
  auto speed = [&](const Motion& m) {
    double reach = 0.0;
    for (int c = 0; c < 8; ++c) {
      const Vec3 corner{(c & 1) ? d.hi.x : d.lo.x, (c & 2) ? d.hi.y : d.lo.y,
                        (c & 4) ? d.hi.z : d.lo.z};
      reach = std::max(reach, norm(corner - m.origin));
    }
    vmax = std::max(vmax, norm(m.velocity) + std::abs(m.angular_velocity) * reach);
  };
  for (const Wall& w : walls)
    speed(w.motion);
  for (const MeshWall& w : meshes)
    speed(w.motion);
  return vmax;
}

void validate(const SimulationSetup& st) {
  const auto nm = static_cast<std::int32_t>(st.materials.size());
  for (const Material& m : st.materials) {
    if (!m.rigid && !(m.shear_modulus > 0.0))
      throw InputError("material \"" + m.name + "\": shear modulus must be > 0");
    if (!(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5))
      throw InputError("material \"" + m.name + "\": Poisson ratio must be in (-1, 0.5)");
    if (!m.rigid && !(m.density > 0.0))
      throw InputError("material \"" + m.name + "\": density must be > 0");
  }
  const Particles& p = st.particles;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!(p.r[i] > 0.0))
      throw InputError("particle " + std::to_string(p.id[i]) + ": radius must be > 0");
    if (p.material[i] < 0 || p.material[i] >= nm)
      throw InputError("particle " + std::to_string(p.id[i]) + ": unknown material index");
    if (st.materials[static_cast<std::size_t>(p.material[i])].rigid)
      throw InputError("particle " + std::to_string(p.id[i]) + ": a particle cannot be rigid");
    if (!st.domain.contains(p.x[i]))
      throw InputError("particle " + std::to_string(p.id[i]) + " starts outside the domain");
  }
  for (const PairParticle& q : st.pairs) {
    const std::string who = "paired particle " + std::to_string(q.id);
    if (!(q.radius > 0.0)) throw InputError(who + ": radius must be > 0");
    if (!(q.aspect_ratio >= 1.0 && q.aspect_ratio <= 2.0))
      throw InputError(who + ": aspect ratio must be in [1, 2]");
    if (!(norm(q.axis) > 0.0)) throw InputError(who + ": axis must be non-zero");
    if (q.material < 0 || q.material >= nm ||
        st.materials[static_cast<std::size_t>(q.material)].rigid)
      throw InputError(who + ": unknown or rigid material");
    if (!st.domain.contains(q.x)) throw InputError(who + " starts outside the domain");
  }
  for (const Wall& w : st.walls)
    if (w.material < 0 || w.material >= nm)
      throw InputError("wall \"" + w.name + "\": unknown material index");
  for (const MeshWall& w : st.meshes)
    if (w.material < 0 || w.material >= nm || !w.grid)
      throw InputError("mesh \"" + w.name + "\": unknown material index or no geometry");
  for (const Interaction& in : st.interactions) {
    if (!(in.restitution >= 0.0 && in.restitution <= 1.0))
      throw InputError("interaction (" + in.material_a + ", " + in.material_b +
                       "): restitution must be in [0, 1]");
    if (!(in.friction >= 0.0) || !(in.rolling_friction >= 0.0))
      throw InputError("interaction (" + in.material_a + ", " + in.material_b +
                       "): friction and rolling friction must be >= 0");
  }
  if (!(st.time_step.dt > 0.0)) throw InputError("time step must be > 0");
}

KernelInputs kernel_inputs(const SimulationSetup& st) {
  const std::size_t nm = st.materials.size();
  std::vector<std::size_t> count(nm, 0);
  for (std::int32_t m : st.particles.material)
    ++count[static_cast<std::size_t>(m)];
  KernelInputs in{st.materials, st.interactions, std::vector<bool>(nm * nm, false),
                  std::vector<bool>(nm * nm, false)};
  for (std::size_t a = 0; a < nm; ++a) {
    if (count[a] == 0) continue;
    // A material pair is in use if two distinct particles can form it.
    for (std::size_t b = 0; b < nm; ++b)
      if (count[b] > (a == b ? 1u : 0u)) in.pp_used[a * nm + b] = true;
    for (const Wall& w : st.walls)
      in.wall_used[a * nm + static_cast<std::size_t>(w.material)] = true;
    for (const MeshWall& w : st.meshes)
      in.wall_used[a * nm + static_cast<std::size_t>(w.material)] = true;
  }
  in.energy_budget = st.energy_budget;
  return in;
}

/// The time-step check of `s`'s particles, walls and meshes (the setup's, moved into the engine
/// state) under the setup's time step, materials, domain and gravity.
TimeStepReport make_time_step_report(const SimulationSetup& st, const ForceKernel& kernel,
                                     const EngineState& s) {
  TimeStepReport r;
  r.dt = st.time_step.dt;
  r.rayleigh_time = std::numeric_limits<double>::infinity();
  const Particles& p = s.p;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Material& m = st.materials[static_cast<std::size_t>(p.material[i])];
    r.rayleigh_time = std::min(r.rayleigh_time,
                               rayleigh_time(p.r[i], m.density, m.shear_modulus, m.poisson_ratio));
  }
  double v = st.time_step.reference_speed;
  if (!(v > 0.0)) {
    // Fastest plausible impact: two particles at the fastest initial speed head on, a particle
    // against the fastest wall, or a free fall across the domain.
    const double vp = max_speed(p);
    const Vec3 span = st.domain.hi - st.domain.lo;
    const double g = norm(st.gravity);
    const double fall =
        g > 0.0 ? std::sqrt(2.0 * g * std::abs(dot(span, st.gravity * (1.0 / g)))) : 0.0;
    v = std::max({2.0 * vp, vp + max_wall_speed(s.walls, s.meshes, st.domain), fall, 1e-3});
  }
  r.reference_speed = v;
  r.contact_time =
      p.size() ? kernel.min_contact_time(s, v) : std::numeric_limits<double>::infinity();
  r.rayleigh_fraction = r.dt / r.rayleigh_time;
  r.contact_fraction = r.dt / r.contact_time;
  if (r.rayleigh_fraction > st.time_step.max_rayleigh_fraction) {
    r.ok = false;
    r.problem = "time step " + fmt_g(r.dt, 6) + " s is " + fmt_g(r.rayleigh_fraction, 4) +
                " of the Rayleigh time " + fmt_g(r.rayleigh_time, 6) +
                " s; allowed <= " + fmt_g(st.time_step.max_rayleigh_fraction, 4) +
                " (set force to run anyway)";
  } else if (r.contact_fraction > st.time_step.max_contact_fraction) {
    r.ok = false;
    r.problem = "time step " + fmt_g(r.dt, 6) + " s is " + fmt_g(r.contact_fraction, 4) +
                " of the shortest contact time " + fmt_g(r.contact_time, 6) + " s at " +
                fmt_g(v, 4) + " m/s; allowed <= " + fmt_g(st.time_step.max_contact_fraction, 4) +
                " (set force to run anyway)";
  }
  return r;
}

} // namespace

/// Turns free spheres and paired particles into bodies, appending the pairs' spheres to the sphere
/// arrays (so every later stage sees contact elements only).
void build_bodies(SimulationSetup& st, Bodies& b) {
  Particles& p = st.particles;
  auto push = [&](std::int64_t id, const Vec3& x, const Vec3& v, const Vec3& w, const Quat& q,
                  double mass, const Vec3& inertia, std::int32_t mat, std::uint8_t ns) {
    b.x.push_back(x);
    b.v.push_back(v);
    b.w.push_back(w);
    b.q.push_back(q);
    b.m.push_back(mass);
    b.inv_m.push_back(1.0 / mass);
    b.inertia.push_back(inertia);
    b.id.push_back(id);
    b.material.push_back(mat);
    b.spheres.push_back(ns);
    b.f.push_back({});
    b.t.push_back({});
    // L = R I R^T w, world frame.
    const Vec3 wb = rotate_inverse(q, w);
    b.L.push_back(rotate(q, Vec3{inertia.x * wb.x, inertia.y * wb.y, inertia.z * wb.z}));
  };
  const std::size_t nfree = p.size();
  for (std::size_t i = 0; i < nfree; ++i) {
    const double inertia = 1.0 / p.inv_i[i];
    push(p.id[i], p.x[i], p.v[i], p.w[i], Quat{}, p.m[i], {inertia, inertia, inertia},
         p.material[i], 1);
    b.slot.push_back({static_cast<std::uint32_t>(i), 0u});
    b.offset.push_back({Vec3{}, Vec3{}});
    p.body[i] = static_cast<std::uint32_t>(i);
    p.mg[i] = p.m[i];
  }
  for (const PairParticle& q : st.pairs) {
    const double density = st.materials[static_cast<std::size_t>(q.material)].density;
    const double d = 2.0 * q.radius * (q.aspect_ratio - 1.0);
    const PairMassProperties mp = pair_mass_properties(q.radius, d, density);
    const Quat orient = from_z_axis(normalized(q.axis));
    const auto bi = static_cast<std::uint32_t>(b.size());
    push(q.id, q.x, q.v, q.w, orient, mp.mass, {mp.transverse, mp.transverse, mp.axial}, q.material,
         2);
    std::array<std::uint32_t, 2> slots{};
    const std::array<Vec3, 2> off{Vec3{0, 0, -0.5 * d}, Vec3{0, 0, 0.5 * d}};
    for (int k = 0; k < 2; ++k) {
      const Vec3 arm = rotate(orient, off[static_cast<std::size_t>(k)]);
      p.add(q.id, q.x + arm, q.v + cross(q.w, arm), q.w, q.radius, density, q.material);
      const std::size_t s = p.size() - 1;
      p.m[s] = mp.mass;
      p.inv_m[s] = 1.0 / mp.mass;
      p.inv_i[s] = 1.0 / std::min(mp.axial, mp.transverse);
      p.body[s] = bi;
      p.mg[s] = 0.5 * mp.mass; // equal spheres symmetric about the centre of mass: no weight torque
      slots[static_cast<std::size_t>(k)] = static_cast<std::uint32_t>(s);
    }
    b.slot.push_back(slots);
    b.offset.push_back(off);
  }
}

/// Free rotation over dt with the angular momentum L fixed (torque-free drift of the splitting) of
/// a symmetric top, principal moments (I_t, I_t, I_a) about body axes with the symmetry axis e3 =
/// body z (every non-spherical body here is a pair of equal spheres). Solved exactly (Euler's
/// symmetric top, e.g. Landau & Lifshitz, Mechanics, section 33): the body turns about the fixed L
/// at |L| / I_t and about its own axis at Omega = L3 (1/I_a - 1/I_t), L3 = L . e3 constant, so
///   q(dt) = R_world(L/|L|, |L| dt / I_t) q R_body(e_z, Omega dt),
/// which satisfies dq/dt = (1/2) q (0, w_b), w_b = I^-1 q* L q, at every instant. Exact
/// precession and nutation at any step, |L| conserved exactly (L only changes by torques), two
/// sine-cosine pairs instead of four stages of a Runge-Kutta step.
Quat rotate_free(const Quat& q, const Vec3& L, const Vec3& inertia, double dt) {
  const double it = inertia.x, ia = inertia.z;
  const Vec3 e3 = rotate(q, Vec3{0.0, 0.0, 1.0});
  const double spin = 0.5 * dt * dot(L, e3) * (1.0 / ia - 1.0 / it); // half angle about e3
  const Quat body{std::cos(spin), 0.0, 0.0, std::sin(spin)};
  Quat out = q * body;
  const double l = norm(L);
  if (l > 0.0) {
    const double half = 0.5 * dt * l / it, sh = std::sin(half) / l;
    out = Quat{std::cos(half), L.x * sh, L.y * sh, L.z * sh} * out;
  }
  return normalized(out);
}

/// World angular velocity w = R I^-1 R^T L of the symmetric top: L / I_t + (1/I_a - 1/I_t) L3 e3.
Vec3 world_omega(const Quat& q, const Vec3& L, const Vec3& inertia) {
  const double it = inertia.x, ia = inertia.z;
  const Vec3 e3 = rotate(q, Vec3{0.0, 0.0, 1.0});
  return L * (1.0 / it) + e3 * (dot(L, e3) * (1.0 / ia - 1.0 / it));
}

TimeStepReport Simulation::check_time_step(const SimulationSetup& given) {
  validate(given);
  SimulationSetup setup = given;
  Bodies bodies;
  build_bodies(setup, bodies);
  auto kernel = make_force_kernel(kernel_inputs(setup));
  EngineState s;
  s.p = std::move(setup.particles);
  s.walls = std::move(setup.walls);
  s.meshes = std::move(setup.meshes);
  return make_time_step_report(setup, *kernel, s);
}

Simulation::Simulation(SimulationSetup st) : impl_(std::make_unique<Impl>()) {
  validate(st);
  Impl& m = *impl_;
  build_bodies(st, m.b);
  m.kernel = make_force_kernel(kernel_inputs(st));
  m.s.p = std::move(st.particles);
  m.s.walls = std::move(st.walls);
  m.s.meshes = std::move(st.meshes);
  m.s.materials = st.materials;
  m.s.gravity = st.gravity;
  m.s.dt = st.time_step.dt;
  // st's particles, walls and meshes are in m.s now: the report reads them there, with no copy
  // (a copy of the particles would be the construction's peak memory).
  m.ts_report = make_time_step_report(st, *m.kernel, m.s);
  if (!m.ts_report.ok && !st.time_step.force) throw InputError(m.ts_report.problem);
  m.domain = st.domain;
  m.ts_opt = st.time_step;
  m.nb_opt = st.neighbor;
  m.fail_opt = st.failure;
  m.threads = st.threads > 0 ? st.threads : omp_get_num_procs();
  m.energy_budget = st.energy_budget;
  m.s.mesh_near_lists = st.neighbor.mesh_near_lists;

  const Particles& p = m.s.p;
  double rmin = std::numeric_limits<double>::infinity(), rmax = 0.0;
  for (double r : p.r) {
    rmin = std::min(rmin, r);
    rmax = std::max(rmax, r);
  }
  if (p.size() == 0) rmin = rmax = 1.0;
  m.skin = st.neighbor.skin > 0.0 ? st.neighbor.skin : 0.4 * rmin;
  m.grid = CellGrid::make(m.domain.lo, m.domain.hi, 2.0 * rmax + m.skin,
                          std::max<std::size_t>(64, 8 * p.size()));

  // Energy scale for blow-up detection: what the run could plausibly hold.
  double mass = 0.0, ke = 0.0;
  for (std::size_t i = 0; i < m.b.size(); ++i) {
    mass += m.b.m[i];
    ke += 0.5 * m.b.m[i] * norm2(m.b.v[i]) + 0.5 * dot(m.b.w[i], m.b.L[i]);
  }
  const double vw = max_wall_speed(m.s.walls, m.s.meshes, m.domain);
  const double scale =
      ke + mass * norm(m.s.gravity) * norm(m.domain.hi - m.domain.lo) + 0.5 * mass * vw * vw;
  m.ke_limit = m.fail_opt.blowup_factor * std::max(scale, 1e-30);

  m.apply_threads();
  for (Wall& w : m.s.walls)
    w.place(0.0);
  for (MeshWall& w : m.s.meshes)
    w.place(0.0);
  m.rebuild();
  m.kernel->compute(m.s);
  m.reduce_and_kick(0.0);
  // The energy budget is measured from this state (the first force evaluation books nothing).
  m.s.stored_initial = m.kernel->stored_energy(m.s);
  m.s.energy_initial = energies().total();
}

Simulation::~Simulation() = default;

void Simulation::Impl::rebuild() {
  NeighborList old = std::move(s.list);
  std::vector<std::uint32_t> order;
  if (nb_opt.reorder) {
    order = spatial_order(s.p, grid);
    s.p.permute(order);
    std::vector<std::uint32_t> inverse(order.size());
    for (std::size_t k = 0; k < order.size(); ++k)
      inverse[order[k]] = static_cast<std::uint32_t>(k);
    for (auto& slots : b.slot)
      for (auto& sl : slots)
        sl = inverse[sl];
    // Bodies follow their spheres (ordered by their first sphere slot), so the body passes of
    // the integrator stream through the sphere arrays instead of jumping across them.
    std::vector<std::uint32_t> by_slot(s.p.size(), ~0u), body_order;
    body_order.reserve(b.size());
    for (std::size_t i = 0; i < b.size(); ++i) {
      std::uint32_t first = b.slot[i][0];
      if (!b.spherical(i)) first = std::min(first, b.slot[i][1]);
      by_slot[first] = static_cast<std::uint32_t>(i);
    }
    for (std::uint32_t i : by_slot)
      if (i != ~0u) body_order.push_back(i);
    b.permute(body_order);
    for (std::size_t i = 0; i < b.size(); ++i)
      for (std::size_t c = 0; c < b.spheres[i]; ++c)
        s.p.body[b.slot[i][c]] = static_cast<std::uint32_t>(i);
  } else {
    order.resize(s.p.size());
    std::iota(order.begin(), order.end(), 0u);
  }
  build_neighbor_list(s.p, grid, skin, s.list);
  s.list.builds = old.builds + 1;
  WallNearList old_walls = std::move(s.wall_near);
  s.wall_near = walls_near();
  build_mesh_near();
  kernel->remap(old, s.list, old_walls, s.wall_near, order, s.meshes.size());
}

/// EngineState::wall_near from the positions of the last neighbour build (NeighborList::x0): a
/// sphere stays within skin/2 of them until the next build, so a fixed wall farther than r + skin
/// from x0 stays more than r + skin/2 away. A wall that moves at all is near every sphere (its
/// motion can be re-planned at any time: Simulation::set_wall_motion). Counted, then filled, per
/// sphere in parallel: the list does not depend on the thread count.
WallNearList Simulation::Impl::walls_near() const {
  const std::size_t n = s.p.size(), nw = s.walls.size();
  const std::vector<Vec3>& x0 = s.list.x0;
  DEMCAL_ASSERT(x0.size() == n, "wall near list before the neighbour list");
  auto near = [&](std::size_t w, std::size_t i) {
    const Wall& wall = s.walls[w];
    return wall.motion.moving() || wall.closest(x0[i], s.p.r[i] + skin).delta > 0.0;
  };
  WallNearList out;
  out.start.assign(n + 1, 0);
  if (nw == 0) return out;
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t c = 0;
    for (std::size_t w = 0; w < nw; ++w)
      c += near(w, i) ? 1 : 0;
    out.start[i + 1] = c;
  }
  for (std::size_t i = 0; i < n; ++i)
    out.start[i + 1] += out.start[i];
  out.walls.resize(out.start[n]);
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t e = out.start[i];
    for (std::size_t w = 0; w < nw; ++w)
      if (near(w, i)) out.walls[e++] = static_cast<std::uint32_t>(w);
  }
  return out;
}

/// A wall's motion changed between rebuilds: the near walls again, with the histories carried.
void Simulation::Impl::replan_walls_near() {
  if (s.list.x0.size() != s.p.size()) return; // before the first build: it will list them
  WallNearList old = std::move(s.wall_near);
  s.wall_near = walls_near();
  kernel->remap_walls(old, s.wall_near);
}

/// The near lists of every mesh at the current positions and poses (EngineState::mesh_near).
/// Each thread fills a contiguous range of spheres into its own buffer; the buffers are joined in
/// range order, so the lists do not depend on the thread count.
void Simulation::Impl::build_mesh_near() {
  const Particles& p = s.p;
  const std::size_t n = p.size();
  s.mesh_near.resize(s.meshes.size());
  const int nt = n >= kParallelMin ? threads : 1;
  std::vector<std::vector<std::uint32_t>> buf(static_cast<std::size_t>(nt));
  Vec3 lo{}, hi{};
  if (n > 0) lo = hi = p.x[0];
  for (const Vec3& x : p.x) {
    lo = {std::min(lo.x, x.x), std::min(lo.y, x.y), std::min(lo.z, x.z)};
    hi = {std::max(hi.x, x.x), std::max(hi.y, x.y), std::max(hi.z, x.z)};
  }
  for (std::size_t q = 0; q < s.meshes.size(); ++q) {
    const MeshWall& mw = s.meshes[q];
    MeshNearList& nl = s.mesh_near[q];
    nl.pose = mw.pose;
    nl.lo = lo;
    nl.hi = hi;
    nl.start.assign(n + 1, 0);
    // Contiguous blocks of spheres, concatenated in block order below.
#pragma omp parallel num_threads(nt)
    each_range(buf.size(), [&](std::size_t t) {
      const std::size_t first = n * t / static_cast<std::size_t>(nt);
      const std::size_t last = n * (t + 1) / static_cast<std::size_t>(nt);
      std::vector<std::uint32_t>& out = buf[t];
      out.clear();
      for (std::size_t i = first; i < last; ++i)
        nl.start[i + 1] = static_cast<std::uint32_t>(
            mw.grid->near_faces(mw.pose.to_body(p.x[i]), p.r[i] + skin, out));
    });
    for (std::size_t i = 0; i < n; ++i)
      nl.start[i + 1] += nl.start[i];
    nl.faces.clear();
    nl.faces.reserve(nl.start[n]);
    for (const auto& part : buf)
      nl.faces.insert(nl.faces.end(), part.begin(), part.end());
  }
}

/// Whether some mesh has moved a sphere centre of its last near-list build by skin/2 or more in
/// its body frame. The difference of the two body-frame maps is affine in the world point, so its
/// length is convex and its maximum over the box of those centres lies at a corner of the box.
bool Simulation::Impl::meshes_moved() const {
  const double half_skin = 0.5 * skin;
  for (std::size_t q = 0; q < s.meshes.size(); ++q) {
    const RigidPose& now = s.meshes[q].pose;
    const MeshNearList& nl = s.mesh_near[q];
    const RigidPose& then = nl.pose;
    for (int c = 0; c < 8; ++c) {
      const Vec3 corner{(c & 1) ? nl.hi.x : nl.lo.x, (c & 2) ? nl.hi.y : nl.lo.y,
                        (c & 4) ? nl.hi.z : nl.lo.z};
      if (norm(now.to_body(corner) - then.to_body(corner)) >= half_skin) return true;
    }
  }
  return false;
}

void Simulation::Impl::place_spheres(std::size_t i) {
  Particles& p = s.p;
  if (b.spherical(i)) {
    const std::uint32_t k = b.slot[i][0];
    p.x[k] = b.x[i];
    p.v[k] = b.v[i];
    p.w[k] = b.w[i];
    return;
  }
  for (std::size_t c = 0; c < 2; ++c) {
    const std::uint32_t k = b.slot[i][c];
    const Vec3 arm = rotate(b.q[i], b.offset[i][c]);
    p.x[k] = b.x[i] + arm;
    p.v[k] = b.v[i] + cross(b.w[i], arm);
    p.w[k] = b.w[i];
  }
}

/// Sums sphere forces into body force and torque (about the centre of mass) and applies the
/// closing half kick (h = dt/2; h = 0 only gathers).
void Simulation::Impl::reduce_and_kick(double h) {
  Particles& p = s.p;
  const std::size_t nb = b.size();
#pragma omp parallel for schedule(static) if (s.p.size() >= kParallelMin)
  for (std::size_t i = 0; i < nb; ++i) {
    if (b.spherical(i)) {
      const std::uint32_t k = b.slot[i][0];
      b.f[i] = p.f[k];
      b.t[i] = p.t[k];
      // Same expressions as a plain sphere integrator: w += t h / I.
      b.v[i] += b.f[i] * (h * b.inv_m[i]);
      b.w[i] += b.t[i] * (h * p.inv_i[k]);
      b.L[i] = b.w[i] * b.inertia[i].x;
      p.v[k] = b.v[i];
      p.w[k] = b.w[i];
      continue;
    }
    Vec3 f{}, t{};
    for (std::size_t c = 0; c < 2; ++c) {
      const std::uint32_t k = b.slot[i][c];
      f += p.f[k];
      t += p.t[k] + cross(p.x[k] - b.x[i], p.f[k]);
    }
    b.f[i] = f;
    b.t[i] = t;
    b.v[i] += f * (h * b.inv_m[i]);
    b.L[i] += t * h;
    b.w[i] = world_omega(b.q[i], b.L[i], b.inertia[i]);
    for (std::size_t c = 0; c < 2; ++c) {
      const std::uint32_t k = b.slot[i][c];
      p.v[k] = b.v[i] + cross(b.w[i], p.x[k] - b.x[i]);
      p.w[k] = b.w[i];
    }
  }
}

void Simulation::step() {
  Impl& m = *impl_;
  m.apply_threads();
  Bodies& b = m.b;
  const std::size_t nb = b.size();
  const double dt = m.s.dt, h = 0.5 * dt;
  // Opening half kick and drift of the bodies, then the spheres follow their bodies; the largest
  // sphere displacement since the list build is taken in the same pass (one parallel region and
  // one read of the positions less per step; a maximum is exact in any order).
  const Particles& p = m.s.p;
  const std::vector<Vec3>& x0 = m.s.list.x0;
  double max_d2 = 0.0;
#pragma omp parallel for schedule(static) reduction(max : max_d2) if (p.size() >= kParallelMin)
  for (std::size_t i = 0; i < nb; ++i) {
    b.v[i] += b.f[i] * (h * b.inv_m[i]);
    if (b.spherical(i)) {
      b.w[i] += b.t[i] * (h * p.inv_i[b.slot[i][0]]);
    } else {
      b.L[i] += b.t[i] * h;
      b.q[i] = rotate_free(b.q[i], b.L[i], b.inertia[i], dt);
      b.w[i] = world_omega(b.q[i], b.L[i], b.inertia[i]);
    }
    b.x[i] += b.v[i] * dt;
    m.place_spheres(i);
    for (std::size_t c = 0; c < b.spheres[i]; ++c) {
      const std::uint32_t k = b.slot[i][c];
      max_d2 = std::max(max_d2, norm2(p.x[k] - x0[k]));
    }
  }
  m.s.time = static_cast<double>(m.s.step + 1) * dt;
  for (Wall& w : m.s.walls)
    w.place(m.s.time);
  for (MeshWall& w : m.s.meshes)
    w.place(m.s.time);
  const double half_skin = 0.5 * m.skin;
  if (max_d2 > half_skin * half_skin || m.meshes_moved()) m.rebuild();
  // Only a force evaluation that ends a time step books its work into the energy budget.
  m.s.book_energy = true;
  m.kernel->compute(m.s);
  m.s.book_energy = false;
  m.reduce_and_kick(h);
  ++m.s.step;
}

RunStatus Simulation::check(std::string& reason) const {
  const Impl& m = *impl_;
  const Particles& p = m.s.p;
  double ke = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!is_finite(p.x[i]) || !is_finite(p.v[i]) || !is_finite(p.w[i])) {
      reason = "non-finite state of particle " + std::to_string(p.id[i]) +
               " at t = " + fmt_g(m.s.time, 6) + " s";
      return RunStatus::nan;
    }
    if (!m.domain.contains(p.x[i])) {
      reason = "particle " + std::to_string(p.id[i]) +
               " left the domain at t = " + fmt_g(m.s.time, 6) + " s (position " +
               fmt_g(p.x[i].x, 6) + ", " + fmt_g(p.x[i].y, 6) + ", " + fmt_g(p.x[i].z, 6) + ")";
      return RunStatus::lost_particles;
    }
  }
  for (std::size_t i = 0; i < m.b.size(); ++i)
    ke += 0.5 * m.b.m[i] * norm2(m.b.v[i]) + 0.5 * dot(m.b.w[i], m.b.L[i]);
  if (ke > m.ke_limit) {
    reason = "kinetic energy " + fmt_g(ke, 6) + " J exceeds the blow-up limit " +
             fmt_g(m.ke_limit, 6) + " J at t = " + fmt_g(m.s.time, 6) + " s";
    return RunStatus::blowup;
  }
  return RunStatus::completed;
}

RunSummary Simulation::run(double duration,
                           const std::function<bool(const Simulation&)>& observer) {
  Impl& m = *impl_;
  const auto t0 = std::chrono::steady_clock::now();
  const long n = std::lround(duration / m.s.dt);
  const long first = m.s.step;
  RunSummary out;
  const long interval = std::max<long>(1, m.fail_opt.check_interval);
  for (long k = 0; k < n; ++k) {
    step();
    const bool last = k + 1 == n;
    if ((m.s.step % interval) == 0 || last) {
      out.status = check(out.reason);
      if (out.status != RunStatus::completed) break;
    }
    if (observer && !observer(*this)) break;
  }
  out.steps = m.s.step - first;
  out.time = m.s.time;
  out.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.energies = energies();
  out.neighbor_builds = m.s.list.builds;
  out.threads = m.threads;
  return out;
}

double Simulation::time() const {
  return impl_->s.time;
}
long Simulation::steps() const {
  return impl_->s.step;
}
double Simulation::dt() const {
  return impl_->s.dt;
}
int Simulation::threads() const {
  return impl_->threads;
}
const Particles& Simulation::particles() const {
  return impl_->s.p;
}
const Bodies& Simulation::bodies() const {
  return impl_->b;
}
const std::vector<Wall>& Simulation::walls() const {
  return impl_->s.walls;
}
const std::vector<MeshWall>& Simulation::meshes() const {
  return impl_->s.meshes;
}
const std::vector<Material>& Simulation::materials() const {
  return impl_->s.materials;
}
const TimeStepReport& Simulation::time_step_report() const {
  return impl_->ts_report;
}
std::size_t Simulation::contact_count() const {
  return impl_->kernel->active_contacts();
}
const NeighborList& Simulation::neighbor_list() const {
  return impl_->s.list;
}

namespace {
constexpr char kCheckpointMagic[8] = {'D', 'E', 'M', 'C', 'A', 'L', 'C', 'K'};
// Version 2: contact histories per contact law, energy-budget slots and totals.
// Version 3: the meshes' near lists with the poses they were built at (they depend on the
// positions of the last neighbour-list build, which a restored run cannot recompute).
constexpr std::uint32_t kCheckpointVersion = 4;

void put_particles(std::vector<char>& o, const Particles& p) {
  put(o, p.x), put(o, p.v), put(o, p.w), put(o, p.f), put(o, p.t), put(o, p.r), put(o, p.m);
  put(o, p.inv_m), put(o, p.inv_i), put(o, p.material), put(o, p.id), put(o, p.body), put(o, p.mg);
}
bool get_particles(const char*& i, const char* e, Particles& p) {
  return get(i, e, p.x) && get(i, e, p.v) && get(i, e, p.w) && get(i, e, p.f) && get(i, e, p.t) &&
         get(i, e, p.r) && get(i, e, p.m) && get(i, e, p.inv_m) && get(i, e, p.inv_i) &&
         get(i, e, p.material) && get(i, e, p.id) && get(i, e, p.body) && get(i, e, p.mg);
}
void put_bodies(std::vector<char>& o, const Bodies& b) {
  put(o, b.x), put(o, b.v), put(o, b.w), put(o, b.L), put(o, b.f), put(o, b.t), put(o, b.q);
  put(o, b.m), put(o, b.inv_m), put(o, b.inertia), put(o, b.id), put(o, b.material);
  put(o, b.spheres), put(o, b.slot), put(o, b.offset);
}
bool get_bodies(const char*& i, const char* e, Bodies& b) {
  return get(i, e, b.x) && get(i, e, b.v) && get(i, e, b.w) && get(i, e, b.L) && get(i, e, b.f) &&
         get(i, e, b.t) && get(i, e, b.q) && get(i, e, b.m) && get(i, e, b.inv_m) &&
         get(i, e, b.inertia) && get(i, e, b.id) && get(i, e, b.material) && get(i, e, b.spheres) &&
         get(i, e, b.slot) && get(i, e, b.offset);
}
} // namespace

void Simulation::save_checkpoint(const std::string& path) const {
  const Impl& m = *impl_;
  std::vector<char> o(kCheckpointMagic, kCheckpointMagic + 8);
  put_value(o, kCheckpointVersion);
  const std::string sig = m.kernel->signature();
  put(o, std::vector<char>(sig.begin(), sig.end()));
  put_value(o, m.s.dt);
  put_value(o, m.s.time);
  put_value(o, m.s.step);
  put_particles(o, m.s.p);
  put_bodies(o, m.b);
  const NeighborList& L = m.s.list;
  put(o, L.offset), put(o, L.j), put(o, L.t_offset), put(o, L.t_pair), put(o, L.x0);
  put_value(o, L.skin), put_value(o, L.builds);
  put_value(o, m.s.energy), put_value(o, m.s.energy_initial), put_value(o, m.s.stored_initial);
  for (const MeshNearList& nl : m.s.mesh_near)
    put(o, nl.start), put(o, nl.faces), put_value(o, nl.pose), put_value(o, nl.lo),
        put_value(o, nl.hi);
  // The near walls as they are (a wall re-planned since the build changed them): the wall
  // histories are aligned with them.
  put(o, m.s.wall_near.start), put(o, m.s.wall_near.walls);
  m.kernel->save(o);
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw InputError(path + ": cannot write checkpoint");
  const bool ok = std::fwrite(o.data(), 1, o.size(), f) == o.size();
  if (std::fclose(f) != 0 || !ok || std::rename(tmp.c_str(), path.c_str()) != 0)
    throw InputError(path + ": cannot write checkpoint (disk full?)");
}

void Simulation::load_checkpoint(const std::string& path) {
  Impl& m = *impl_;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw InputError(path + ": cannot open checkpoint");
  std::vector<char> buf;
  char chunk[65536];
  for (std::size_t got; (got = std::fread(chunk, 1, sizeof chunk, f)) > 0;)
    buf.insert(buf.end(), chunk, chunk + got);
  std::fclose(f);
  const char* in = buf.data();
  const char* end = buf.data() + buf.size();
  auto fail = [&](const std::string& why) {
    throw InputError(path + ": not a usable checkpoint: " + why);
  };
  if (buf.size() < 8 || std::memcmp(in, kCheckpointMagic, 8) != 0) fail("missing DEMCALCK header");
  in += 8;
  std::uint32_t version = 0;
  if (!get_value(in, end, version)) fail("truncated");
  if (version != kCheckpointVersion)
    fail("version " + std::to_string(version) + ", this demcal reads version " +
         std::to_string(kCheckpointVersion));
  std::vector<char> sig;
  if (!get(in, end, sig)) fail("truncated");
  if (std::string(sig.begin(), sig.end()) != m.kernel->signature())
    fail("written with contact laws " + std::string(sig.begin(), sig.end()) + ", this setup uses " +
         m.kernel->signature());
  double dt = 0, time = 0;
  long step = 0;
  EngineState next;
  Bodies bodies;
  NeighborList L;
  if (!get_value(in, end, dt) || !get_value(in, end, time) || !get_value(in, end, step) ||
      !get_particles(in, end, next.p) || !get_bodies(in, end, bodies) || !get(in, end, L.offset) ||
      !get(in, end, L.j) || !get(in, end, L.t_offset) || !get(in, end, L.t_pair) ||
      !get(in, end, L.x0) || !get_value(in, end, L.skin) || !get_value(in, end, L.builds) ||
      !get_value(in, end, next.energy) || !get_value(in, end, next.energy_initial) ||
      !get_value(in, end, next.stored_initial))
    fail("truncated");
  next.mesh_near.resize(m.s.meshes.size());
  for (MeshNearList& nl : next.mesh_near)
    if (!get(in, end, nl.start) || !get(in, end, nl.faces) || !get_value(in, end, nl.pose) ||
        !get_value(in, end, nl.lo) || !get_value(in, end, nl.hi))
      fail("truncated");
  for (std::size_t q = 0; q < next.mesh_near.size(); ++q) {
    const MeshNearList& nl = next.mesh_near[q];
    const std::size_t nf = m.s.meshes[q].grid->mesh().faces.size();
    bool ok = nl.start.size() == next.p.size() + 1 && nl.start.front() == 0 &&
              nl.start.back() == nl.faces.size() &&
              std::is_sorted(nl.start.begin(), nl.start.end());
    for (std::size_t k = 0; ok && k < nl.faces.size(); ++k)
      ok = nl.faces[k] < nf;
    if (!ok) fail("corrupt near list of mesh \"" + m.s.meshes[q].name + "\"");
  }
  if (dt != m.s.dt || next.p.size() != m.s.p.size() || bodies.size() != m.b.size() ||
      L.skin != m.skin)
    fail("it belongs to a different setup (time step, particle count or skin differ)");
  WallNearList walls;
  if (!get(in, end, walls.start) || !get(in, end, walls.walls)) fail("truncated");
  {
    const std::size_t nw = m.s.walls.size();
    bool ok = walls.start.size() == next.p.size() + 1 && walls.start.front() == 0 &&
              walls.start.back() == walls.walls.size() &&
              std::is_sorted(walls.start.begin(), walls.start.end());
    for (std::size_t i = 0; ok && i + 1 < walls.start.size(); ++i)
      for (std::uint32_t e = walls.start[i]; ok && e < walls.start[i + 1]; ++e)
        ok = walls.walls[e] < nw && (e == walls.start[i] || walls.walls[e - 1] < walls.walls[e]);
    if (!ok) fail("corrupt wall near list");
  }
  m.kernel->load(in, end);
  if (in != end) fail("trailing bytes");
  const std::size_t slots = m.kernel->wall_slots();
  if (slots != 0 && slots != walls.walls.size())
    fail("its wall histories do not match its wall near list");
  m.s.p = std::move(next.p);
  m.b = std::move(bodies);
  m.s.list = std::move(L);
  m.s.mesh_near = std::move(next.mesh_near);
  m.s.wall_near = std::move(walls);
  m.s.dt = dt;
  m.s.time = time;
  m.s.step = step;
  m.s.energy = next.energy;
  m.s.energy_initial = next.energy_initial;
  m.s.stored_initial = next.stored_initial;
  for (Wall& w : m.s.walls)
    w.place(time);
  for (MeshWall& w : m.s.meshes)
    w.place(time);
}

double Simulation::kinetic_energy() const {
  const Bodies& b = impl_->b;
  double ke = 0.0;
  for (std::size_t i = 0; i < b.size(); ++i)
    ke += 0.5 * b.m[i] * norm2(b.v[i]) + 0.5 * dot(b.w[i], b.L[i]);
  return ke;
}

SettleResult Simulation::settle(const SettleOptions& opt,
                                const std::function<bool(const Simulation&)>& observer) {
  SettleResult out;
  const double t0 = time();
  const long every = std::max<long>(1, opt.check_steps);
  bool calm = false;
  out.run = run(opt.max_time, [&](const Simulation& s) {
    if (observer && !observer(s)) return false;
    if (s.steps() % every != 0) return true;
    calm = s.kinetic_energy() < opt.kinetic_energy;
    return !calm;
  });
  out.time = time() - t0;
  out.kinetic_energy = kinetic_energy();
  if (out.run.status != RunStatus::completed)
    out.ended_by = to_string(out.run.status);
  else
    out.ended_by = calm ? "kinetic_energy" : "time_limit";
  return out;
}

void Simulation::set_wall_motion(std::size_t i, const Motion& motion) {
  Impl& m = *impl_;
  DEMCAL_ASSERT(i < m.s.walls.size(), "wall index out of range");
  m.s.walls[i].motion = motion;
  m.s.walls[i].place(m.s.time);
  m.replan_walls_near();
}

void Simulation::set_mesh_motion(std::size_t i, const Motion& motion) {
  Impl& m = *impl_;
  DEMCAL_ASSERT(i < m.s.meshes.size(), "mesh index out of range");
  m.s.meshes[i].motion = motion;
  m.s.meshes[i].place(m.s.time);
}

std::size_t Simulation::remove_bodies(const std::function<bool(std::size_t body)>& remove) {
  Impl& m = *impl_;
  Bodies& b = m.b;
  Particles& p = m.s.p;
  std::vector<std::uint32_t> keep_bodies;
  std::vector<std::uint8_t> keep_sphere(p.size(), 0);
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (remove(i)) continue;
    keep_bodies.push_back(static_cast<std::uint32_t>(i));
    for (std::size_t c = 0; c < b.spheres[i]; ++c)
      keep_sphere[b.slot[i][c]] = 1;
  }
  const std::size_t removed = b.size() - keep_bodies.size();
  if (removed == 0) return 0;
  // The budget: what the removed bodies take along (their kinetic, rotational and potential
  // energy and the energy stored in their contacts) is booked as removed, and the stored energy
  // of reference moves with it, so friction and plasticity do not change by the removal.
  const Energies before = energies();
  const StoredEnergy stored_before = m.kernel->stored_energy(m.s);
  // Spheres keep their relative slot order (order[new] = old), so the kernel can carry the
  // histories of the kept ones across exactly as at a rebuild.
  std::vector<std::uint32_t> order;
  std::vector<std::uint32_t> inverse(p.size(), ~0u);
  for (std::size_t k = 0; k < p.size(); ++k)
    if (keep_sphere[k]) {
      inverse[k] = static_cast<std::uint32_t>(order.size());
      order.push_back(static_cast<std::uint32_t>(k));
    }
  p.permute(order);
  b.permute(keep_bodies);
  for (std::size_t i = 0; i < b.size(); ++i)
    for (std::size_t c = 0; c < b.spheres[i]; ++c) {
      std::uint32_t& sl = b.slot[i][c];
      sl = inverse[sl];
      p.body[sl] = static_cast<std::uint32_t>(i);
    }
  NeighborList old = std::move(m.s.list);
  build_neighbor_list(p, m.grid, m.skin, m.s.list);
  m.s.list.builds = old.builds + 1;
  WallNearList old_walls = std::move(m.s.wall_near);
  m.s.wall_near = m.walls_near();
  m.build_mesh_near();
  m.kernel->remap(old, m.s.list, old_walls, m.s.wall_near, order, m.s.meshes.size());
  m.kernel->compute(m.s);
  m.reduce_and_kick(0.0);
  const StoredEnergy stored_after = m.kernel->stored_energy(m.s);
  m.s.stored_initial.tangential -= stored_before.tangential - stored_after.tangential;
  m.s.stored_initial.plastic_normal -= stored_before.plastic_normal - stored_after.plastic_normal;
  m.s.energy_removed += before.total() - energies().total();
  return removed;
}

Energies Simulation::energies() const {
  const Impl& m = *impl_;
  const Particles& p = m.s.p;
  const Bodies& b = m.b;
  (void)p;
  Energies e;
  for (std::size_t i = 0; i < b.size(); ++i) {
    e.kinetic += 0.5 * b.m[i] * norm2(b.v[i]);
    e.rotational +=
        b.spherical(i) ? 0.5 * b.inertia[i].x * norm2(b.w[i]) : 0.5 * dot(b.w[i], b.L[i]);
    e.potential -= b.m[i] * dot(m.s.gravity, b.x[i]);
  }
  const StoredEnergy u = m.kernel->stored_energy(m.s);
  e.elastic = u.total;
  e.initial = m.s.energy_initial;
  e.removed = m.s.energy_removed;
  e.budget = m.energy_budget;
  if (e.budget) {
    // The kernel books the dashpots and rolling directly and the work done on the tangential
    // elements and on plastic normal springs; what of that work is not stored now (relative to
    // t = 0) was lost to friction or plasticity (docs/physics.md, "Energy budget").
    const EnergyLedger& l = m.s.energy;
    e.normal_damping = l.normal_damping;
    e.tangential_damping = l.tangential_damping;
    e.rolling = l.rolling;
    e.friction =
        l.tangential_work - l.tangential_damping - (u.tangential - m.s.stored_initial.tangential);
    e.plastic = l.spring_work - (u.plastic_normal - m.s.stored_initial.plastic_normal);
    e.wall_work = l.wall_work;
  }
  return e;
}

} // namespace demcal::engine
