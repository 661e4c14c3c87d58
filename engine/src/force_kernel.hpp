#pragma once
// The generic contact loop, written once and instantiated per contact law (HOOMD-blue style).
#include <cmath>
#include <limits>
#include <memory>

#include "demcal/engine/contact_laws.hpp"
#include "demcal/util/error.hpp"
#include "state.hpp"

namespace demcal::engine {

template <class PairLaw, class WallLaw> class ForceKernelT final : public ForceKernel {
public:
  using PP = typename PairLaw::Params;
  using PH = typename PairLaw::History;
  using WP = typename WallLaw::Params;
  using WH = typename WallLaw::History;

  ForceKernelT(std::vector<PP> pair_params, std::vector<WP> wall_params, std::size_t n_materials)
      : pp_(std::move(pair_params)), wp_(std::move(wall_params)), nm_(n_materials) {}

  void compute(EngineState& s) override {
    Particles& p = s.p;
    const std::size_t n = p.size();
    const NeighborList& L = s.list;
    const double dt = s.dt;
    s.pair_force.resize(L.pairs());
    PairForce* pf = s.pair_force.data();
    PH* hist = ph_.data();

    // 1. Pair forces into the pair buffer: each pair is computed once and written to its own slot.
#pragma omp parallel for schedule(dynamic, 256) if (n >= kParallelMin)
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 xi = p.x[i], vi = p.v[i], wi = p.w[i];
      const double ri = p.r[i], mi = p.m[i], inv_ii = p.inv_i[i];
      const std::size_t row = static_cast<std::size_t>(p.material[i]) * nm_;
      for (std::uint32_t k = L.offset[i]; k < L.offset[i + 1]; ++k) {
        const std::uint32_t j = L.j[k];
        const Vec3 d = p.x[j] - xi;
        const double rsum = ri + p.r[j];
        const double d2 = norm2(d);
        if (d2 >= rsum * rsum) {
          hist[k] = PH{};
          pf[k] = PairForce{};
          continue;
        }
        const double dist = std::sqrt(d2);
        const double delta = rsum - dist;
        const Vec3 nrm = d * (1.0 / dist);
        const double rci = ri - 0.5 * delta, rcj = p.r[j] - 0.5 * delta;
        const Vec3 wj = p.w[j];
        const Vec3 vrel = vi - p.v[j] + cross(wi * rci + wj * rcj, nrm);
        const double mj = p.m[j];
        const ContactKinematics c{delta, nrm, vrel, ri * p.r[j] / rsum, mi * mj / (mi + mj), dt};
        const PP& prm = pp_[row + static_cast<std::size_t>(p.material[j])];
        const ContactForce cf = PairLaw::eval(prm, c, hist[k]);
        const Vec3 nxf = cross(nrm, cf.f);
        const Vec3 mr =
            rolling_torque(prm.mu_r, cf.fn, c.Rstar, wi - wj, 1.0 / (inv_ii + p.inv_i[j]), dt);
        pf[k] = PairForce{cf.f, nxf * rci + mr, nxf * rcj - mr};
      }
    }

    // 2. Gather per particle in a fixed order, add walls, meshes and gravity; wall and mesh
    //    reactions summed per fixed-size block.
    const std::size_t nw = s.walls.size(), nmesh = s.meshes.size(), ns = nw + nmesh;
    const std::size_t nblocks = (n + kBlock - 1) / kBlock;
    s.block_sums.assign(nblocks * ns, WallSums{});
    WH* wh = wh_.data();
    MeshSlot* mh = mh_.data();
    const Vec3 g = s.gravity;
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
    for (std::size_t b = 0; b < nblocks; ++b) {
      WallSums* sums = s.block_sums.data() + b * ns;
      const std::size_t end = std::min(n, (b + 1) * kBlock);
      MeshContact found[kMeshSlots];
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
        const std::size_t mrow = static_cast<std::size_t>(p.material[i]) * nm_;
        // One wall-type contact (analytic or mesh) on sphere i; adds the reaction to sums[slot].
        auto contact = [&](double delta, const Vec3& nrm, const Vec3& point, const Vec3& v_surf,
                           const Vec3& w_wall, int material, const Vec3& tpoint, WH& h,
                           WallSums& sum) {
          const double rc = ri - 0.5 * delta;
          const Vec3 vrel = p.v[i] + cross(p.w[i] * rc, nrm) - v_surf;
          const ContactKinematics c{delta, nrm, vrel, ri, p.m[i], dt};
          const WP& prm = wp_[mrow + static_cast<std::size_t>(material)];
          const ContactForce cf = WallLaw::eval(prm, c, h);
          const Vec3 mr =
              rolling_torque(prm.mu_r, cf.fn, ri, p.w[i] - w_wall, 1.0 / p.inv_i[i], dt);
          f += cf.f;
          t += cross(nrm, cf.f) * rc + mr;
          sum.f -= cf.f;
          sum.t += cross(point - tpoint, -cf.f) - mr;
        };
        for (std::size_t w = 0; w < nw; ++w) {
          const Wall& wall = s.walls[w];
          WH& h = wh[w * n + i];
          const WallContact wc = wall.closest(p.x[i], ri);
          if (!(wc.delta > 0.0)) {
            h = WH{};
            continue;
          }
          contact(wc.delta, wc.n, wc.point, wall.surface_velocity(wc.point),
                  wall.angular_velocity(), wall.material, wall.current_torque_point, h, sums[w]);
        }
        for (std::size_t q = 0; q < nmesh; ++q) {
          const MeshWall& mw = s.meshes[q];
          MeshSlot* slots = mh + (q * n + i) * kMeshSlots;
          const std::size_t nc = std::min(
              mw.grid->contacts(mw.pose.to_body(p.x[i]), ri, found, kMeshSlots), kMeshSlots);
          // Histories follow their feature; a contact that slid onto a neighbouring feature (the
          // next triangle, or the shared edge) inherits the spring of the one it came from.
          MeshSlot next[kMeshSlots];
          bool used[kMeshSlots] = {false, false, false, false};
          for (std::size_t c = 0; c < nc; ++c) {
            next[c] = {found[c].feature_id, WH{}};
            int match = -1;
            for (std::size_t o = 0; o < kMeshSlots && match < 0; ++o)
              if (!used[o] && slots[o].feature == found[c].feature_id) match = static_cast<int>(o);
            for (std::size_t o = 0; o < kMeshSlots && match < 0; ++o)
              if (!used[o] && slots[o].feature != kNoFeature &&
                  mw.grid->mesh().features_touch(slots[o].feature, found[c].feature_id))
                match = static_cast<int>(o);
            if (match >= 0) {
              used[match] = true;
              next[c].h = slots[match].h;
            }
          }
          for (std::size_t c = 0; c < nc; ++c) {
            const MeshContact wc = mw.pose.to_world(found[c]);
            contact(wc.delta, wc.n, wc.point, mw.pose.surface_velocity(wc.point),
                    mw.pose.angular_velocity(), mw.material, mw.current_torque_point, next[c].h,
                    sums[nw + q]);
          }
          for (std::size_t c = 0; c < kMeshSlots; ++c)
            slots[c] = c < nc ? next[c] : MeshSlot{};
        }
        p.f[i] = f;
        p.t[i] = t;
      }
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
  }

