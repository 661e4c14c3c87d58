#pragma once
// Contact laws as small structs (HOOMD-blue style). A law provides
//   struct Params   - per material pair, precomputed once per run (effective moduli, damping ...)
//   struct History  - per contact state carried between steps (tangential spring ...)
//   static Params make(const Material&, const Material&, const Interaction&)
//   static ContactForce eval(const Params&, const ContactKinematics&, History&)
//   static double elastic_energy(const Params&, double delta, double Rstar, const History&)
//   static double tangential_energy(const Params&, double delta, double Rstar, const History&)
//   static constexpr bool plastic  - whether the normal spring dissipates (energy budget)
//   static double contact_time(const Params&, double Rstar, double mstar, double speed)
// and the generic, templated contact loop (force_kernel.hpp) is instantiated once per law: each
// material pair's law is chosen once per run, never per contact. To add a law, write such a struct
// and add one row to the registration table in contact_laws.cpp (see ARCHITECTURE.md).
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "demcal/engine/lanes.hpp"
#include "demcal/engine/material.hpp"
#include "demcal/engine/vec3.hpp"

namespace demcal::engine {

/// Geometry and kinematics of one contact (R = double) or of one per lane (R = Lanes,
/// lanes.hpp), as seen from body i.
template <class R> struct ContactKinematicsT {
  R delta;    // normal overlap [m], > 0
  V3<R> n;    // unit normal from i towards j (or towards the wall)
  V3<R> vrel; // velocity of i's contact point relative to j's [m/s]
  R Rstar;    // effective radius R* = r_i r_j/(r_i + r_j) [m] (r_i at a wall)
  R mstar;    // effective mass m* = m_i m_j/(m_i + m_j) [kg] (m_i at a wall)
  double dt;  // time step [s]
};
using ContactKinematics = ContactKinematicsT<double>;

/// Result of a law: the force on i (the force on j is its negative) and the normal load f_n
/// (positive when repulsive) that the rolling-resistance torque scales with, plus the parts the
/// energy budget books separately (force_kernel.hpp, docs/physics.md "Energy budget"): the normal
/// spring and dashpot forces, f = ft - n (fn_spring + fn_damp) [N], the tangential force ft [N]
/// and the tangential dashpot's dissipation rate c_t |v_t|^2 while the contact sticks (0 while it
/// slides, when the whole tangential loss counts as friction) [W].
template <class R> struct ContactForceT {
  V3<R> f;
  R fn;
  R fn_spring = R(0.0);
  R fn_damp = R(0.0);
  V3<R> ft{};
  R pt_damp = R(0.0);
};
using ContactForce = ContactForceT<double>;

/// Damping factor of the Tsuji-type dashpot, 2 sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2), so that
/// c = factor * sqrt(m* S) with S the tangent stiffness (NOTES.md section 2). Limits: e = 1 gives
/// 0, e -> 0 gives 2 sqrt(5/6).
inline double dashpot_factor(double e) {
  if (e >= 1.0) return 0.0;
  const double two_sqrt_5_6 = 2.0 * std::sqrt(5.0 / 6.0);
  if (e <= 0.0) return two_sqrt_5_6;
  const double l = std::log(e);
  return two_sqrt_5_6 * std::abs(l) / std::sqrt(l * l + std::numbers::pi * std::numbers::pi);
}

/// Tangential spring shared by the laws: the spring xi [m] is kept in the current tangent plane
/// (projected, then rescaled to its previous length, since the contact frame turns with the
/// bodies), incremented by v_t dt; the force is F_t = -S_t xi - c_t v_t with c_t = beta' sqrt(m*
/// S_t), and when |F_t| exceeds the Coulomb limit it is scaled to the limit and xi reset to
/// -(F_t + c_t v_t)/S_t (sliding keeps no excess spring). Returns F_t on i; damp_power is the
/// dashpot's dissipation rate c_t |v_t|^2 [W] while sticking and 0 while sliding.
/// Branch-free (lanes.hpp): both sides are computed and the branch's own is selected.
template <class R>
[[gnu::always_inline]] inline V3<R>
tangential_spring(V3<R>& xi_hist, const ContactKinematicsT<R>& c, const V3<R>& vt, const R& st,
                  double damp, const R& ft_max, R& damp_power) {
  const V3<R> xi0 = xi_hist;
  const R xi2 = norm2(xi0);
  // In the tangent plane, then back to the old length (where both are non-zero).
  const V3<R> in_plane = xi0 - c.n * dot(xi0, c.n);
  const R l2 = norm2(in_plane);
  const V3<R> rescaled = in_plane * sqrt_of(xi2 / l2);
  const V3<R> xi = select(xi2 > 0.0, select(l2 > 0.0, rescaled, in_plane), xi0) + vt * c.dt;
  const R ct = damp * sqrt_of(c.mstar * st);
  const V3<R> ft = -(xi * st) - vt * ct;
  const R ft2 = norm2(ft);
  // Sliding: the force at the Coulomb limit, the spring that gives it with the dashpot.
  const Mask<R> slides = ft2 > ft_max * ft_max;
  const V3<R> ft_slide = select(ft2 > 0.0, ft * (ft_max / sqrt_of(ft2)), V3<R>{});
  const V3<R> xi_slide = select(st > 0.0, -(ft_slide + vt * ct) * (1.0 / st), V3<R>{});
  damp_power = select(slides, R(0.0), ct * norm2(vt));
  xi_hist = select(slides, xi_slide, xi);
  return select(slides, ft_slide, ft);
}

/// Hertz-Mindlin (no-slip) with Coulomb friction and a Tsuji-type dashpot.
///
/// Normal:     F_n = (4/3) E* sqrt(R*) delta^(3/2) + c_n v_n,
///             S_n = dF/d(delta) = 2 E* sqrt(R* delta),  c_n = beta' sqrt(m* S_n)
/// Tangential: S_t = 8 G* sqrt(R* delta),  xi += v_t dt (xi kept in the tangent plane),
///             F_t = -S_t xi - c_t v_t,  c_t = beta' sqrt(m* S_t),  |F_t| <= mu max(F_n, 0)
///             (on sliding, xi is reset so that the spring plus dashpot equals the limit).
/// beta' = dashpot_factor(e). Units: E*, G* [Pa], R* [m], m* [kg], forces [N].
/// This damping reproduces the input restitution for Hertz exactly (checked by test 3 of Chung and
/// Ooi 2011); the normal force is not clipped at zero so that e_out = e_in holds, but the friction
/// limit uses max(F_n, 0).
struct HertzMindlin {
  static constexpr const char* name = "hertz_mindlin";

