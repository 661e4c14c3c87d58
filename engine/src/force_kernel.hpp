#pragma once
// The generic contact loop, written once and instantiated per contact law (HOOMD-blue style).
// ForceKernelT is a template over the registered law list (contact_laws.cpp). Every material pair,
// particle-particle and particle-wall, names its law once per run, and each loop below is one
// law's instantiation: nothing branches on the law inside a contact.
//  - Pairs: when one law serves every particle pair in use, its loop runs over the rows of the
//    neighbour list. Otherwise, after each list rebuild, the listed pairs are split stably (in list
//    order) into one CSR range per law, and each range runs its law's instantiation of the same
//    pair body. Forces always go to the list-aligned pair buffer, so the gather, and hence the
//    result, does not depend on the split.
//  - Walls and meshes: per particle material, the walls and meshes are listed per law once per
//    run; the gather of a sphere runs each law's lists with that law's instantiation (with one wall
//    law the list is every wall in order, as a single-law loop runs them).
// Histories are kept per law, aligned with the pair list, walls x spheres and meshes x spheres x
// kMeshSlots; the entries of contacts that use another law stay empty.
//
// Energy budget (docs/physics.md, "Energy budget"), when enabled for the run: every contact keeps
// a BudgetSlot and adds its work of the step to a ledger per sphere row; rows are summed in fixed
// blocks and the blocks in order, so the totals, like the forces, do not depend on the threads.
#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <memory>
#include <tuple>
#include <type_traits>
#include <vector>

#include "demcal/engine/contact_laws.hpp"
#include "demcal/util/error.hpp"
#include "state.hpp"