  void remap(const NeighborList& old_list, const NeighborList& new_list,
             const std::vector<std::uint32_t>& order, std::size_t n_walls,
             std::size_t n_meshes) override {
    const std::size_t n = order.size();
    // Spheres may have been removed (Simulation::remove_bodies): the old count can exceed n.
    const std::size_t n_old = old_list.offset.empty() ? 0 : old_list.offset.size() - 1;
    std::vector<PH> fresh(new_list.pairs());
    if (!ph_.empty()) {
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
      for (std::size_t a = 0; a < n; ++a) {
        const std::uint32_t oa = order[a];
        for (std::uint32_t k = new_list.offset[a]; k < new_list.offset[a + 1]; ++k) {
          const std::uint32_t ob = order[new_list.j[k]];
          // The pair was stored as (min, max) of the old slots; flip when the order swapped.
          const bool swapped = ob < oa;
          const std::int64_t old = swapped ? old_list.find(ob, oa) : old_list.find(oa, ob);
          if (old < 0) continue;
          PH h = ph_[static_cast<std::size_t>(old)];
          if (swapped) h.flip();
          fresh[k] = h;
        }
      }
    }
    ph_.swap(fresh);
    std::vector<WH> wfresh(n_walls * n);
    if (!wh_.empty() && wh_.size() == n_walls * n_old)
      for (std::size_t w = 0; w < n_walls; ++w)
        for (std::size_t a = 0; a < n; ++a)
          wfresh[w * n + a] = wh_[w * n_old + order[a]];
    wh_.swap(wfresh);
    std::vector<MeshSlot> mfresh(n_meshes * n * kMeshSlots);
    if (!mh_.empty() && mh_.size() == n_meshes * n_old * kMeshSlots)
      for (std::size_t q = 0; q < n_meshes; ++q)
        for (std::size_t a = 0; a < n; ++a)
          for (std::size_t c = 0; c < kMeshSlots; ++c)
            mfresh[(q * n + a) * kMeshSlots + c] = mh_[(q * n_old + order[a]) * kMeshSlots + c];
    mh_.swap(mfresh);
  }

