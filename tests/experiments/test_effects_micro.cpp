// Every effect of the library (experiments/effects.hpp) in a micro-preset simulation: it changes
// the observable it stands for, and what it must not touch stays bit for bit the baseline's.
// FT4 strokes are shortened to 15 mm and the mixer turns for 0.5 s, to keep the suite to
// seconds per effect.
#include <catch2/catch.hpp>
#include <cmath>
#include <map>

#include "demcal/experiments/effects.hpp"
#include "demcal/experiments/materials.hpp"
#include "experiment_support.hpp"

using namespace demcal;
using namespace demcal::experiments;

namespace {

Ft4Options ft4_micro(double tip_speed, const EffectSet& effects) {
  Ft4Options o;
  o.preset = "micro";
  o.threads = 1;
  o.stroke = 0.015;
  o.tip_speed = tip_speed;
  o.effects = effects;
  return o;
}

/// FT4 runs of P_32 by (tip speed, effect), each computed once per process.
const Ft4Result& ft4(double tip_speed, const EffectSet& effects, const std::string& key) {
  static std::map<std::string, Ft4Result> cache;
  const std::string k = key + "@" + std::to_string(tip_speed);
  auto it = cache.find(k);
  if (it == cache.end()) {
    Ft4Result r = run_ft4(ft4_micro(tip_speed, effects), load_material("P_32").defaults);
    REQUIRE(r.ok);
    it = cache.emplace(k, std::move(r)).first;
  }
  return it->second;
}

MixerPowder powder(const std::string& name) {
  return demcal::testing::mixer_powder(name);
}

const MixerResult& mixer(const EffectSet& effects, const std::string& key) {
  static std::map<std::string, MixerResult> cache;
  auto it = cache.find(key);
  if (it == cache.end()) {
    MixerOptions o;
    o.preset = "micro";
    o.threads = 1;
    o.stops = {0.5};
    o.effects = effects;
    MixerResult r = run_mixer(o, powder("P_32"), powder("B_30"));
    REQUIRE(r.ok);
    REQUIRE(r.stops.size() == 2);
    it = cache.emplace(key, std::move(r)).first;
  }
  return it->second;
}

const MixerResult& mixer_base() {
  return mixer({}, "baseline");
}

/// The lattice RSD and the scoop concentrations after mixing: what the particles' motion
/// decides.
bool same_motion(const MixerResult& a, const MixerResult& b) {
  const MixerStop &x = a.stops.back(), &y = b.stops.back();
  if (x.whole.rsd != y.whole.rsd || x.central.rsd != y.central.rsd) return false;
  for (std::size_t i = 0; i < x.samples.size(); ++i)
    if (x.samples[i].count != y.samples[i].count || x.samples[i].count_a != y.samples[i].count_a)
      return false;
  return a.steps == b.steps;
}

double ft4_E(const Ft4Result& r) {
  return r.tests.back().E_T_mJ;
}

} // namespace

TEST_CASE("FT4 effects change the flow energy and leave the bed before the blade alone") {
  const Ft4Result& base = ft4(0.1, {}, "baseline");
  SECTION("wall_adhesion: the blade sticks; the split bed is untouched") {
    const Ft4Result& r =
        ft4(0.1, {{"wall_adhesion", {{"surface_energy_ratio", 3.0}, {"pull_off_ratio", 3.0}}}},
            "wall_adhesion");
    CHECK(r.bulk_density == base.bulk_density);
    CHECK(r.bed_particles == base.bed_particles);
    CHECK(ft4_E(r) != ft4_E(base));
  }
  SECTION("blade_twist_error: another blade in the same bed") {
    const Ft4Result& r = ft4(0.1, {{"blade_twist_error", {{"factor", 0.6}}}}, "twist");
    CHECK(r.bulk_density == base.bulk_density);
    CHECK(std::abs(ft4_E(r) - ft4_E(base)) > 0.01 * ft4_E(base));
  }
  SECTION("particle_size: finer particles, more of them, cohesion rescaled") {
    const Ft4Result& r =
        ft4(0.1, {{"particle_size", {{"coarse_graining_ratio", 1.2}}}}, "particle_size");
    CHECK(r.filled_particles > base.filled_particles);
    CHECK(r.parameters.f0 == Approx(base.parameters.f0 / (1.2 * 1.2)).epsilon(1e-9));
    CHECK(ft4_E(r) != ft4_E(base));
  }
  SECTION("rate_dependence: unchanged at 100 mm/s, more flow energy at 40 mm/s") {
    const EffectSet rate = {{"rate_dependence", {{"exponent", 1.0}, {"friction_log_slope", 0.3}}}};
    const Ft4Result& at100 = ft4(0.1, rate, "rate");
    CHECK(ft4_E(at100) == ft4_E(base));
    CHECK(at100.bulk_density == base.bulk_density);
    const Ft4Result& slow = ft4(0.04, {}, "baseline");
    const Ft4Result& slow_rate = ft4(0.04, rate, "rate");
    CHECK(ft4_E(slow_rate) > 1.05 * ft4_E(slow));
    CHECK(ft4_E(slow_rate) > ft4_E(at100));
  }
}

TEST_CASE("Mixer physics effects change the mixing and measurement effects only the readings") {
  const MixerResult& base = mixer_base();
  SECTION("measurement only: chroma_nonlinearity and sampling_depth keep the motion") {
    const MixerResult& chroma = mixer({{"chroma_nonlinearity", {{"exponent", 2.5}}}}, "chroma");
    CHECK(same_motion(chroma, base));
    CHECK(chroma.stops.back().rsd_chroma != base.stops.back().rsd_chroma);
    const MixerResult& depth = mixer({{"sampling_depth", {{"depth_mm", 70.0}}}}, "depth");
    CHECK(depth.steps == base.steps);
    CHECK(depth.stops.back().whole.rsd == base.stops.back().whole.rsd);
    long deeper = 0, shallow = 0;
    for (std::size_t i = 0; i < base.stops.back().samples.size(); ++i) {
      deeper += depth.stops.back().samples[i].count;
      shallow += base.stops.back().samples[i].count;
    }
    CHECK(deeper > shallow);
  }
  for (const auto& [name, params] :
       std::vector<std::pair<std::string, std::map<std::string, double>>>{
           {"wall_adhesion", {{"surface_energy_ratio", 3.0}, {"pull_off_ratio", 3.0}}},
           {"mixer_wall_friction", {{"psi_mixer", 0.05}}},
           {"cross_material", {{"cohesion_factor", 4.0}}},
           {"particle_size", {{"spread", 0.3}, {"coarse_graining_ratio", 1.0}}},
           {"rate_dependence", {{"exponent", 1.0}}},
           {"paddle_angle_error", {{"offset_deg", 20.0}}},
           {"shaft_speed_error", {{"factor", 1.5}}}}) {
    DYNAMIC_SECTION(name) {
      const MixerResult& r = mixer({{name, params}}, name);
      CHECK_FALSE(same_motion(r, base));
      // The fill is the same mass of the same powders in every case.
      CHECK(r.mass_a == Approx(base.mass_a).epsilon(0.03));
    }
  }
}