namespace demcal::engine {

/// Energy-budget state of one contact: its normal spring and dashpot forces, its tangential force,
/// its rolling torque and its normal at the last step, for the trapezoidal work of the next one.
///
/// Work done on a contact over the step t_n -> t_n+1 [J], with the contact's relative velocity at
/// the half step (the velocity velocity Verlet drifts with):
///   W = -(1/2) (F(t_n) . v_rel(t_n geometry) + F(t_n+1) . v_rel(t_n+1 geometry)) dt
/// (F the force on i), and likewise M_r . w_rel for the rolling torque. Summed over the steps this
/// is sum_n dt F(t_n) . v_rel(t_n) at the full steps, which is what the kicks give the kinetic
/// energy, up to the bounded end terms dt^2 |F|^2 / (8 m). The older force is taken with the older
/// normal: with the newer one, a contact sliding at v_t would turn its normal by v_t dt / d each
/// step and book a spurious f |v_t|^2 dt^2 / d of one sign, an error of first order in dt. The
/// rolling torque needs both ends too: where its cap stops a rotation within one step
/// (contact_laws.hpp), M_r . w_rel at the half step books twice the (1/2) I* w^2 that the stop
/// removes. When the contact opens, F(t_n+1) = 0.
struct BudgetSlot {
  double fs = 0.0, fd = 0.0; // normal spring and dashpot force [N]
  Vec3 ft{};                 // tangential force on i [N]
  Vec3 mr{};                 // rolling torque on i [N m]
  Vec3 n{};                  // unit normal from i towards j
  /// The same contact seen from the other body: the force and torque on i and the normal change
  /// sign.
  void flip() {
    ft = -ft;
    mr = -mr;
    n = -n;
  }
};

/// A law whose eval, History and ContactForce are templates over the real type (lanes.hpp), with
/// load and store of a lane group's histories: the kernel runs its touching pairs in lanes.
template <class Law>
concept LanesLaw = requires(const typename Law::History* h, const std::uint32_t* k) {
  { Law::load(h, k) } -> std::same_as<typename Law::template HistoryL<Lanes>>;
};

/// The history of one contact (R = double) or of a lane group (Lanes) of Law.
template <class Law, class R> struct HistoryOf { using type = typename Law::template HistoryL<R>; };
template <class Law> struct HistoryOf<Law, double> { using type = typename Law::History; };

template <class... Laws> class ForceKernelT final : public ForceKernel {
public:
  /// pair_law, wall_law: law index (position in Laws) per materials x materials entry, -1 where
  /// the pair does not occur. Parameter tables are given per law with set_params.
  ForceKernelT(std::size_t n_materials, std::vector<int> pair_law, std::vector<int> wall_law,
               bool energy_budget)
      : nm_(n_materials), pair_law_(std::move(pair_law)), wall_law_(std::move(wall_law)),
        budget_(energy_budget), single_pair_(single(pair_law_)), single_wall_(single(wall_law_)) {
    for_each_law([&]<class Law>() {
      LawState<Law>& ls = of<Law>();
      for (int l : pair_law_)
        ls.pairs = ls.pairs || l == index_of<Law>();
      for (int l : wall_law_)
        ls.walls = ls.walls || l == index_of<Law>();
    });
    // The law of a run with one law for all pairs also owns an empty list (no pair in use).
    if (single_pair_ >= 0) with_law(single_pair_, [&]<class Law>() { of<Law>().pairs = true; });
  }

  /// Parameter tables (materials x materials) of one law, filled where the law is used.
  template <class Law>
  void set_params(std::vector<typename Law::Params> pair_params,
                  std::vector<typename Law::Params> wall_params) {
    of<Law>().pp = std::move(pair_params);
    of<Law>().wp = std::move(wall_params);
  }

  void compute(EngineState& s) override {
    prepare(s);
    if (budget_)
      run<true>(s);
    else
      run<false>(s);
  }

  void remap(const NeighborList& old_list, const NeighborList& new_list,
             const WallNearList& old_walls, const WallNearList& new_walls,
             const std::vector<std::uint32_t>& order, std::size_t n_meshes) override {
    const std::size_t n = order.size();
    // Spheres may have been removed (Simulation::remove_bodies): the old count can exceed n.
    const std::size_t n_old = old_list.offset.empty() ? 0 : old_list.offset.size() - 1;
    // Where each new pair was in the old list: old index + 1, negated when the order of the pair
    // swapped (it was stored as (min, max) of the old slots: its history is flipped); 0 if new.
    bool carried = n_old > 0 && budget_;
    for_each_law([&]<class Law>() { carried = carried || (n_old > 0 && !of<Law>().ph.empty()); });
    std::vector<std::int64_t> from;
    if (carried) {
      from.assign(new_list.pairs(), 0);
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
      for (std::size_t a = 0; a < n; ++a) {
        const std::uint32_t oa = order[a];
        for (std::uint32_t k = new_list.offset[a]; k < new_list.offset[a + 1]; ++k) {
          const std::uint32_t ob = order[new_list.j[k]];
          const bool swapped = ob < oa;
          const std::int64_t old = swapped ? old_list.find(ob, oa) : old_list.find(oa, ob);
          if (old >= 0) from[k] = swapped ? -(old + 1) : old + 1;
        }
      }
    }
    auto carry_pairs = [&](auto& v, bool keep) {
      std::remove_reference_t<decltype(v)> fresh(keep ? new_list.pairs() : 0);
      if (keep && !v.empty() && !from.empty()) {
        const std::size_t np = fresh.size();
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
        for (std::size_t k = 0; k < np; ++k) {
          if (from[k] == 0) continue;
          auto h = v[static_cast<std::size_t>(std::llabs(from[k]) - 1)];
          if constexpr (requires { h.flip(); })
            if (from[k] < 0) h.flip();
          fresh[k] = h;
        }
      }
      v.swap(fresh);
    };
    // Per-sphere slots (meshes x spheres x per): the kept spheres carry theirs to the new slots,
    // written into the spare buffer (allocated once for a sphere count, as the mesh slots of a
    // mixer are megabytes) in parallel. A (mesh, sphere) whose bit in the gather's mesh_active_ is
    // clear holds empty slots (find_mesh_active): they are written empty, not read.
    const bool mask = !mesh_active_stale_ && mesh_active_.size() == n_old && n_meshes <= 64;
    auto carry_spheres = [&](auto& v, auto& spare, std::size_t groups, std::size_t per, bool keep) {
      using Slot = typename std::remove_reference_t<decltype(v)>::value_type;
      if (!keep) {
        v.clear();
        return;
      }
      const bool had = !v.empty() && v.size() == groups * n_old * per;
      spare.resize(groups * n * per);
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
      for (std::size_t a = 0; a < n; ++a) {
        const std::uint32_t oa = order[a];
        for (std::size_t g = 0; g < groups; ++g) {
          Slot* to = spare.data() + (g * n + a) * per;
          if (!had || (mask && !((mesh_active_[oa] >> g) & 1u)))
            std::fill(to, to + per, Slot{});
          else
            std::copy_n(v.data() + (g * n_old + oa) * per, per, to);
        }
      }
      v.swap(spare);
    };
    for_each_law([&]<class Law>() {
      LawState<Law>& ls = of<Law>();
      carry_pairs(ls.ph, ls.pairs);
      carry_spheres(ls.mh, ls.mh_spare, n_meshes, kMeshSlots, ls.walls);
    });
    if (budget_) {
      carry_pairs(pb_, true);
      carry_pairs(pb_open_, true);
      carry_spheres(mb_, mb_spare_, n_meshes, kMeshSlots, true);
    }
    carry_walls(old_walls, new_walls, order);
    partition_dirty_ = true;
    touched_stale_ = true;
    // The slots carried are those of set bits, so the old words, permuted, cover every slot that
    // holds a contact now: find_mesh_active adds the new near lists to them instead of reading
    // the slots again.
    mesh_carried_ = mask;
    if (mask) {
      std::vector<std::uint64_t> words(n);
      for (std::size_t a = 0; a < n; ++a)
        words[a] = mesh_active_[order[a]];
      mesh_active_.swap(words);
    }
    mesh_active_stale_ = true;
  }

  void remap_walls(const WallNearList& old_walls, const WallNearList& new_walls) override {
    const std::size_t n = new_walls.start.empty() ? 0 : new_walls.start.size() - 1;
    std::vector<std::uint32_t> same(n);
    for (std::size_t a = 0; a < n; ++a)
      same[a] = static_cast<std::uint32_t>(a);
    carry_walls(old_walls, new_walls, same);
  }

  std::size_t wall_slots() const override {
    std::size_t slots = 0;
    for_each_law([&]<class Law>() {
      if (of<Law>().walls) slots = of<Law>().wh.size();
    });
    return slots;
  }

  StoredEnergy stored_energy(const EngineState& s) const override {
    const Particles& p = s.p;
    const NeighborList& L = s.list;
    const std::size_t n = p.size();
    StoredEnergy e;
    auto add = [&]<class Law>(const typename Law::Params& prm, double delta, double rstar,
                              const typename Law::History& h) {
      const double u = Law::elastic_energy(prm, delta, rstar, h);
      const double ut = Law::tangential_energy(prm, delta, rstar, h);
      e.total += u;
      e.tangential += ut;
      if constexpr (Law::plastic) e.plastic_normal += u - ut;
    };
    // A diagnostic, not the contact loop: each contact looks its law up in the table.
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t mi = material(p, i);
      for (std::uint32_t k = L.offset[i]; k < L.offset[i + 1]; ++k) {
        const std::uint32_t j = L.j[k];
        const double delta = p.r[i] + p.r[j] - norm(p.x[j] - p.x[i]);
        if (delta <= 0.0) continue;
        const std::size_t pair = mi * nm_ + material(p, j);
        with_law(pair_law_[pair], [&]<class Law>() {
          const LawState<Law>& ls = of<Law>();
          add.template operator()<Law>(ls.pp[pair], delta, p.r[i] * p.r[j] / (p.r[i] + p.r[j]),
                                       ls.ph[k]);
        });
      }
      for_each_law([&]<class Law>() {
        const LawState<Law>& ls = of<Law>();
        if (!ls.walls) return;
        const WallNearList& near = s.wall_near;
        for (std::uint32_t slot = near.start[i]; slot < near.start[i + 1]; ++slot) {
          const std::uint32_t w = near.walls[slot];
          if (!std::binary_search(ls.wall_list[mi].begin(), ls.wall_list[mi].end(), w)) continue;
          const WallContact wc = s.walls[w].closest(p.x[i], p.r[i]);
          if (!(wc.delta > 0.0)) continue;
          add.template operator()<Law>(ls.wp[mi * nm_ + wall_material(s.walls[w])], wc.delta,
                                       p.r[i], ls.wh[slot]);
        }
        for (const std::uint32_t q : ls.mesh_list[mi]) {
          const MeshWall& mw = s.meshes[q];
          MeshContact found[kMeshSlots];
          const std::size_t nc =
              std::min(near_mesh_contacts(s, q, i, found, kMeshSlots), kMeshSlots);
          const auto* slots = ls.mh.data() + (q * n + i) * kMeshSlots;
          for (std::size_t c = 0; c < nc; ++c) {
            typename Law::History h{};
            for (std::size_t o = 0; o < kMeshSlots; ++o)
              if (slots[o].feature == found[c].feature_id) h = slots[o].h;
            add.template operator()<Law>(ls.wp[mi * nm_ + wall_material(mw)], found[c].delta,
                                         p.r[i], h);
          }
        }
      });
    }
    return e;
  }

  void save(std::vector<char>& out) const override {
    for_each_law([&]<class Law>() {
      const LawState<Law>& ls = of<Law>();
      put(out, ls.ph);
      put(out, ls.wh);
      put(out, ls.mh);
    });
    put(out, pb_);
    put(out, pb_open_);
    put(out, wb_);
    put(out, wb_open_);
    put(out, mb_);
  }

  void load(const char*& in, const char* end) override {
    bool ok = true;
    for_each_law([&]<class Law>() {
      LawState<Law>& ls = of<Law>();
      ok = ok && get(in, end, ls.ph) && get(in, end, ls.wh) && get(in, end, ls.mh);
    });
    if (!ok || !get(in, end, pb_) || !get(in, end, pb_open_) || !get(in, end, wb_) ||
        !get(in, end, wb_open_) || !get(in, end, mb_))
      throw InputError("checkpoint truncated in the contact histories");
    partition_dirty_ = true;
    touched_stale_ = true;
    mesh_active_stale_ = true;
    mesh_carried_ = false;
  }