  struct Params {
    double kn_coef; // (4/3) E* [Pa]
    double sn_coef; // 2 E* [Pa]
    double st_coef; // 8 G* [Pa]
    double damp;    // beta' [-]
    double mu;      // Coulomb friction [-]
    double mu_r;    // rolling friction [-]
    double estar;   // E* [Pa]
  };

  struct History {
    Vec3 xi; // tangential spring displacement [m], in the tangent plane
    /// The same contact seen from the other body (pair stored as (j, i)).
    void flip() { xi = -xi; }
    bool active() const { return xi.x != 0.0 || xi.y != 0.0 || xi.z != 0.0; }
  };
  /// The histories of a lane's contacts (lanes.hpp): the kernel runs touching pairs in lanes.
  template <class R> struct HistoryL { V3<R> xi; };
  template <class R>
  using HistoryT = std::conditional_t<std::is_same_v<R, double>, History, HistoryL<R>>;
  static HistoryL<Lanes> load(const History* h, const std::uint32_t* k) {
    return {gather_lanes(h, k, &History::xi)};
  }
  static void store(History* h, const std::uint32_t* k, const HistoryL<Lanes>& v) {
    for (std::size_t l = 0; l < kLanes; ++l)
      h[k[l]].xi = lane(v.xi, l);
  }

  static Params make(const Material& a, const Material& b, const Interaction& in) {
    const double es = effective_youngs(a, b), gs = effective_shear(a, b);
    return {4.0 / 3.0 * es,      2.0 * es, 8.0 * gs, dashpot_factor(in.restitution), in.friction,
            in.rolling_friction, es};
  }