  double elastic_energy(const EngineState& s) const override {
    const Particles& p = s.p;
    const NeighborList& L = s.list;
    double e = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      for (std::uint32_t k = L.offset[i]; k < L.offset[i + 1]; ++k) {
        const std::uint32_t j = L.j[k];
        const double delta = p.r[i] + p.r[j] - norm(p.x[j] - p.x[i]);
        if (delta <= 0.0) continue;
        const PP& prm = pp_[static_cast<std::size_t>(p.material[i]) * nm_ +
                            static_cast<std::size_t>(p.material[j])];
        e += PairLaw::elastic_energy(prm, delta, p.r[i] * p.r[j] / (p.r[i] + p.r[j]), ph_[k]);
      }
      for (std::size_t w = 0; w < s.walls.size(); ++w) {
        const WallContact wc = s.walls[w].closest(p.x[i], p.r[i]);
        if (!(wc.delta > 0.0)) continue;
        const WP& prm = wp_[static_cast<std::size_t>(p.material[i]) * nm_ +
                            static_cast<std::size_t>(s.walls[w].material)];
        e += WallLaw::elastic_energy(prm, wc.delta, p.r[i], wh_[w * p.size() + i]);
      }
      for (std::size_t q = 0; q < s.meshes.size(); ++q) {
        const MeshWall& mw = s.meshes[q];
        MeshContact found[kMeshSlots];
        const std::size_t nc = std::min(
            mw.grid->contacts(mw.pose.to_body(p.x[i]), p.r[i], found, kMeshSlots), kMeshSlots);
        const WP& prm = wp_[static_cast<std::size_t>(p.material[i]) * nm_ +
                            static_cast<std::size_t>(mw.material)];
        for (std::size_t c = 0; c < nc; ++c) {
          const MeshSlot* slots = mh_.data() + (q * p.size() + i) * kMeshSlots;
          WH h{};
          for (std::size_t o = 0; o < kMeshSlots; ++o)
            if (slots[o].feature == found[c].feature_id) h = slots[o].h;
          e += WallLaw::elastic_energy(prm, found[c].delta, p.r[i], h);
        }
      }
    }
    return e;
  }

  void save(std::vector<char>& out) const override {
    put(out, ph_);
    put(out, wh_);
    put(out, mh_);
  }

  void load(const char*& in, const char* end) override {
    if (!get(in, end, ph_) || !get(in, end, wh_) || !get(in, end, mh_))
      throw InputError("checkpoint truncated in the contact histories");
  }

  std::string signature() const override {
    return std::string(PairLaw::name) + "/" + WallLaw::name + "/" + std::to_string(sizeof(PH)) +
           "/" + std::to_string(sizeof(WH));
  }

  std::size_t active_contacts() const override {
    std::size_t c = 0;
    for (const PH& h : ph_)
      c += h.active() ? 1 : 0;
    for (const WH& h : wh_)
      c += h.active() ? 1 : 0;
    for (const MeshSlot& m : mh_)
      c += m.feature != kNoFeature ? 1 : 0;
    return c;
  }

  double min_contact_time(const EngineState& s, double speed) const override {
    // Smallest radius and mass per particle material; the shortest contact is between the
    // smallest bodies (t_c ~ m*^(2/5) R*^(-1/5) falls with size).
    const Particles& p = s.p;
    std::vector<double> rmin(nm_, std::numeric_limits<double>::infinity()), mmin = rmin;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const auto m = static_cast<std::size_t>(p.material[i]);
      rmin[m] = std::min(rmin[m], p.r[i]);
      mmin[m] = std::min(mmin[m], p.m[i]);
    }
    double tc = std::numeric_limits<double>::infinity();
    for (std::size_t a = 0; a < nm_; ++a) {
      if (!std::isfinite(rmin[a])) continue;
      for (std::size_t b = 0; b < nm_; ++b) {
        if (!std::isfinite(rmin[b]) || !pp_defined(a, b)) continue;
        const double rs = rmin[a] * rmin[b] / (rmin[a] + rmin[b]);
        const double ms = mmin[a] * mmin[b] / (mmin[a] + mmin[b]);
        tc = std::min(tc, PairLaw::contact_time(pp_[a * nm_ + b], rs, ms, speed));
      }
      auto wall_time = [&](int material) {
        const auto wm = static_cast<std::size_t>(material);
        if (wall_defined(a, wm))
          tc = std::min(tc, WallLaw::contact_time(wp_[a * nm_ + wm], rmin[a], mmin[a], speed));
      };
      for (const Wall& w : s.walls)
        wall_time(w.material);
      for (const MeshWall& w : s.meshes)
        wall_time(w.material);
    }
    return tc;
  }

  void set_defined(std::vector<bool> pp_def, std::vector<bool> wall_def) {
    pp_def_ = std::move(pp_def);
    wall_def_ = std::move(wall_def);
  }

private:
  bool pp_defined(std::size_t a, std::size_t b) const {
    return pp_def_[a * nm_ + b];
  }
  bool wall_defined(std::size_t a, std::size_t b) const {
    return wall_def_[a * nm_ + b];
  }

  std::vector<PP> pp_;
  std::vector<WP> wp_;
  std::size_t nm_;
  std::vector<bool> pp_def_, wall_def_;
  std::vector<PH> ph_; // aligned with the neighbour list
  std::vector<WH> wh_; // walls x particles
  struct MeshSlot {
    std::uint64_t feature = kNoFeature;
    WH h{};
  };
  std::vector<MeshSlot> mh_; // meshes x particles x kMeshSlots
};

} // namespace demcal::engine