  std::string signature() const override {
    std::string sig;
    for_each_law([&]<class Law>() {
      const LawState<Law>& ls = of<Law>();
      if (!ls.pairs && !ls.walls) return;
      if (!sig.empty()) sig.append("+");
      sig.append(Law::name);
      if (ls.pairs) sig.append(":pairs");
      if (ls.walls) sig.append(":walls");
      sig.append("/").append(std::to_string(sizeof(typename Law::History)));
    });
    if (budget_) sig.append("/energy_budget");
    return sig;
  }

  std::size_t active_contacts() const override {
    std::size_t c = 0;
    for_each_law([&]<class Law>() {
      const LawState<Law>& ls = of<Law>();
      for (const auto& h : ls.ph)
        c += h.active() ? 1 : 0;
      for (const auto& h : ls.wh)
        c += h.active() ? 1 : 0;
      for (const auto& m : ls.mh)
        c += m.feature != kNoFeature ? 1 : 0;
    });
    return c;
  }

  double min_contact_time(const EngineState& s, double speed) const override {
    // Smallest radius and mass per particle material; the shortest contact is between the
    // smallest bodies (t_c ~ m*^(2/5) R*^(-1/5) falls with size).
    const Particles& p = s.p;
    std::vector<double> rmin(nm_, std::numeric_limits<double>::infinity()), mmin = rmin;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const std::size_t m = material(p, i);
      rmin[m] = std::min(rmin[m], p.r[i]);
      mmin[m] = std::min(mmin[m], p.m[i]);
    }
    double tc = std::numeric_limits<double>::infinity();
    for (std::size_t a = 0; a < nm_; ++a) {
      if (!std::isfinite(rmin[a])) continue;
      for (std::size_t b = 0; b < nm_; ++b) {
        const std::size_t ab = a * nm_ + b;
        if (!std::isfinite(rmin[b]) || pair_law_[ab] < 0) continue;
        const double rs = rmin[a] * rmin[b] / (rmin[a] + rmin[b]);
        const double ms = mmin[a] * mmin[b] / (mmin[a] + mmin[b]);
        with_law(pair_law_[ab], [&]<class Law>() {
          tc = std::min(tc, Law::contact_time(of<Law>().pp[ab], rs, ms, speed));
        });
      }
      auto wall_time = [&](int wall_mat) {
        const std::size_t aw = a * nm_ + static_cast<std::size_t>(wall_mat);
        if (wall_law_[aw] < 0) return;
        with_law(wall_law_[aw], [&]<class Law>() {
          tc = std::min(tc, Law::contact_time(of<Law>().wp[aw], rmin[a], mmin[a], speed));
        });
      };
      for (const Wall& w : s.walls)
        wall_time(w.material);
      for (const MeshWall& w : s.meshes)
        wall_time(w.material);
    }
    return tc;
  }