  template <class R>
  [[gnu::always_inline]] static ContactForceT<R>
  eval(const Params& p, const ContactKinematicsT<R>& c, HistoryT<R>& h) {
    const R sqrt_rd = sqrt_of(c.Rstar * c.delta);
    const R sn = p.sn_coef * sqrt_rd;
    const R st = p.st_coef * sqrt_rd;
    const R vn = dot(c.vrel, c.n);
    const R fs = p.kn_coef * sqrt_rd * c.delta;
    const R fd = p.damp * sqrt_of(c.mstar * sn) * vn;
    const R fn = fs + fd;
    const V3<R> vt = c.vrel - c.n * vn;

    R pt(0.0);
    const R load = p.mu * select(fn > 0.0, fn, R(0.0));
    const V3<R> ft = tangential_spring(h.xi, c, vt, st, p.damp, load, pt);
    return {ft - c.n * fn, fn, fs, fd, ft, pt};
  }

  /// The normal spring is elastic: its work is stored, none of it is booked as plasticity.
  static constexpr bool plastic = false;

  /// Stored elastic energy [J]: (8/15) E* sqrt(R*) delta^(5/2) + (1/2) S_t |xi|^2.
  static double elastic_energy(const Params& p, double delta, double Rstar, const History& h) {
    const double sqrt_rd = std::sqrt(Rstar * delta);
    return 0.4 * p.kn_coef * sqrt_rd * delta * delta + 0.5 * p.st_coef * sqrt_rd * norm2(h.xi);
  }

  /// The tangential spring's part of it, (1/2) S_t |xi|^2 [J].
  static double tangential_energy(const Params& p, double delta, double Rstar, const History& h) {
    return 0.5 * p.st_coef * std::sqrt(Rstar * delta) * norm2(h.xi);
  }

  /// Hertz contact duration for an impact at the given approach speed [s]:
  /// t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5)  (Chung and Ooi 2011; NOTES.md section 6).
  static double contact_time(const Params& p, double Rstar, double mstar, double speed) {
    return 2.868 * std::pow(mstar * mstar / (Rstar * p.estar * p.estar * speed), 0.2);
  }
};

/// std::pow of each lane (the exponent is the same for all).
inline double pow_of(double x, double p) {
  return std::pow(x, p);
}
inline Lanes pow_of(const Lanes& x, double p) {
  return Lanes([&](auto l) { return std::pow(x[l], p); });
}

/// x^p with the common exponents of the EEPA evaluated without std::pow (hot loop); p is a
/// material-pair parameter, the same for every lane.
template <class R> [[gnu::always_inline]] inline R power(const R& x, double p) {
  if (p == 1.5) return x * sqrt_of(x);
  if (p == 1.0) return x;
  if (p == 2.0) return x * x;
  if (p == 5.0) {
    const R x2 = x * x;
    return x2 * x2 * x;
  }
  return pow_of(x, p);
}

/// Edinburgh Elasto-Plastic Adhesion model (EEPA; Thakur et al. 2014; seed Eqs. 4-15 with the
/// corrections of NOTES.md section 2). Normal force f_n = f_hys + f_nd, overlap delta, with
///   loading            f_hys = f0 + k1 delta^n                 while delta >= delta_max
///   unloading/reload   f_hys = f0 + k2 (delta^n - delta_p^n)   while k2 (...) > -k_adh delta^x
///   adhesive           f_hys = f0 - k_adh delta^x              otherwise
/// k1 = (4/3) E* sqrt(R*) [N/m^1.5] for n = 3/2 (or `loading_stiffness` given directly),
/// k2 = k1/(1 - lambda_p), plastic overlap delta_p^n = lambda_p delta_max^n (i.e. delta_p =
/// lambda_p^(1/n) delta_max), f0 <= 0 a constant pull-off acting from first contact [N].
/// Adhesion stiffness (a [choice], NOTES.md section 2): unless k_adh is given directly, it is
/// chosen so that the unloading line from delta_p meets the adhesive branch exactly at the maximum
/// adhesive force f_min = -(3/2) pi Delta_gamma a, with the contact patch radius of the plastic
/// dent a = sqrt(R* delta_p): the meeting overlap is delta*^n = delta_p^n + f_min/k2 and k_adh =
/// -f_min / delta*^x. If |f_min| > k2 delta_p^n the unloading line reaches delta = 0 first and
/// there is no adhesive branch for that contact. k_adh is recomputed whenever delta_max grows.
/// Damping (dimensionally consistent, NOTES.md section 2): f_nd = beta' sqrt(m* S_n) v_n with S_n
/// the tangent stiffness d f_hys / d delta of the branch in use: n k1 delta^(n-1) loading,
/// n k2 delta^(n-1) unloading/reloading, x k_adh delta^(x-1) adhesive. It vanishes with the overlap
/// (n, x > 1), which keeps a cohesive bed from gaining energy, and it vanishes where the spring
/// carries no load (below delta_p without adhesion): a dashpot acting there would hold separating
/// particles in a force-free dead zone of width delta_p. Tangential spring: stiffness S_t = K_tm n
/// k1 delta^(n-1) (= K_tm times the loading tangent stiffness), dashpot beta' sqrt(m* S_t), Coulomb
/// limit of seed Eq. 13: |f_t| <= mu max(f_n + k_adh delta^x - f0, 0). The same load max(f_n +
/// k_adh delta^x - f0, 0) scales rolling resistance. With lambda_p = 0, f0 = 0 and no adhesion the
/// law is Hertz, with its restitution. Note that e sets the dashpot only: with lambda_p > 0 the
/// plastic branch dissipates too, so the rebound is below e (about 0.11 at e = 0.5, lambda_p =
/// 0.9).
struct Eepa {
  static constexpr const char* name = "eepa";

