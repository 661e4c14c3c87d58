// Paired (rigid two-sphere) particles: mass properties, free rigid-body rotation, coming to rest.
#include <catch2/catch.hpp>
#include <cmath>

#include "support.hpp"

using namespace demcal;
using namespace demcal::engine;
using nlohmann::json;

TEST_CASE("Pair mass and inertia equal the analytic values", "[unit][pairs]") {
  const double r = 1e-3, rho = 2500;
  SECTION("aspect ratio 1.25: lens counted once") {
    const double d = 0.5 * r;
    const auto mp = pair_mass_properties(r, d, rho);
    // Volume: two spheres minus the lens, which is two caps of height h = r - d/2:
    // V_cap = pi h^2 (3 r - h) / 3.
    const double h = r - 0.5 * d;
    const double v = 2 * 4.0 / 3.0 * M_PI * r * r * r - 2 * M_PI * h * h * (3 * r - h) / 3.0;
    CHECK(mp.mass == Approx(rho * v).epsilon(1e-12));
    // Axial moment: pi rho int_{-d/2}^{r} (r^2 - u^2)^2 du in closed form.
    auto prim = [&](double u) {
      return r * r * r * r * u - 2 * r * r * u * u * u / 3 + std::pow(u, 5) / 5;
    };
    CHECK(mp.axial == Approx(M_PI * rho * (prim(r) - prim(-0.5 * d))).epsilon(1e-12));
    CHECK(mp.transverse > mp.axial); // prolate
  }
  SECTION("limits: one sphere and two touching spheres") {
    const double m1 = rho * 4.0 / 3.0 * M_PI * r * r * r;
    const auto one = pair_mass_properties(r, 0.0, rho);
    CHECK(one.mass == Approx(m1).epsilon(1e-12));
    CHECK(one.axial == Approx(0.4 * m1 * r * r).epsilon(1e-12));
    CHECK(one.transverse == Approx(0.4 * m1 * r * r).epsilon(1e-12));
    const auto two = pair_mass_properties(r, 2 * r, rho);
    CHECK(two.mass == Approx(2 * m1).epsilon(1e-12));
    CHECK(two.axial == Approx(0.8 * m1 * r * r).epsilon(1e-12));
    CHECK(two.transverse ==
          Approx(2 * (0.4 * m1 * r * r + m1 * r * r)).epsilon(1e-12)); // parallel axes
  }
}

namespace {

json one_pair(const json& pair, double gravity, double duration, double dt) {
  json j = {
      {"domain", {{"min", {-0.05, -0.05, -0.01}}, {"max", {0.05, 0.05, 0.05}}}},
      {"gravity", {0, 0, gravity}},
      {"materials",
       {{{"name", "p"}, {"shear_modulus", 1e7}, {"poisson_ratio", 0.3}, {"density", 2500}},
        {{"name", "steel"}, {"youngs_modulus", 2e11}, {"poisson_ratio", 0.3}, {"density", 7800}}}},
      {"interactions",
       {{{"materials", {"p", "steel"}},
         {"restitution", 0.3},
         {"friction", 0.5},
         {"rolling_friction", 0.01}},
        {{"materials", {"p", "p"}}, {"restitution", 0.3}, {"friction", 0.5}}}},
      {"particles", {pair}},
      {"walls",
       {{{"name", "floor"},
         {"type", "plane"},
         {"point", {0, 0, 0}},
         {"normal", {0, 0, 1}},
         {"material", "steel"}}}},
      {"time_step", dt},
      {"duration", duration}};
  return j;
}

} // namespace

TEST_CASE("A torque-free symmetric top precesses at (I3 - I1) w3 / I1 and keeps |L|",
          "[physics][pairs]") {
  const double r = 1e-3, w3 = 20.0, w1 = 7.0;
  json pair = {{"id", 1},
               {"shape", "pair"},
               {"aspect_ratio", 1.25},
               {"position", {0, 0, 0.02}},
               {"axis", {0, 0, 1}},
               {"spin", {w1, 0, w3}},
               {"radius", r},
               {"material", "p"}};
  const auto sc = demcal::testing::parse(one_pair(pair, 0.0, 0.1, 1e-6));
  Simulation sim(sc.setup);
  const Bodies& b = sim.bodies();
  const double I1 = b.inertia[0].x, I3 = b.inertia[0].z;
  const double L0 = norm(b.L[0]), E0 = 0.5 * dot(b.w[0], b.L[0]);
  double angle = 0, last = 0, drift_L = 0, drift_E = 0;
  auto body_omega = [&]() { return rotate_inverse(b.q[0], b.w[0]); };
  last = std::atan2(body_omega().y, body_omega().x);
  const long steps = 100000;
  for (long k = 0; k < steps; ++k) {
    sim.step();
    const Vec3 wb = body_omega();
    const double a = std::atan2(wb.y, wb.x);
    double da = a - last;
    if (da > M_PI) da -= 2 * M_PI;
    if (da < -M_PI) da += 2 * M_PI;
    angle += da;
    last = a;
    drift_L = std::max(drift_L, std::abs(norm(b.L[0]) - L0) / L0);
    drift_E = std::max(drift_E, std::abs(0.5 * dot(b.w[0], b.L[0]) - E0) / E0);
  }
  const double rate = angle / (steps * 1e-6);
  const double expected = (I3 - I1) * w3 / I1;
  INFO("precession " << rate << " rad/s, expected " << expected << "; |L| drift " << drift_L
                     << ", energy drift " << drift_E);
  CHECK(rate == Approx(expected).epsilon(1e-3));
  CHECK(drift_L < 1e-6);
  CHECK(drift_E < 1e-6);
  CHECK(std::abs(rotate_inverse(b.q[0], b.w[0]).z - w3) < 1e-6 * w3); // w3 is constant
}

TEST_CASE("A pair dropped flat and one dropped on its end come to rest", "[physics][pairs]") {
  const double r = 1e-3, d = 0.5 * r;
  for (int flat = 0; flat < 2; ++flat) {
    json pair = {{"id", 1},
                 {"shape", "pair"},
                 {"position", {0, 0, 0.004}},
                 {"axis", flat ? json{1, 0, 0} : json{0, 0, 1}},
                 {"radius", r},
                 {"material", "p"}};
    const auto sc = demcal::testing::parse(one_pair(pair, -9.81, 0.6, 2e-6));
    Simulation sim(sc.setup);
    const RunSummary s = sim.run(sc.duration);
    REQUIRE(s.status == RunStatus::completed);
    const Bodies& b = sim.bodies();
    INFO((flat ? "flat" : "on end") << ": KE " << s.energies.kinetic << " J, rot "
                                    << s.energies.rotational << " J, z " << b.x[0].z);
    CHECK(s.energies.kinetic + s.energies.rotational < 1e-12);
    if (flat)
      CHECK(b.x[0].z == Approx(r).epsilon(0.01));
    else
      CHECK(b.x[0].z == Approx(r + 0.5 * d).epsilon(0.01)); // stands upright, symmetric
    // Both spheres rest on the floor when flat: the floor carries the weight.
    CHECK(-sim.walls()[0].force.z == Approx(b.m[0] * 9.81).epsilon(1e-3));
  }
}
