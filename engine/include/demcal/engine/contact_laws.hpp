#pragma once
// Contact laws as small structs (HOOMD-blue style). A law provides
//   struct Params   - per material pair, precomputed once per run (effective moduli, damping ...)
//   struct History  - per contact state carried between steps (tangential spring ...)
//   static Params make(const Material&, const Material&, const Interaction&)
//   static ContactForce eval(const Params&, const ContactKinematics&, History&)
//   static double elastic_energy(const Params&, double delta, double Rstar, const History&)
//   static double contact_time(const Params&, double Rstar, double mstar, double speed)
// and the generic, templated contact loop (force_kernel.hpp) is instantiated once per law: the law
// is chosen once per run, never per contact. To add a law, write such a struct and add one row to
// the registration table in contact_laws.cpp (see ARCHITECTURE.md).
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "demcal/engine/material.hpp"
#include "demcal/engine/vec3.hpp"

namespace demcal::engine {

/// Geometry and kinematics of one contact, as seen from body i.
struct ContactKinematics {
  double delta; // normal overlap [m], > 0
  Vec3 n;       // unit normal from i towards j (or towards the wall)
  Vec3 vrel;    // velocity of i's contact point relative to j's [m/s]
  double Rstar; // effective radius R* = r_i r_j/(r_i + r_j) [m] (r_i at a wall)
  double mstar; // effective mass m* = m_i m_j/(m_i + m_j) [kg] (m_i at a wall)
  double dt;    // time step [s]
};

/// Result of a law: the force on i (the force on j is its negative) and the normal force magnitude
/// f_n (positive when repulsive) that the rolling-resistance torque scales with.
struct ContactForce {
  Vec3 f;
  double fn;
};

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

  static Params make(const Material& a, const Material& b, const Interaction& in) {
    const double es = effective_youngs(a, b), gs = effective_shear(a, b);
    return {4.0 / 3.0 * es,      2.0 * es, 8.0 * gs, dashpot_factor(in.restitution), in.friction,
            in.rolling_friction, es};
  }

  static ContactForce eval(const Params& p, const ContactKinematics& c, History& h) {
    const double sqrt_rd = std::sqrt(c.Rstar * c.delta);
    const double sn = p.sn_coef * sqrt_rd;
    const double st = p.st_coef * sqrt_rd;
    const double vn = dot(c.vrel, c.n);
    const double fn = p.kn_coef * sqrt_rd * c.delta + p.damp * std::sqrt(c.mstar * sn) * vn;
    const Vec3 vt = c.vrel - c.n * vn;

    // Keep the spring in the current tangent plane, preserving its length (the contact frame
    // rotates with the bodies).
    Vec3 xi = h.xi;
    const double xi2 = norm2(xi);
    if (xi2 > 0.0) {
      xi -= c.n * dot(xi, c.n);
      const double l2 = norm2(xi);
      if (l2 > 0.0) xi *= std::sqrt(xi2 / l2);
    }
    xi += vt * c.dt;

    const double ct = p.damp * std::sqrt(c.mstar * st);
    Vec3 ft = -(xi * st) - vt * ct;
    const double ft_max = p.mu * (fn > 0.0 ? fn : 0.0);
    const double ft2 = norm2(ft);
    if (ft2 > ft_max * ft_max) {
      ft = ft2 > 0.0 ? ft * (ft_max / std::sqrt(ft2)) : Vec3{};
      xi = st > 0.0 ? -(ft + vt * ct) * (1.0 / st) : Vec3{};
    }
    h.xi = xi;
    return {ft - c.n * fn, fn};
  }

  /// Stored elastic energy [J]: (8/15) E* sqrt(R*) delta^(5/2) + (1/2) S_t |xi|^2.
  static double elastic_energy(const Params& p, double delta, double Rstar, const History& h) {
    const double sqrt_rd = std::sqrt(Rstar * delta);
    return 0.4 * p.kn_coef * sqrt_rd * delta * delta + 0.5 * p.st_coef * sqrt_rd * norm2(h.xi);
  }

  /// Hertz contact duration for an impact at the given approach speed [s]:
  /// t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5)  (Chung and Ooi 2011; NOTES.md section 6).
  static double contact_time(const Params& p, double Rstar, double mstar, double speed) {
    return 2.868 * std::pow(mstar * mstar / (Rstar * p.estar * p.estar * speed), 0.2);
  }
};

/// Rolling resistance, constant directional torque (EDEM type A / LIGGGHTS `cdt`):
///   M_r = -mu_r max(F_n, 0) R* w_rel/|w_rel|,  w_rel = w_i - w_j, applied +M_r to i, -M_r to j.
/// R* is the effective radius (LIGGGHTS' convention; r_i at a wall).
/// No jitter at rest: a constant torque would flip sign every step around w_rel = 0. The magnitude
/// is therefore capped at I* |w_rel| / dt with I* = I_i I_j / (I_i + I_j) (I_i at a wall), the
/// torque that exactly stops the relative rotation within one step and never reverses it, so a
/// particle at rest feels no rolling torque at all.
inline Vec3 rolling_torque(double mu_r, double fn, double Rstar, const Vec3& wrel, double Istar,
                           double dt) {
  const double w = norm(wrel);
  if (mu_r <= 0.0 || fn <= 0.0 || w <= 0.0) return {};
  double m = mu_r * fn * Rstar;
  const double cap = Istar * w / dt;
  if (m > cap) m = cap;
  return wrel * (-m / w);
}

/// Names in the registration table of contact laws.
std::vector<std::string> contact_law_names();
bool is_contact_law(const std::string& name);

} // namespace demcal::engine
