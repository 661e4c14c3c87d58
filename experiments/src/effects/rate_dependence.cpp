// rate_dependence: cohesion that depends on the rate of the process (docs/effects.md). The seed
// measured the dry powders' flow energy rising markedly as the FT4 tip speed fell from 100 to
// 10 mm/s (its Fig. 7, the instrument's flow rate index FRI = E_T(10) / E_T(100) > 1), which a
// rate-independent contact model cannot produce. Physics: a power law in the characteristic
// speed v of the process (the FT4 blade's tip speed; the mixer's paddle tip speed omega (R - c),
// vessel radius R less the wall clearance c),
//   f0(v) = f0 (v_ref / v)^beta,   Delta_gamma(v) = Delta_gamma (v_ref / v)^beta,
// beta dimensionless, v_ref [mm/s] the speed at which the parameter set holds (the 100 mm/s of
// the calibration, so a calibrated set is unchanged there), and a velocity-weakening sliding
// friction in the form of rate-and-state friction at steady state (Dieterich 1979; Ruina 1983),
//   mu_pp(v) = mu_pp (1 + kappa ln(v_ref / v)),
// kappa dimensionless, for the powders whose cohesion is too weak to matter (the seed's dry
// P_5 and W_6 show the strongest rise). beta, kappa > 0 make slow processes more cohesive and
// more frictional (E_T rises as the tip speed falls); the mixer's paddles, faster than the FT4
// blade, see less of both.
#include <algorithm>
#include <cmath>
#include <set>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "effect_list.hpp"

namespace demcal::experiments::effects {

namespace {

/// Both laws at the process speed [m/s]; the friction factor is kept positive (a paddle much
/// faster than v_ref would otherwise drive it through zero).
void scale(const EffectValues& v, double speed_m_s, Ft4Parameters& p) {
  const double ratio = v.at("reference_speed_mm_s") * 1e-3 / speed_m_s;
  const double cohesion = std::pow(ratio, v.at("exponent"));
  p.f0 *= cohesion;
  p.surface_energy *= cohesion;
  p.mu_pp *= std::max(0.1, 1.0 + v.at("friction_log_slope") * std::log(ratio));
}

} // namespace

EffectDefinition rate_dependence() {
  EffectDefinition d;
  d.name = "rate_dependence";
  d.represents = "cohesion depending on the process speed (FT4 tip speed, mixer paddle tips): "
                 "E_T rising as the tip speed falls";
  d.params = {{"exponent", "1", 0.3, 0.0, 1.0, "beta of f0, Delta_gamma ~ (v_ref / v)^beta"},
              {"friction_log_slope", "1", 0.0, 0.0, 0.3,
               "kappa of mu_pp ~ 1 + kappa ln(v_ref / v) (velocity-weakening friction)"},
              {"reference_speed_mm_s", "mm/s", 100.0, 1.0, 1000.0,
               "speed at which the parameter set holds unchanged"}};
  // The effect scales mu_pp away from v_ref; a calibration at other speeds than v_ref has set
  // mu_pp to an average over them.
  d.interacts_with = {"mu_pp"};
  d.ft4 = [](const EffectValues& v, Ft4Options& o, Ft4Parameters& p) {
    const std::set<double> speeds(o.sequence.begin(), o.sequence.end());
    if (speeds.size() > 1)
      throw InputError("effect rate_dependence scales the cohesion with the test's tip speed: "
                       "give one tip speed per bed (the sequence has " +
                       std::to_string(speeds.size()) + ")");
    const double speed = speeds.empty() ? o.tip_speed : *speeds.begin();
    scale(v, speed, p);
  };
  d.mixer = [](const EffectValues& v, MixerOptions& o, Ft4Parameters& a, Ft4Parameters& b) {
    const double tip = rpm_to_rad_s(o.rpm) * (o.geometry.vessel_radius - o.geometry.wall_clearance);
    scale(v, tip, a);
    scale(v, tip, b);
  };
  return d;
}

} // namespace demcal::experiments::effects