  struct Params {
    double k1_coef; // (4/3) E* [Pa], or k1 itself when k1_fixed
    bool k1_fixed;
    double k2_over_k1; // 1/(1 - lambda_p)
    double lambda_p;
    double n, x;
    double f0;
    double fmin_coef;  // -(3/2) pi Delta_gamma [N/m]
    double kadh_fixed; // < 0: derive from the surface energy
    double ktm;
    double damp;
    double mu, mu_r;
    double estar;
  };

  struct History {
    Vec3 xi;                // tangential spring displacement [m]
    double delta_max = 0.0; // largest overlap so far [m]
    double kadh = 0.0;      // adhesion stiffness for this delta_max; < 0: no adhesive branch
    void flip() { xi = -xi; }
    bool active() const { return delta_max > 0.0; }
  };
  /// The histories of a lane's contacts (lanes.hpp): the kernel runs touching pairs in lanes.
  template <class R> struct HistoryL {
    V3<R> xi;
    R delta_max, kadh;
  };
  template <class R>
  using HistoryT = std::conditional_t<std::is_same_v<R, double>, History, HistoryL<R>>;
  static HistoryL<Lanes> load(const History* h, const std::uint32_t* k) {
    return {gather_lanes(h, k, &History::xi), Lanes([&](auto l) { return h[k[l]].delta_max; }),
            Lanes([&](auto l) { return h[k[l]].kadh; })};
  }
  static void store(History* h, const std::uint32_t* k, const HistoryL<Lanes>& v) {
    for (std::size_t l = 0; l < kLanes; ++l)
      h[k[l]] = History{lane(v.xi, l), v.delta_max[l], v.kadh[l]};
  }

  static Params make(const Material& a, const Material& b, const Interaction& in) {
    const EepaParameters& e = in.eepa;
    const double es = effective_youngs(a, b);
    return {e.loading_stiffness > 0.0 ? e.loading_stiffness : 4.0 / 3.0 * es,
            e.loading_stiffness > 0.0,
            1.0 / (1.0 - e.plasticity_ratio),
            e.plasticity_ratio,
            e.overlap_exponent,
            e.adhesion_exponent,
            e.pull_off_force,
            -1.5 * std::numbers::pi * e.surface_energy,
            e.adhesion_stiffness,
            e.tangential_stiffness_ratio,
            dashpot_factor(in.restitution),
            in.friction,
            in.rolling_friction,
            es};
  }

  template <class R> [[gnu::always_inline]] static R k1(const Params& p, const R& Rstar) {
    return p.k1_fixed ? R(p.k1_coef) : p.k1_coef * sqrt_of(Rstar);
  }

  /// Adhesion stiffness for a plastic overlap (see the struct comment); -1 when the unloading line
  /// reaches zero overlap before the adhesive branch.
  static double adhesion_stiffness(const Params& p, double Rstar, double k2, double dpn) {
    if (p.kadh_fixed >= 0.0) return p.kadh_fixed;
    const double dp = std::pow(dpn, 1.0 / p.n);
    const double fmin = p.fmin_coef * std::sqrt(Rstar * dp);
    const double s = dpn + fmin / k2; // delta*^n
    if (!(s > 0.0)) return -1.0;
    return fmin == 0.0 ? 0.0 : -fmin / std::pow(s, p.x / p.n);
  }