private:
  template <class Law> struct LawState {
    using H = typename Law::History;
    struct MeshSlot {
      std::uint64_t feature = kNoFeature;
      H h{};
    };
    std::vector<typename Law::Params> pp, wp; // materials x materials
    bool pairs = false, walls = false;        // the law serves some particle pair / wall contact
    std::vector<H> ph;                        // aligned with the neighbour list
    std::vector<H> wh;                        // aligned with EngineState::wall_near.walls
    std::vector<MeshSlot> mh;                 // meshes x spheres x kMeshSlots
    std::vector<MeshSlot> mh_spare;           // remap's buffer for the next mh
    // Its pairs when several laws share the particle pairs: CSR over rows, in list order.
    std::vector<std::uint32_t> rows, row_start, ks;
    // Per particle material, the walls and the meshes whose contacts use this law (ascending),
    // and the walls as a materials x walls table (1: this law's), for the near-wall loop.
    std::vector<std::vector<std::uint32_t>> wall_list, mesh_list;
    std::vector<std::uint8_t> wall_served;
  };

  /// Rows per chunk of pair_rows' two passes: enough touching pairs to fill the lanes of each
  /// material pair, few enough that the chunk's data stays in L1.
  static constexpr std::size_t kRowChunk = 64;
  /// Material pairs (materials squared) that a chunk groups its touching pairs by; beyond, one
  /// pair at a time.
  static constexpr std::size_t kMaxGroups = 16;
  /// Entry of a material pair in the parameter tables.
  static std::size_t pair_index(const Particles& p, std::uint32_t i, std::uint32_t j,
                                std::size_t nm) {
    return material(p, i) * nm + material(p, j);
  }

  /// Sphere i's values that the pair body reads once per row.
  struct Row {
    Vec3 x, v, w;
    double r, m, inv_i;
  };

  template <class Law> static constexpr int index_of() {
    int i = 0, found = -1;
    ((std::is_same_v<Law, Laws> ? (found = i++) : i++), ...);
    return found;
  }
  template <class Law> LawState<Law>& of() {
    return std::get<LawState<Law>>(state_);
  }
  template <class Law> const LawState<Law>& of() const {
    return std::get<LawState<Law>>(state_);
  }
  /// f.template operator()<Law>() for every law, in list order.
  template <class F> static void for_each_law(F&& f) {
    (f.template operator()<Laws>(), ...);
  }
  /// f.template operator()<Law>() for the law at index.
  template <class F> static void with_law(int index, F&& f) {
    int i = 0;
    ((i++ == index ? f.template operator()<Laws>() : void()), ...);
  }
  /// The one law all entries in use name; -1 if they name several, 0 if none is in use.
  static int single(const std::vector<int>& table) {
    int law = -2;
    for (int l : table) {
      if (l < 0) continue;
      if (law == -2)
        law = l;
      else if (l != law)
        return -1;
    }
    return law == -2 ? 0 : law;
  }
  static std::size_t material(const Particles& p, std::size_t i) {
    return static_cast<std::size_t>(p.material[i]);
  }
  template <class W> static std::size_t wall_material(const W& w) {
    return static_cast<std::size_t>(w.material);
  }
  /// f(w) for the walls (or meshes) listed; with one wall law for the run (All), for every index
  /// below count instead, since that law then serves every wall.
  template <bool All, class F>
  static void each(const std::vector<std::uint32_t>& list, std::size_t count, F&& f) {
    if constexpr (All) {
      for (std::size_t w = 0; w < count; ++w)
        f(w);
    } else {
      for (const std::uint32_t w : list)
        f(w);
    }
  }

  /// The wall histories (and budget slots) of the kept spheres, from their entries in old_walls
  /// to theirs in new_walls (both ascending per sphere: a merge); order[new] = old. A wall near
  /// the sphere before and after keeps its history; one newly near starts empty. A wall that is
  /// no longer near cannot be in contact: the sphere is within skin/2 of where the new list was
  /// built, and a touching wall is within r of it.
  void carry_walls(const WallNearList& old_walls, const WallNearList& new_walls,
                   const std::vector<std::uint32_t>& order) {
    const std::size_t n = order.size();
    DEMCAL_ASSERT(new_walls.start.size() == n + 1, "wall near list of another sphere count");
    const std::size_t n_old = old_walls.start.empty() ? 0 : old_walls.start.size() - 1;
    // from[e]: 1 + the old entry of new entry e, or 0 where the wall is newly near.
    std::vector<std::uint32_t> from(new_walls.walls.size(), 0);
    if (n_old > 0) {
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
      for (std::size_t a = 0; a < n; ++a) {
        const std::uint32_t oa = order[a];
        if (oa >= n_old) continue;
        std::uint32_t o = old_walls.start[oa];
        const std::uint32_t o_end = old_walls.start[oa + 1];
        for (std::uint32_t e = new_walls.start[a]; e < new_walls.start[a + 1]; ++e) {
          while (o < o_end && old_walls.walls[o] < new_walls.walls[e])
            ++o;
          if (o < o_end && old_walls.walls[o] == new_walls.walls[e]) from[e] = o + 1;
        }
      }
    }
    auto carry = [&](auto& v, bool keep) {
      std::remove_reference_t<decltype(v)> fresh(keep ? from.size() : 0);
      if (keep && v.size() == old_walls.walls.size())
        for (std::size_t e = 0; e < from.size(); ++e)
          if (from[e] > 0) fresh[e] = v[from[e] - 1];
      v.swap(fresh);
    };
    for_each_law([&]<class Law>() { carry(of<Law>().wh, of<Law>().walls); });
    if (budget_) {
      carry(wb_, true);
      carry(wb_open_, true);
    }
  }

  /// mesh_active_[i], bit q: sphere i has faces of mesh q in its near list, or a contact with it in
  /// some law's slots. Clear bits are the (sphere, mesh) entries the gather can skip without
  /// reading them: no face to test and no slot to empty. Set after each rebuild and checkpoint
  /// load (the near lists and the slots move with the spheres); the gather clears a bit once it
  /// has emptied the slots of a sphere with no near faces, which nothing sets again before the
  /// next rebuild. Only with near lists and at most 64 meshes; otherwise every bit is set. After a
  /// remap that carried only the set bits' slots, those bits stand in for reading the slots: a
  /// bit set where the slots are empty only costs the gather one visit, which then clears it.
  void find_mesh_active(const EngineState& s) {
    const std::size_t n = s.p.size(), nmesh = s.meshes.size();
    const bool carried = mesh_carried_ && mesh_active_.size() == n;
    mesh_carried_ = false;
    mesh_active_stale_ = false;
    if (!s.mesh_near_lists || nmesh > 64 || s.mesh_near.size() != nmesh) {
      mesh_active_.assign(n, ~std::uint64_t{0});
      return;
    }
    if (!carried) mesh_active_.assign(n, 0);
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
    for (std::size_t i = 0; i < n; ++i) {
      std::uint64_t bits = 0;
      for (std::size_t q = 0; q < nmesh; ++q) {
        bool busy = s.mesh_near[q].count(i) > 0 || (carried && ((mesh_active_[i] >> q) & 1u));
        if (!carried)
          for_each_law([&]<class Law>() {
            const auto& mh = of<Law>().mh;
            if (busy || mh.size() != nmesh * n * kMeshSlots) return;
            for (std::size_t c = 0; c < kMeshSlots; ++c)
              busy = busy || mh[(q * n + i) * kMeshSlots + c].feature != kNoFeature;
          });
        if (busy) bits |= std::uint64_t{1} << q;
      }
      mesh_active_[i] = bits;
    }
  }

  /// Per-run and per-rebuild bookkeeping before a force evaluation: the walls per law (once), the
  /// split of the pairs per law (after each rebuild or checkpoint load, several laws only).
  void prepare(const EngineState& s) {
    if (!lists_built_ || listed_walls_ != s.walls.size() || listed_meshes_ != s.meshes.size()) {
      for_each_law([&]<class Law>() {
        LawState<Law>& ls = of<Law>();
        ls.wall_list.assign(nm_, {});
        ls.mesh_list.assign(nm_, {});
        ls.wall_served.assign(nm_ * s.walls.size(), 0);
        for (std::size_t a = 0; a < nm_; ++a) {
          for (std::size_t w = 0; w < s.walls.size(); ++w)
            if (wall_law_[a * nm_ + wall_material(s.walls[w])] == index_of<Law>()) {
              ls.wall_list[a].push_back(static_cast<std::uint32_t>(w));
              ls.wall_served[a * s.walls.size() + w] = 1;
            }
          for (std::size_t q = 0; q < s.meshes.size(); ++q)
            if (wall_law_[a * nm_ + wall_material(s.meshes[q])] == index_of<Law>())
              ls.mesh_list[a].push_back(static_cast<std::uint32_t>(q));
        }
      });
      lists_built_ = true;
      listed_walls_ = s.walls.size();
      listed_meshes_ = s.meshes.size();
      mesh_active_stale_ = true; // bits per mesh: another set of meshes, another word
      mesh_carried_ = false;
    }
    if (single_pair_ < 0 && partition_dirty_) {
      const Particles& p = s.p;
      const NeighborList& L = s.list;
      for_each_law([&]<class Law>() {
        LawState<Law>& ls = of<Law>();
        ls.rows.clear();
        ls.ks.clear();
        ls.row_start.assign(1, 0);
        if (!ls.pairs) return;
        for (std::size_t i = 0; i < p.size(); ++i) {
          const std::size_t row = material(p, i) * nm_;
          for (std::uint32_t k = L.offset[i]; k < L.offset[i + 1]; ++k)
            if (pair_law_[row + material(p, L.j[k])] == index_of<Law>()) ls.ks.push_back(k);
          if (ls.ks.size() > ls.row_start.back()) {
            ls.rows.push_back(static_cast<std::uint32_t>(i));
            ls.row_start.push_back(static_cast<std::uint32_t>(ls.ks.size()));
          }
        }
      });
    }
    partition_dirty_ = false;
    if (mesh_active_stale_ || mesh_active_.size() != s.p.size()) find_mesh_active(s);
    if (budget_) row_budget_.resize(s.p.size());
    DEMCAL_ASSERT(s.wall_near.start.size() == s.p.size() + 1,
                  "the wall near list was not built for these spheres");
    for_each_law([&]<class Law>() {
      DEMCAL_ASSERT(!of<Law>().walls || of<Law>().wh.size() == s.wall_near.walls.size(),
                    "wall histories not aligned with the wall near list");
    });
    DEMCAL_ASSERT(!budget_ || wb_.size() == s.wall_near.walls.size(),
                  "wall budget slots not aligned with the wall near list");
  }

  template <bool B> void run(EngineState& s) {
    s.pair_force.resize(s.list.pairs());
    // 1. Pair forces into the pair buffer: each pair is computed once and written to its own slot.
    if (single_pair_ >= 0) {
      with_law(single_pair_, [&]<class Law>() { pair_rows<Law, B>(s); });
    } else {
      if constexpr (B) std::fill(row_budget_.begin(), row_budget_.end(), EnergyLedger{});
      for_each_law([&]<class Law>() {
        if (of<Law>().pairs) pair_ranges<Law, B>(s);
      });
    }
    // 2. Gather per particle in a fixed order, add walls, meshes and gravity.
    if (single_wall_ >= 0)
      with_law(single_wall_, [&]<class Law>() { gather<B, Law>(s); });
    else
      gather<B, Laws...>(s);
  }

  /// The last step's half of the work (BudgetSlot) at the relative velocity dv + lever x n_old of
  /// the contact points (dv of the centres, or of the centre and the wall surface; lever the sum of
  /// w r_c of the bodies) and the relative spin wrel: the normal dashpot's f_d v_n dt / 2 (v_n =
  /// v_rel . n > 0 approaching), the work on the tangential element (spring, dashpot and slider)
  /// -F_t . v_rel dt / 2, rolling resistance's -M_r . w_rel dt / 2 and, for plastic laws, the work
  /// on the normal spring f_s v_n dt / 2.
  template <class Law>
  static void book_old(const BudgetSlot& b, const Vec3& dv, const Vec3& lever, const Vec3& wrel,
                       double dt, EnergyLedger& acc) {
    const double h = 0.5 * dt, vn = dot(dv, b.n);
    acc.normal_damping += h * vn * b.fd;
    acc.tangential_work -= h * dot(b.ft, dv + cross(lever, b.n));
    acc.rolling -= h * dot(b.mr, wrel);
    if constexpr (Law::plastic) acc.spring_work += h * vn * b.fs;
  }
  /// Books one contact's step into acc [J] (BudgetSlot, book_old): both halves of the trapezoidal
  /// work and the tangential dashpot's c_t |v_t|^2 dt while sticking (a rate at the step's force
  /// and half-step velocity; it only splits the tangential loss between dashpot and friction),
  /// then keeps this step's forces, torque and normal.
  template <class Law>
  static void book(BudgetSlot& b, const ContactForce& cf, const ContactKinematics& c,
                   const Vec3& dv, const Vec3& lever, const Vec3& mr, const Vec3& wrel,
                   EnergyLedger& acc) {
    book_old<Law>(b, dv, lever, wrel, c.dt, acc);
    const double h = 0.5 * c.dt, vn = dot(c.vrel, c.n);
    acc.normal_damping += h * vn * cf.fn_damp;
    acc.tangential_work -= h * dot(cf.ft, c.vrel);
    acc.rolling -= h * dot(mr, wrel);
    if constexpr (Law::plastic) acc.spring_work += h * vn * cf.fn_spring;
    acc.tangential_damping += c.dt * cf.pt_damp;
    b = {cf.fn_spring, cf.fn_damp, cf.ft, mr, c.n};
  }
  /// A contact that opened during the step: the last half step (F(t_n+1) = 0), a clear slot.
  template <class Law>
  static void close(BudgetSlot& b, const Vec3& dv, const Vec3& lever, const Vec3& wrel, double dt,
                    EnergyLedger& acc) {
    book_old<Law>(b, dv, lever, wrel, dt, acc);
    b = BudgetSlot{};
  }

  /// One listed pair (i, j = L.j[k]) with its law: force and both torques into the pair buffer,
  /// history (and budget slot) updated, the step's work added to acc.
  template <class Law, bool B>
  static void pair(const Particles& p, const NeighborList& L, const Row& a,
                   const typename Law::Params* row, std::uint32_t k, double dt, PairForce* pf,
                   typename Law::History* hist, BudgetSlot* pb, std::uint8_t* open,
                   EnergyLedger& acc) {
    const std::uint32_t j = L.j[k];
    const double rsum = a.r + p.r[j];
    if (norm2(p.x[j] - a.x) >= rsum * rsum) {
      hist[k] = typename Law::History{};
      pf[k] = PairForce{};
      if constexpr (B) {
        if (open[k]) {
          close<Law>(pb[k], a.v - p.v[j], a.w * a.r + p.w[j] * p.r[j], a.w - p.w[j], dt, acc);
          open[k] = 0;
        }
      }
      return;
    }
    const PairIn<double> in{a.x, p.x[j], a.v, p.v[j], a.w,     p.w[j],
                            a.r, p.r[j], a.m, p.m[j], a.inv_i, p.inv_i[j]};
    const PairOut<double> o =
        contact<Law, double>(row[static_cast<std::size_t>(p.material[j])], in, dt, hist[k]);
    pf[k] = PairForce{o.cf.f, o.ti, o.tj};
    if constexpr (B) {
      book<Law>(pb[k], o.cf, o.c, a.v - p.v[j], a.w * o.rci + p.w[j] * o.rcj, o.mr, o.wrel, acc);
      open[k] = 1;
    }
  }

  /// The two spheres of a touching pair (|x_j - x_i| < r_i + r_j), one pair or one per lane.
  template <class R> struct PairIn {
    V3<R> xi, xj, vi, vj, wi, wj;
    R ri, rj, mi, mj, inv_ii, inv_ij;
  };
  /// A touching pair's kinematics and law result, and the torques on i and j.
  template <class R> struct PairOut {
    ContactKinematicsT<R> c;
    ContactForceT<R> cf;
    V3<R> wrel, mr, ti, tj;
    R rci, rcj; // lever arms r - delta/2 of i and j [m]
  };

  /// The contact of a touching pair (R = double) or of a lane of them (R = Lanes, with a law
  /// whose eval is a template over R): ContactKinematics, the law, rolling resistance.
  template <class Law, class R>
  [[gnu::always_inline]] static PairOut<R>
  contact(const typename Law::Params& prm, const PairIn<R>& in, double dt,
          typename HistoryOf<Law, R>::type& h) requires(std::is_same_v<R, double> ||
                                                        LanesLaw<Law>) {
    const V3<R> d = in.xj - in.xi;
    const R rsum = in.ri + in.rj;
    const R dist = sqrt_of(norm2(d));
    const R delta = rsum - dist;
    const V3<R> nrm = d * (1.0 / dist);
    const R rci = in.ri - 0.5 * delta, rcj = in.rj - 0.5 * delta;
    const V3<R> vrel = in.vi - in.vj + cross(in.wi * rci + in.wj * rcj, nrm);
    const ContactKinematicsT<R> c{
        delta, nrm, vrel, in.ri * in.rj / rsum, in.mi * in.mj / (in.mi + in.mj), dt};
    const ContactForceT<R> cf = Law::eval(prm, c, h);
    const V3<R> nxf = cross(nrm, cf.f);
    const V3<R> wrel = in.wi - in.wj;
    const V3<R> mr =
        rolling_torque(prm.mu_r, cf.fn, c.Rstar, wrel, R(1.0) / (in.inv_ii + in.inv_ij), dt);
    return {c, cf, wrel, mr, nxf * rci + mr, nxf * rcj - mr, rci, rcj};
  }

  /// All pairs, row by row: the loop of a run whose particle pairs all use Law.
  /// A law whose eval is a template over the real type (LanesLaw) runs without the energy budget
  /// in two passes per chunk of kRowChunk rows: the first clears the listed pairs that are apart
  /// and lists the touching ones (row, list index), grouped by material pair; the second runs
  /// those kLanes at a time (lanes.hpp), the last few of a group one by one. Every pair writes
  /// only its own slots, and a lane computes what the scalar code does, bit for bit.
  template <class Law, bool B> void pair_rows(EngineState& s) {
    const Particles& p = s.p;
    const std::size_t n = p.size();
    const NeighborList& L = s.list;
    const double dt = s.dt;
    PairForce* pf = s.pair_force.data();
    LawState<Law>& ls = of<Law>();
    typename Law::History* hist = ls.ph.data();
    const typename Law::Params* prm = ls.pp.data();
    if constexpr (!B && LanesLaw<Law>) {
      touch_row_.resize(2 * L.pairs());
      touch_pair_.resize(2 * L.pairs());
      // After a rebuild (or a checkpoint load, or another loop's step) no slot is known to be
      // clear: every apart pair clears its slots once.
      if (touched_.size() != L.pairs() || touched_stale_) {
        touched_.assign(L.pairs(), 1);
        pair_row_.resize(L.pairs());
        for (std::size_t i = 0; i < n; ++i)
          std::fill(pair_row_.begin() + L.offset[i], pair_row_.begin() + L.offset[i + 1],
                    static_cast<std::uint32_t>(i));
      }
      touched_stale_ = false;
      std::uint8_t* touched = touched_.data();
      const std::size_t chunks = (n + kRowChunk - 1) / kRowChunk;
      // The threads' split of the chunks (balanced_split; never their results): a chunk costs a
      // distance test per listed pair, its rows' loads, and a law evaluation per touching pair
      // (about 16 distance tests, by callgrind's count of instructions), as many as it had the
      // step before.
      chunk_found_.resize(chunks, 0);
      chunk_cost_.resize(chunks + 1);
      chunk_cost_[0] = 0;
      for (std::size_t c = 0; c < chunks; ++c) {
        const std::size_t lo = c * kRowChunk, hi = std::min(n, lo + kRowChunk);
        chunk_cost_[c + 1] = chunk_cost_[c] + (L.offset[hi] - L.offset[lo]) + (hi - lo) +
                             16 * std::size_t{chunk_found_[c]};
      }
      const int nt = loop_threads(n);
      const std::vector<std::size_t> split = balanced_split(
          chunks, static_cast<std::size_t>(nt), [&](std::size_t c) { return chunk_cost_[c]; });
#pragma omp parallel num_threads(nt) if (nt > 1)
      each_range(static_cast<std::size_t>(nt), [&](std::size_t r) {
        for (std::size_t c = split[r]; c < split[r + 1]; ++c)
          pair_chunk<Law>(p, L, prm, c, dt, pf, hist, touched);
      });
    } else {
      touched_stale_ = true;
      BudgetSlot* pb = pb_.data();
      std::uint8_t* open = pb_open_.data();
      EnergyLedger* rb = row_budget_.data();
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
      for (std::size_t i = 0; i < n; ++i) {
        const Row a{p.x[i], p.v[i], p.w[i], p.r[i], p.m[i], p.inv_i[i]};
        const typename Law::Params* row = prm + material(p, i) * nm_;
        [[maybe_unused]] EnergyLedger acc{};
        for (std::uint32_t k = L.offset[i]; k < L.offset[i + 1]; ++k)
          pair<Law, B>(p, L, a, row, k, dt, pf, hist, pb, open, acc);
        if constexpr (B) rb[i] = acc;
      }
    }
  }

  /// pair_rows' two passes over the rows of chunk c. The touching pairs are listed in the
  /// chunk's share of the scratch (its list range, twice: as found, then grouped).
  template <class Law>
  void pair_chunk(const Particles& p, const NeighborList& L, const typename Law::Params* prm,
                  std::size_t c, double dt, PairForce* pf, typename Law::History* hist,
                  std::uint8_t* touched) {
    const std::size_t n = p.size(), nm = nm_;
    const std::size_t i_begin = c * kRowChunk, i_end = std::min(n, i_begin + kRowChunk);
    const std::uint32_t first = L.offset[i_begin];
    std::uint32_t* trow = touch_row_.data() + 2 * static_cast<std::size_t>(first);
    std::uint32_t* tpair = touch_pair_.data() + 2 * static_cast<std::size_t>(first);
    const std::uint32_t last = L.offset[i_end];
    const std::uint32_t* prow = pair_row_.data();
    const std::uint32_t* pj = L.j.data();
    std::uint32_t found = 0;
    // Whether a listed pair touches is not predictable, so every pair is listed and only a
    // touching one counted. An apart pair's force slot and history stay cleared from the step it
    // opened (touched holds the last step's answer), which rarely happens: its slots are not
    // written again every step.
    auto sort_pair = [&](std::uint32_t k, bool touches) {
      trow[found] = prow[k];
      tpair[found] = k;
      found += touches ? 1u : 0u;
      if (!touches && touched[k]) {
        pf[k] = PairForce{};
        hist[k] = typename Law::History{};
      }
      touched[k] = touches ? 1 : 0;
    };
    std::uint32_t kk = first;
    for (; kk + kLanes <= last; kk += kLanes) {
      const Vec3L<Lanes> d =
          gather_lanes(p.x.data(), pj + kk) - gather_lanes(p.x.data(), prow + kk);
      const Lanes rsum = gather_lanes(p.r.data(), prow + kk) + gather_lanes(p.r.data(), pj + kk);
      const Lanes::mask_type touches = norm2(d) < rsum * rsum;
      for (std::size_t l = 0; l < kLanes; ++l)
        sort_pair(kk + static_cast<std::uint32_t>(l), touches[l]);
    }
    for (; kk < last; ++kk) {
      const std::uint32_t i = prow[kk], j = pj[kk];
      const double rsum = p.r[i] + p.r[j];
      sort_pair(kk, norm2(p.x[j] - p.x[i]) < rsum * rsum);
    }
    chunk_found_[c] = found;
    // Groups of one material pair (one parameter set per lane group), each in list order.
    std::uint32_t* grow = trow;
    std::uint32_t* gpair = tpair;
    std::uint32_t group_start[kMaxGroups + 1] = {};
    std::size_t groups = 1;
    group_start[1] = found;
    if (nm > 1) {
      const std::size_t ng = nm * nm;
      groups = ng <= kMaxGroups ? ng : 0;
      if (groups > 0) {
        std::uint32_t count[kMaxGroups + 1] = {};
        for (std::uint32_t q = 0; q < found; ++q)
          ++count[1 + pair_index(p, trow[q], L.j[tpair[q]], nm)];
        for (std::size_t g = 0; g < groups; ++g)
          group_start[g + 1] = group_start[g] + count[g + 1];
        std::uint32_t next[kMaxGroups];
        std::copy(group_start, group_start + groups, next);
        grow = trow + found;
        gpair = tpair + found;
        for (std::uint32_t q = 0; q < found; ++q) {
          const std::uint32_t slot = next[pair_index(p, trow[q], L.j[tpair[q]], nm)]++;
          grow[slot] = trow[q];
          gpair[slot] = tpair[q];
        }
      }
    }
    auto one = [&](std::uint32_t q) {
      const std::uint32_t i = grow[q], k = gpair[q], j = L.j[k];
      const PairIn<double> in{p.x[i], p.x[j], p.v[i], p.v[j], p.w[i],     p.w[j],
                              p.r[i], p.r[j], p.m[i], p.m[j], p.inv_i[i], p.inv_i[j]};
      const PairOut<double> o = contact<Law, double>(prm[pair_index(p, i, j, nm)], in, dt, hist[k]);
      pf[k] = PairForce{o.cf.f, o.ti, o.tj};
    };
    if (groups == 0) {
      // More materials than the grouping table holds: one pair at a time.
      for (std::uint32_t q = 0; q < found; ++q)
        one(q);
      return;
    }
    std::uint32_t jl[kLanes];
    for (std::size_t g = 0; g < groups; ++g) {
      std::uint32_t q = group_start[g];
      const std::uint32_t end = group_start[g + 1];
      for (; q + kLanes <= end; q += kLanes) {
        const std::uint32_t* il = grow + q;
        const std::uint32_t* kl = gpair + q;
        for (std::size_t l = 0; l < kLanes; ++l)
          jl[l] = L.j[kl[l]];
        const PairIn<Lanes> in{gather_lanes(p.x.data(), il),     gather_lanes(p.x.data(), jl),
                               gather_lanes(p.v.data(), il),     gather_lanes(p.v.data(), jl),
                               gather_lanes(p.w.data(), il),     gather_lanes(p.w.data(), jl),
                               gather_lanes(p.r.data(), il),     gather_lanes(p.r.data(), jl),
                               gather_lanes(p.m.data(), il),     gather_lanes(p.m.data(), jl),
                               gather_lanes(p.inv_i.data(), il), gather_lanes(p.inv_i.data(), jl)};
        typename HistoryOf<Law, Lanes>::type h = Law::load(hist, kl);
        const PairOut<Lanes> o =
            contact<Law, Lanes>(prm[pair_index(p, il[0], jl[0], nm)], in, dt, h);
        Law::store(hist, kl, h);
        for (std::size_t l = 0; l < kLanes; ++l)
          pf[kl[l]] = PairForce{lane(o.cf.f, l), lane(o.ti, l), lane(o.tj, l)};
      }
      for (; q < end; ++q)
        one(q);
    }
  }

  /// Law's range of the pairs (several laws share the particle pairs), row by row.
  template <class Law, bool B> void pair_ranges(EngineState& s) {
    const Particles& p = s.p;
    const std::size_t n = p.size();
    const NeighborList& L = s.list;
    const double dt = s.dt;
    PairForce* pf = s.pair_force.data();
    LawState<Law>& ls = of<Law>();
    typename Law::History* hist = ls.ph.data();
    const typename Law::Params* prm = ls.pp.data();
    BudgetSlot* pb = pb_.data();
    std::uint8_t* open = pb_open_.data();
    EnergyLedger* rb = row_budget_.data();
    const std::uint32_t *rows = ls.rows.data(), *start = ls.row_start.data(), *ks = ls.ks.data();
    const std::size_t nr = ls.rows.size();
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
    for (std::size_t r = 0; r < nr; ++r) {
      const std::size_t i = rows[r];
      const Row a{p.x[i], p.v[i], p.w[i], p.r[i], p.m[i], p.inv_i[i]};
      const typename Law::Params* row = prm + material(p, i) * nm_;
      [[maybe_unused]] EnergyLedger acc{};
      for (std::uint32_t q = start[r]; q < start[r + 1]; ++q)
        pair<Law, B>(p, L, a, row, ks[q], dt, pf, hist, pb, open, acc);
      if constexpr (B) rb[i] += acc;
    }
  }

  /// Per particle in a fixed order: own pairs, partner pairs, then the walls and meshes of each
  /// law in Ws (each with its law's instantiation) and gravity; wall and mesh reactions and the
  /// budget summed per fixed-size block, then over the blocks in order.
  template <bool B, class... Ws> void gather(EngineState& s) {
    Particles& p = s.p;
    const std::size_t n = p.size();
    const NeighborList& L = s.list;
    const double dt = s.dt;
    const PairForce* pf = s.pair_force.data();
    const std::size_t nw = s.walls.size(), nmesh = s.meshes.size(), ns = nw + nmesh;
    const std::size_t nblocks = (n + kBlock - 1) / kBlock;
    s.block_sums.assign(nblocks * ns, WallSums{});
    if constexpr (B) block_budget_.assign(nblocks, EnergyLedger{});
    const Vec3 g = s.gravity;
    const bool masked = s.mesh_near_lists && nmesh <= 64;
    // Static, as every loop over the spheres of a step: each thread then finds its spheres, pairs
    // and blocks in its own cache from the last loop and the last step (dynamic schedules moved
    // them between cores every step, and two threads ran no faster than one: bench/README.md).
    // The sums stay per block, so the schedule does not change the result.
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
    for (std::size_t b = 0; b < nblocks; ++b) {
      WallSums* sums = s.block_sums.data() + b * ns;
      const std::size_t end = std::min(n, (b + 1) * kBlock);
      MeshContact found[kMeshSlots];
      [[maybe_unused]] EnergyLedger block{};
      for (std::size_t i = b * kBlock; i < end; ++i) {
        Vec3 f = g * p.mg[i], t{};
        for (std::uint32_t k = L.offset[i]; k < L.offset[i + 1]; ++k) {
          f += pf[k].f;
          t += pf[k].ti;
        }
        for (std::uint32_t q = L.t_offset[i]; q < L.t_offset[i + 1]; ++q) {
          const PairForce& e = pf[L.t_pair[q]];
          f -= e.f;
          t += e.tj;
        }
        const double ri = p.r[i];
        const std::size_t mat = material(p, i), mrow = mat * nm_;
        std::uint64_t active = mesh_active_[i];
        [[maybe_unused]] EnergyLedger& acc = block;
        if constexpr (B) block += row_budget_[i];
        // One wall-type contact (analytic or mesh) on sphere i; adds the reaction to sum.
        auto contact = [&]<class Law>(double delta, const Vec3& nrm, const Vec3& point,
                                      const Vec3& v_surf, const Vec3& w_wall, int wall_mat,
                                      const Vec3& tpoint, typename Law::History& h,
                                      [[maybe_unused]] BudgetSlot* bs, WallSums& sum) {
          const double rc = ri - 0.5 * delta;
          const Vec3 vrel = p.v[i] + cross(p.w[i] * rc, nrm) - v_surf;
          const ContactKinematics c{delta, nrm, vrel, ri, p.m[i], dt};
          const typename Law::Params& prm = of<Law>().wp[mrow + static_cast<std::size_t>(wall_mat)];
          const ContactForce cf = Law::eval(prm, c, h);
          const Vec3 wrel = p.w[i] - w_wall;
          const Vec3 mr = rolling_torque(prm.mu_r, cf.fn, ri, wrel, 1.0 / p.inv_i[i], dt);
          f += cf.f;
          t += cross(nrm, cf.f) * rc + mr;
          sum.f -= cf.f;
          sum.t += cross(point - tpoint, -cf.f) - mr;
          if constexpr (B) {
            book<Law>(*bs, cf, c, p.v[i] - v_surf, p.w[i] * rc, mr, wrel, acc);
            // What the contact gives the particle through the wall's own motion: F . v_surf at
            // the contact point plus M_r . w_wall (docs/physics.md, "Energy budget").
            acc.wall_work += dt * (dot(cf.f, v_surf) + dot(mr, w_wall));
          }
        };
        auto walls_of = [&]<class Law>() {
          LawState<Law>& ls = of<Law>();
          typename Law::History* wh = ls.wh.data();
          // The sphere's near walls (ascending, as the law's wall list is): with one wall law for
          // the run it serves them all; otherwise the law's own are those of its served table.
          const WallNearList& near = s.wall_near;
          for (std::uint32_t e = near.start[i]; e < near.start[i + 1]; ++e) {
            const std::size_t w = near.walls[e];
            if constexpr (sizeof...(Ws) != 1)
              if (!ls.wall_served[mat * nw + w]) continue;
            const Wall& wall = s.walls[w];
            typename Law::History& h = wh[e];
            BudgetSlot* bs = nullptr;
            [[maybe_unused]] std::uint8_t* open = nullptr;
            if constexpr (B) {
              bs = wb_.data() + e;
              open = wb_open_.data() + e;
            }
            const WallContact wc = wall.closest(p.x[i], ri);
            if (!(wc.delta > 0.0)) {
              h = typename Law::History{};
              if constexpr (B) {
                if (*open) {
                  close<Law>(*bs, p.v[i] - wall.surface_velocity(p.x[i] + bs->n * ri), p.w[i] * ri,
                             p.w[i] - wall.angular_velocity(), dt, acc);
                  *open = 0;
                }
              }
              continue;
            }
            contact.template operator()<Law>(
                wc.delta, wc.n, wc.point, wall.surface_velocity(wc.point), wall.angular_velocity(),
                wall.material, wall.current_torque_point, h, bs, sums[w]);
            if constexpr (B) *open = 1;
          }
        };
        auto meshes_of = [&]<class Law>() {
          using Slot = typename LawState<Law>::MeshSlot;
          LawState<Law>& ls = of<Law>();
          auto one = [&](const std::size_t q) {
            const std::uint64_t bit = std::uint64_t{1} << (q & 63);
            if (!(active & bit)) return;
            const MeshWall& mw = s.meshes[q];
            Slot* slots = ls.mh.data() + (q * n + i) * kMeshSlots;
            const std::size_t nc =
                std::min(near_mesh_contacts(s, q, i, found, kMeshSlots), kMeshSlots);
            // No contact now and none last step: its slots (and budget slots, reset with them)
            // are empty already. Most spheres of a mixer are away from a given mesh, and
            // rewriting their empty slots every step was a tenth of the gather.
            if (nc == 0 && std::all_of(slots, slots + kMeshSlots,
                                       [](const Slot& sl) { return sl.feature == kNoFeature; })) {
              if (masked && s.mesh_near[q].count(i) == 0) active &= ~bit;
              return;
            }
            // Histories follow their feature; a contact that slid onto a neighbouring feature
            // (the next triangle, or the shared edge) inherits the spring of the one it came from.
            Slot next[kMeshSlots];
            bool used[kMeshSlots] = {false, false, false, false};
            [[maybe_unused]] int came_from[kMeshSlots] = {-1, -1, -1, -1};
            for (std::size_t c = 0; c < nc; ++c) {
              next[c] = {found[c].feature_id, typename Law::History{}};
              int match = -1;
              for (std::size_t o = 0; o < kMeshSlots && match < 0; ++o)
                if (!used[o] && slots[o].feature == found[c].feature_id)
                  match = static_cast<int>(o);
              for (std::size_t o = 0; o < kMeshSlots && match < 0; ++o)
                if (!used[o] && slots[o].feature != kNoFeature &&
                    mw.grid->mesh().features_touch(slots[o].feature, found[c].feature_id))
                  match = static_cast<int>(o);
              if (match >= 0) {
                used[match] = true;
                next[c].h = slots[match].h;
                came_from[c] = match;
              }
            }
            BudgetSlot* bslots = nullptr;
            if constexpr (B) {
              // Budget slots follow their histories; those left behind belong to opened contacts.
              bslots = mb_.data() + (q * n + i) * kMeshSlots;
              BudgetSlot old[kMeshSlots];
              for (std::size_t o = 0; o < kMeshSlots; ++o) {
                old[o] = bslots[o];
                if (used[o] || slots[o].feature == kNoFeature) continue;
                close<Law>(old[o], p.v[i] - mw.pose.surface_velocity(p.x[i] + old[o].n * ri),
                           p.w[i] * ri, p.w[i] - mw.pose.angular_velocity(), dt, acc);
              }
              for (std::size_t c = 0; c < kMeshSlots; ++c)
                bslots[c] = c < nc && came_from[c] >= 0
                                ? old[static_cast<std::size_t>(came_from[c])]
                                : BudgetSlot{};
            }
            for (std::size_t c = 0; c < nc; ++c) {
              const MeshContact wc = mw.pose.to_world(found[c]);
              contact.template operator()<Law>(
                  wc.delta, wc.n, wc.point, mw.pose.surface_velocity(wc.point),
                  mw.pose.angular_velocity(), mw.material, mw.current_torque_point, next[c].h,
                  B ? bslots + c : nullptr, sums[nw + q]);
            }
            for (std::size_t c = 0; c < kMeshSlots; ++c)
              slots[c] = c < nc ? next[c] : Slot{};
            if (masked && nc == 0 && s.mesh_near[q].count(i) == 0) active &= ~bit;
          };
          each<sizeof...(Ws) == 1>(ls.mesh_list[mat], nmesh, one);
        };
        (walls_of.template operator()<Ws>(), ...);
        (meshes_of.template operator()<Ws>(), ...);
        mesh_active_[i] = active;
        p.f[i] = f;
        p.t[i] = t;
      }
      if constexpr (B) block_budget_[b] = block;
    }
    for (std::size_t w = 0; w < ns; ++w) {
      Vec3 f{}, t{};
      for (std::size_t b = 0; b < nblocks; ++b) {
        f += s.block_sums[b * ns + w].f;
        t += s.block_sums[b * ns + w].t;
      }
      if (w < nw) {
        s.walls[w].force = f;
        s.walls[w].torque = t;
      } else {
        s.meshes[w - nw].force = f;
        s.meshes[w - nw].torque = t;
      }
    }
    if constexpr (B) {
      EnergyLedger step;
      for (const EnergyLedger& e : block_budget_)
        step += e;
      if (s.book_energy) s.energy += step;
    }
  }

  std::size_t nm_;
  std::vector<int> pair_law_, wall_law_; // materials x materials: law index, -1 unused
  bool budget_;
  int single_pair_, single_wall_; // the one law of all pairs / all wall contacts, -1 if several
  std::tuple<LawState<Laws>...> state_;
  bool lists_built_ = false, partition_dirty_ = true;
  std::size_t listed_walls_ = 0, listed_meshes_ = 0;
  // Energy budget: slots aligned with the pair list, walls x spheres, meshes x spheres x slots;
  // per-step scratch per sphere row and per block.
  std::vector<BudgetSlot> pb_, wb_, mb_, mb_spare_;
  std::vector<std::uint8_t> pb_open_, wb_open_; // the slot holds a contact of the last step
  std::vector<EnergyLedger> row_budget_, block_budget_;
  // pair_chunk's touching pairs of the step (row, list index), twice the list: found, grouped;
  // whether each listed pair touched at its last step (1 where unknown: touched_stale_).
  std::vector<std::uint32_t> touch_row_, touch_pair_;
  // Touching pairs per row chunk at the last step, and the chunks' cumulative cost estimate.
  std::vector<std::uint32_t> chunk_found_;
  std::vector<std::size_t> chunk_cost_;
  std::vector<std::uint8_t> touched_;
  bool touched_stale_ = true;
  std::vector<std::uint64_t> mesh_active_; // find_mesh_active
  bool mesh_active_stale_ = true;
  bool mesh_carried_ = false;           // mesh_active_ holds the words remap carried the slots of
  std::vector<std::uint32_t> pair_row_; // the row (sphere i) of each listed pair
};

} // namespace demcal::engine