  /// Hysteretic force f_hys (without damping), its branch tangent stiffness and the adhesive
  /// term k_adh delta^x, for an overlap and history (delta_max updated by the caller).
  template <class R> struct Spring { R f_hys, stiffness, adhesive; };
  /// Branch-free over the lanes (lanes.hpp): the three branches are computed and each lane's own
  /// selected.
  template <class R>
  [[gnu::always_inline]] static Spring<R> spring(const Params& p, const R& delta, const R& Rstar,
                                                 const Mask<R>& loading, const HistoryT<R>& h) {
    const R k1v = k1(p, Rstar);
    const R dn = power(delta, p.n);
    const R tangent = p.n * dn / delta; // n delta^(n-1)
    const R fa = h.kadh * power(delta, p.x);
    const R k2 = k1v * p.k2_over_k1;
    const R fu = k2 * (dn - p.lambda_p * power(h.delta_max, p.n));
    // Loading; unloading or reloading without adhesive branch, with it above it, on it.
    const R zero(0.0);
    const Spring<R> load{p.f0 + k1v * dn, k1v * tangent, select(h.kadh > 0.0, fa, zero)};
    const Mask<R> plain = (h.kadh)<0.0, above = fu> - fa;
    const R f_hys = select(plain || above, p.f0 + fu, p.f0 - fa);
    const R stiff = select(plain || above, k2 * tangent, p.x * fa / delta);
    const R adhesive = select(plain, zero, fa);
    return {select(loading, load.f_hys, f_hys), select(loading, load.stiffness, stiff),
            select(loading, load.adhesive, adhesive)};
  }

  template <class R>
  [[gnu::always_inline]] static ContactForceT<R>
  eval(const Params& p, const ContactKinematicsT<R>& c, HistoryT<R>& h) {
    const Mask<R> loading = c.delta >= h.delta_max;
    // A new maximum overlap: a new plastic overlap and adhesion stiffness (std::pow, so only in
    // the lanes that load).
    if constexpr (std::is_same_v<R, double>) {
      if (loading) {
        h.delta_max = c.delta;
        const double k2 = k1(p, c.Rstar) * p.k2_over_k1;
        h.kadh = adhesion_stiffness(p, c.Rstar, k2, p.lambda_p * power(c.delta, p.n));
      }
    } else if (stdx::any_of(loading)) {
      h.kadh = R([&](auto l) -> double {
        if (!loading[l]) return h.kadh[l];
        const double k2 = k1(p, c.Rstar[l]) * p.k2_over_k1;
        return adhesion_stiffness(p, c.Rstar[l], k2, p.lambda_p * power(c.delta[l], p.n));
      });
      h.delta_max = select(loading, c.delta, h.delta_max);
    }
    const Spring<R> sp = spring(p, c.delta, c.Rstar, loading, h);
    const R vn = dot(c.vrel, c.n);
    const R fd = p.damp * sqrt_of(c.mstar * sp.stiffness) * vn;
    const R fn = sp.f_hys + fd;
    const V3<R> vt = c.vrel - c.n * vn;

    const R st = p.ktm * p.n * k1(p, c.Rstar) * power(c.delta, p.n) / c.delta;
    const R sum = fn + sp.adhesive - p.f0;
    const R load = select(sum < 0.0, R(0.0), sum);
    R pt(0.0);
    const V3<R> ft = tangential_spring(h.xi, c, vt, st, p.damp, p.mu * load, pt);
    return {ft - c.n * fn, load, sp.f_hys, fd, ft, pt};
  }

  /// The hysteretic normal spring dissipates: the work done on it minus what it stores (its
  /// elastic_energy without the tangential part) is booked as plasticity, adhesive bonds broken
  /// included (docs/physics.md, "Energy budget").
  static constexpr bool plastic = true;

  /// Energy the contact returns on separating along its current unloading path, pull-off work
  /// included [J]: integral over [0, delta] of f_hys(s) ds with the history frozen, plus the
  /// tangential spring (1/2) S_t |xi|^2. In closed form, with delta* the overlap where the
  /// unloading line k2 (s^n - delta_p^n) meets the adhesive branch -k_adh s^x (found by bisection;
  /// diagnostic only, not in the hot loop):
  ///   f0 delta - k_adh min(delta, delta*)^(x+1)/(x+1)
  ///   + k2 [(delta^(n+1) - delta*^(n+1))/(n+1) - delta_p^n (delta - delta*)]   for delta > delta*.
  static double elastic_energy(const Params& p, double delta, double Rstar, const History& h) {
    if (delta <= 0.0) return 0.0;
    const double k1v = k1(p, Rstar), k2 = k1v * p.k2_over_k1;
    const double dpn = p.lambda_p * power(h.delta_max, p.n);
    const double kadh = h.kadh > 0.0 ? h.kadh : 0.0;
    // delta*: root of g(s) = k2 (s^n - dpn) + k_adh s^x on [0, delta_p] (g(0) <= 0 <= g(delta_p)).
    double lo = 0.0, hi = std::pow(dpn, 1.0 / p.n);
    if (h.kadh < 0.0) {
      hi = 0.0; // no adhesive branch: the unloading line runs down to zero overlap
    } else {
      for (int it = 0; it < 200 && hi - lo > 1e-15 * (hi + 1e-300); ++it) {
        const double mid = 0.5 * (lo + hi);
        (k2 * (power(mid, p.n) - dpn) + kadh * power(mid, p.x) < 0.0 ? lo : hi) = mid;
      }
    }
    const double dstar = hi;
    const double below = std::min(delta, dstar);
    double e = p.f0 * delta - kadh * power(below, p.x) * below / (p.x + 1.0);
    if (delta > dstar)
      e += k2 * ((power(delta, p.n) * delta - power(dstar, p.n) * dstar) / (p.n + 1.0) -
                 dpn * (delta - dstar));
    const double st = p.ktm * p.n * k1v * power(delta, p.n) / delta;
    return e + 0.5 * st * norm2(h.xi);
  }

  /// The tangential spring's part of it, (1/2) S_t |xi|^2 with S_t = K_tm n k1 delta^(n-1) [J].
  static double tangential_energy(const Params& p, double delta, double Rstar, const History& h) {
    if (delta <= 0.0) return 0.0;
    return 0.5 * p.ktm * p.n * k1(p, Rstar) * power(delta, p.n) / delta * norm2(h.xi);
  }

  /// Shortest contact time: the Hertz contact time with the unloading stiffness k2 = k1/(1 -
  /// lambda_p) (t_c scales as E*^(-2/5)), since k2 sets the stable step (NOTES.md section 2).
  static double contact_time(const Params& p, double Rstar, double mstar, double speed) {
    const double estiff =
        (p.k1_fixed ? p.k1_coef / std::sqrt(Rstar) * 0.75 : p.estar) * p.k2_over_k1;
    return 2.868 * std::pow(mstar * mstar / (Rstar * estiff * estiff * speed), 0.2);
  }
};

/// Rolling resistance, constant directional torque (EDEM type A / LIGGGHTS `cdt`):
///   M_r = -mu_r max(F_n, 0) R* w_rel/|w_rel|,  w_rel = w_i - w_j, applied +M_r to i, -M_r to j.
/// R* is the effective radius (LIGGGHTS' convention; r_i at a wall).
/// No jitter at rest: a constant torque would flip sign every step around w_rel = 0. The magnitude
/// is therefore capped at I* |w_rel| / dt with I* = I_i I_j / (I_i + I_j) (I_i at a wall), the
/// torque that exactly stops the relative rotation within one step and never reverses it, so a
/// particle at rest feels no rolling torque at all.
template <class R>
[[gnu::always_inline]] inline V3<R> rolling_torque(double mu_r, const R& fn, const R& Rstar,
                                                   const V3<R>& wrel, const R& Istar, double dt) {
  if (mu_r <= 0.0) return {};
  const R w = sqrt_of(norm2(wrel));
  const R m = mu_r * fn * Rstar;
  const R cap = Istar * w / dt;
  return select(!(fn <= 0.0) && !(w <= 0.0), wrel * (-select(m > cap, cap, m) / w), V3<R>{});
}

/// Names in the registration table of contact laws.
std::vector<std::string> contact_law_names();
bool is_contact_law(const std::string& name);

} // namespace demcal::engine
