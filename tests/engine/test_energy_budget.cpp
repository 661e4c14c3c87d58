// Energy budget (docs/physics.md, "Energy budget"): the terms add up to the initial energy plus the
// work of moving walls, and each dissipation term matches an independent computation.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <numbers>

#include "demcal/engine/contact_laws.hpp"
#include "demcal/engine/output.hpp"
#include "support.hpp"

using namespace demcal;
using namespace demcal::engine;
using nlohmann::json;

namespace {

/// |residual| relative to the energy the budget moved (dissipated plus wall work).
double closure(const Energies& e) {
  return std::abs(e.residual()) / (e.dissipated() + std::abs(e.wall_work));
}

json material(const std::string& name, double youngs, double density = 2500.0) {
  return {{"name", name}, {"youngs_modulus", youngs}, {"poisson_ratio", 0.3}, {"density", density}};
}

json bed(double dt) {
  return {{"seed", 42},
          {"energy_budget", true},
          {"domain", {{"min", {-0.025, -0.025, -0.001}}, {"max", {0.025, 0.025, 0.1}}}},
          {"materials", {material("powder", 5e6)}},
          {"interactions",
           {{{"materials", {"powder", "powder"}},
             {"restitution", 0.5},
             {"friction", 0.5},
             {"rolling_friction", 0.1}}}},
          {"generate",
           {{{"count", 400},
             {"material", "powder"},
             {"radius_min", 0.0012},
             {"radius_max", 0.0018},
             {"region",
              {{"type", "cylinder"},
               {"center", {0, 0, 0}},
               {"radius", 0.018},
               {"z_min", 0.002},
               {"z_max", 0.09}}}}}},
          {"walls", testing::vessel_walls(0.02, "powder")},
          {"time_step", {{"dt", dt}, {"force", true}}},
          {"duration", 0.3}};
}

/// Largest closure error over a run, sampled every `every` seconds once energy was dissipated.
struct BedRun {
  double worst = 0.0;
  Energies last;
};
BedRun settle_bed(double dt, double duration, double every) {
  const Scenario sc = demcal::testing::parse(bed(dt));
  Simulation sim(sc.setup);
  BedRun out;
  for (double t = every; t <= duration + 1e-12; t += every) {
    sim.run(every);
    out.last = sim.energies();
    if (out.last.dissipated() > 1e-3 * out.last.initial)
      out.worst = std::max(out.worst, closure(out.last));
  }
  return out;
}

/// Two spheres (or one sphere and a plane) in free space; returns the scenario.
json two_body(const json& interaction, const json& particles, const json& walls, double dt,
              double duration, double youngs = 1e8) {
  json j = {{"energy_budget", true},
            {"domain", {{"min", {-0.2, -0.2, -0.2}}, {"max", {0.2, 0.2, 0.2}}}},
            {"gravity", {0, 0, 0}},
            {"materials", {material("p", youngs), material("wall", 2e11, 7800)}},
            {"interactions", {interaction}},
            {"particles", particles},
            {"time_step", {{"dt", dt}, {"force", true}}},
            {"duration", duration}};
  if (!walls.is_null()) j["walls"] = walls;
  return j;
}

json plane(const json& point, const json& normal, const json& motion = nullptr) {
  json w = {{"name", "plane"},
            {"type", "plane"},
            {"point", point},
            {"normal", normal},
            {"material", "wall"}};
  if (!motion.is_null()) w["motion"] = motion;
  return w;
}

json sphere(int id, const json& x, const json& v, double r, const json& spin = {0, 0, 0}) {
  return {{"id", id},     {"position", x}, {"velocity", v},
          {"spin", spin}, {"radius", r},   {"material", "p"}};
}

double sphere_mass(double r, double rho = 2500.0) {
  return rho * 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

} // namespace

TEST_CASE("A frictional Hertz bed settling under gravity closes its energy budget",
          "[physics][energy]") {
  // dt = 1e-5 s is 0.033 of the shortest contact time at the reference speed. What is left is
  // velocity Verlet's own energy error on the Hertz springs, second order in dt: 4.3e-4 of the
  // dissipated energy here, 1.1e-4 at dt / 2, 1.8e-3 at 2 dt.
  const BedRun a = settle_bed(1e-5, 0.3, 0.01);
  const Energies& e = a.last;
  INFO("worst closure " << a.worst << ", final residual " << e.residual() << " J of "
                        << e.dissipated() << " J dissipated");
  REQUIRE(e.budget);
  CHECK(e.initial ==
        Approx(e.potential + e.dissipated() + e.kinetic + e.rotational + e.elastic).epsilon(1e-3));
  CHECK(a.worst < 1e-3);
  CHECK(e.kinetic + e.rotational < 1e-4 * e.initial); // settled
  for (double term : {e.normal_damping, e.tangential_damping, e.friction, e.rolling})
    CHECK(term > 0.02 * e.dissipated());
  CHECK(e.plastic == 0.0);
  CHECK(e.wall_work == 0.0);
  // Second order: halving dt divides the residual by about 4.
  const BedRun h = settle_bed(5e-6, 0.3, 0.3);
  INFO("residual at dt " << e.residual() << " J, at dt/2 " << h.last.residual() << " J");
  CHECK(std::abs(h.last.residual()) < std::abs(e.residual()) / 3.0);
}

TEST_CASE("Frictionless normal impact: the dashpot takes (1 - e^2) of the kinetic energy",
          "[physics][energy]") {
  const double r = 0.001, v = 0.5, e_in = 0.5;
  const json in = {{"materials", {"p", "p"}}, {"restitution", e_in}, {"friction", 0.0}};
  const auto sc = demcal::testing::parse(two_body(
      in, {sphere(1, {-0.00101, 0, 0}, {v, 0, 0}, r), sphere(2, {0.00101, 0, 0}, {-v, 0, 0}, r)},
      nullptr, 5e-8, 4e-4));
  Simulation sim(sc.setup);
  const double ke0 = sim.energies().kinetic;
  sim.run(sc.duration);
  const Energies e = sim.energies();
  const double e_out = (sim.particles().v[sim.particles().id[0] == 2 ? 0 : 1].x -
                        sim.particles().v[sim.particles().id[0] == 2 ? 1 : 0].x) /
                       (2 * v);
  INFO("e_out " << e_out << ", normal damping " << e.normal_damping << " J of " << ke0 << " J");
  CHECK(e.elastic == 0.0); // separated
  // The dashpot's work is the kinetic energy lost, and (1 - e^2) of it for the input e (the
  // Tsuji dashpot reproduces e to 6e-4, docs/physics.md).
  CHECK(e.normal_damping == Approx(ke0 - e.kinetic).epsilon(1e-5));
  CHECK(e.normal_damping == Approx((1 - e_out * e_out) * ke0).epsilon(1e-5));
  CHECK(e.normal_damping == Approx((1 - e_in * e_in) * ke0).epsilon(2e-3));
  CHECK(e.tangential_damping == 0.0);
  CHECK(e.friction == 0.0);
  CHECK(e.rolling == 0.0);
  CHECK(e.plastic == 0.0);
  CHECK(std::abs(e.residual()) < 1e-5 * ke0);
}

TEST_CASE("Oblique impact on a plane: friction and tangential damping against independent "
          "computations",
          "[physics][energy]") {
  // A stiff sphere (delta / r ~ 1e-3, so the lever r - delta / 2 is r) hits a fixed plane.
  const double r = 0.005, m = sphere_mass(r), E = 1e10, dt = 2e-8;
  const json floor = json::array({plane({0, 0, 0}, {0, 0, 1})});
  SECTION("sliding throughout, elastic normal: rigid-body impulse theory") {
    // Tangential impulse mu J_n with J_n = 2 m v0; the slip speed falls as (7/2) mu J / m, so the
    // friction loss is mu J_n u0 - (7/4) mu^2 J_n^2 / m = 2 m mu v0 u0 - 7 m mu^2 v0^2.
    const double v0 = 1.0, u0 = 2.0, mu = 0.1;
    const json in = {{"materials", {"p", "wall"}}, {"restitution", 1.0}, {"friction", mu}};
    const auto sc = demcal::testing::parse(two_body(
        in, json::array({sphere(1, {0, 0, r * 1.0001}, {u0, 0, -v0}, r)}), floor, dt, 1e-4, E));
    Simulation sim(sc.setup);
    const double ke0 = sim.energies().total();
    sim.run(sc.duration);
    const Energies e = sim.energies();
    const double expect = 2 * m * mu * v0 * u0 - 7 * m * mu * mu * v0 * v0;
    INFO("friction " << e.friction << " J, rigid-body theory " << expect << " J");
    CHECK(e.elastic == 0.0);
    CHECK(e.friction == Approx(expect).epsilon(2e-3));
    CHECK(e.tangential_damping == 0.0); // sliding at every step
    CHECK(e.normal_damping == 0.0);
    CHECK(std::abs(e.residual()) < 1e-4 * ke0);
  }
  SECTION("sticking with damping: normal and tangential losses apart, dashpot by a reference "
          "integration") {
    const double v0 = 1.0, u0 = 0.3, mu = 0.5, e_in = 0.5;
    const json in = {{"materials", {"p", "wall"}}, {"restitution", e_in}, {"friction", mu}};
    const auto sc = demcal::testing::parse(two_body(
        in, json::array({sphere(1, {0, 0, r * 1.0001}, {u0, 0, -v0}, r)}), floor, dt, 1e-4, E));
    Simulation sim(sc.setup);
    const double ke0 = sim.energies().total();
    sim.run(sc.duration);
    const Energies e = sim.energies();
    const Vec3 v = sim.particles().v[0], w = sim.particles().w[0];
    const double inertia = 0.4 * m * r * r;
    // Normal and tangential motions decouple (the normal force ignores the tangential state).
    const double normal_loss = 0.5 * m * (v0 * v0 - v.z * v.z);
    const double tangential_loss =
        0.5 * m * (u0 * u0 - v.x * v.x - v.y * v.y) - 0.5 * inertia * norm2(w);
    CHECK(e.normal_damping == Approx(normal_loss).epsilon(1e-4));
    CHECK(e.tangential_damping + e.friction == Approx(tangential_loss).epsilon(1e-3));
    // Reference: the contact's equations of motion integrated in this test at dt / 20, with the
    // dashpot power c_t |v_t|^2 summed while the spring holds (docs/physics.md, Hertz-Mindlin).
    const Material pm{"p", E / 2.6, 0.3, 2500, false}, wm{"wall", 2e11 / 2.6, 0.3, 7800, false};
    const double es = effective_youngs(pm, wm), gs = effective_shear(pm, wm);
    const double beta = dashpot_factor(e_in), h = dt / 20;
    double z = r * 1.0001, vz = -v0, vx = u0, wy = 0.0, xi = 0.0, dtd = 0.0;
    auto forces = [&](double& fz, double& fx, bool& stick, double& ct, double& vt) {
      const double delta = r - z;
      fz = fx = 0.0;
      stick = false;
      if (delta <= 0.0) {
        xi = 0.0;
        return;
      }
      const double rc = r - 0.5 * delta, srd = std::sqrt(r * delta);
      const double sn = 2 * es * srd, st = 8 * gs * srd;
      const double fn = 4.0 / 3.0 * es * srd * delta + beta * std::sqrt(m * sn) * (-vz);
      vt = vx - rc * wy;
      ct = beta * std::sqrt(m * st);
      xi += vt * h;
      fx = -st * xi - ct * vt;
      stick = std::abs(fx) <= mu * std::max(fn, 0.0);
      if (!stick) {
        fx = std::copysign(mu * std::max(fn, 0.0), fx);
        xi = -(fx + ct * vt) / st;
      }
      fz = fn;
    };
    double fz = 0, fx = 0, ct = 0, vt = 0;
    bool stick = false;
    for (double t = 0; t < sc.duration; t += h) {
      // Velocity Verlet at the fine step, as the engine integrates.
      vz += 0.5 * h * fz / m, vx += 0.5 * h * fx / m,
          wy += 0.5 * h * (-(r - 0.5 * (r - z)) * fx) / inertia;
      z += h * vz;
      forces(fz, fx, stick, ct, vt);
      if (stick) dtd += ct * vt * vt * h;
      vz += 0.5 * h * fz / m, vx += 0.5 * h * fx / m,
          wy += 0.5 * h * (-(r - 0.5 * (r - z)) * fx) / inertia;
    }
    INFO("tangential damping " << e.tangential_damping << " J, reference " << dtd << " J");
    CHECK(e.tangential_damping > 0.1 * tangential_loss);
    CHECK(e.tangential_damping == Approx(dtd).epsilon(5e-3));
    CHECK(std::abs(e.residual()) < 1e-4 * ke0);
  }
}

TEST_CASE("EEPA impact: plastic dissipation dominates and matches the closed-form rebound",
          "[physics][energy]") {
  const double r = 0.001;
  auto impact = [&](const json& extra, double v = 0.5, double duration = 5e-4) {
    json in = {
        {"materials", {"p", "p"}}, {"model", "eepa"}, {"restitution", 0.5}, {"friction", 0.0}};
    for (auto& [k, x] : extra.items())
      in[k] = x;
    const auto sc = demcal::testing::parse(two_body(
        in, {sphere(1, {-0.00101, 0, 0}, {v, 0, 0}, r), sphere(2, {0.00101, 0, 0}, {-v, 0, 0}, r)},
        nullptr, 5e-8, duration, 1e7 * 2.6));
    Simulation sim(sc.setup);
    const double ke0 = sim.energies().kinetic;
    sim.run(sc.duration);
    return std::pair{sim.energies(), ke0};
  };
  SECTION("undamped (e = 1): the hysteresis loop takes 1 - e^2 of the energy") {
    const auto [e, ke0] = impact({{"restitution", 1.0}, {"plasticity_ratio", 0.9}});
    // e^2 = (k2/k1) [(1 - l^((n+1)/n)) - (n+1) l (1 - l^(1/n))], l = lambda_p (test_eepa.cpp).
    const double l = 0.9, n = 1.5;
    const double e2 =
        ((1 - std::pow(l, (n + 1) / n)) - (n + 1) * l * (1 - std::pow(l, 1 / n))) / (1 - l);
    CHECK(e.normal_damping == 0.0);
    CHECK(e.plastic == Approx((1 - e2) * ke0).epsilon(3e-3));
    CHECK(std::abs(e.residual()) < 1e-6 * ke0);
  }
  SECTION("damped (e = 0.9): plastic and dashpot losses add up to the kinetic energy lost") {
    const auto [e, ke0] = impact({{"restitution", 0.9}, {"plasticity_ratio", 0.9}});
    INFO("plastic " << e.plastic << " J, dashpot " << e.normal_damping << " J of " << ke0);
    CHECK(e.plastic > 3 * e.normal_damping);
    CHECK(e.plastic + e.normal_damping == Approx(ke0 - e.kinetic).epsilon(1e-6));
    CHECK(std::abs(e.residual()) < 1e-6 * ke0);
  }
  SECTION("adhesive: a captured pair keeps a negative stored energy, the budget still closes") {
    // Adhesive work is stored (negative, in the well) while bound; what a bond dissipates is
    // booked as plasticity (docs/physics.md).
    const auto [e, ke0] = impact({{"plasticity_ratio", 0.9}, {"surface_energy", 5.0}}, 0.1, 3e-3);
    INFO("elastic " << e.elastic << " J, kinetic " << e.kinetic << " J, plastic " << e.plastic);
    CHECK(e.elastic < 0.0); // bound in the adhesive well
    CHECK(e.kinetic < 1e-9 * ke0);
    CHECK(e.plastic + e.normal_damping == Approx(ke0 - e.elastic).epsilon(1e-6));
    CHECK(std::abs(e.residual()) < 1e-6 * ke0);
  }
}

TEST_CASE("Moving walls: the work they do on the particles closes the budget",
          "[physics][energy]") {
  SECTION("a plane piston at V throws a resting sphere off at (1 + e) V") {
    // The wall's impulse m (1 + e) V at its speed V is its work; the dashpot takes
    // (1/2) m V^2 (1 - e^2), the sphere keeps (1/2) m (1 + e)^2 V^2.
    const double r = 0.005, m = sphere_mass(r), V = 0.5, e_in = 0.5;
    const json in = {{"materials", {"p", "wall"}}, {"restitution", e_in}, {"friction", 0.0}};
    const json walls = json::array({plane({0, 0, 0}, {1, 0, 0}, {{"velocity", {V, 0, 0}}})});
    const auto sc = demcal::testing::parse(
        two_body(in, json::array({sphere(1, {r * 1.001, 0, 0}, {0, 0, 0}, r)}), walls, 2e-7, 1e-3));
    Simulation sim(sc.setup);
    sim.run(sc.duration);
    const Energies e = sim.energies();
    const double e_out = sim.particles().v[0].x / V - 1.0;
    INFO("e_out " << e_out << ", wall work " << e.wall_work << " J");
    CHECK(e.wall_work == Approx(m * (1 + e_out) * V * V).epsilon(1e-4));
    CHECK(e.wall_work == Approx(m * (1 + e_in) * V * V).epsilon(2e-3));
    CHECK(e.normal_damping == Approx(0.5 * m * V * V * (1 - e_out * e_out)).epsilon(1e-3));
    CHECK(std::abs(e.residual()) < 1e-4 * e.wall_work);
  }
  SECTION("spheres on a turning mesh disc are dragged along by friction") {
    json j = {
        {"energy_budget", true},
        {"domain", {{"min", {-0.05, -0.05, -0.01}}, {"max", {0.05, 0.05, 0.05}}}},
        {"materials", {material("p", 1e7), material("wall", 2e11, 7800)}},
        {"interactions",
         {{{"materials", {"p", "wall"}},
           {"restitution", 0.5},
           {"friction", 0.5},
           {"rolling_friction", 0.05}},
          {{"materials", {"p", "p"}}, {"restitution", 0.5}, {"friction", 0.5}}}},
        {"particles",
         {sphere(1, {0.01, 0, 0.002}, {0, 0, 0}, 0.002),
          sphere(2, {-0.015, 0.003, 0.002}, {0, 0, 0}, 0.002),
          sphere(3, {0.0, -0.02, 0.002}, {0, 0, 0}, 0.002)}},
        {"walls",
         {{{"name", "disc"},
           {"type", "mesh"},
           {"material", "wall"},
           {"shape",
            {{"type", "disc"}, {"center", {0, 0, 0}}, {"normal", {0, 0, 1}}, {"radius", 0.045}}},
           {"motion", {{"angular_velocity", 4.0}, {"start", 0.01}}}}}},
        {"time_step", 2e-6},
        {"duration", 0.1}};
    const auto sc = demcal::testing::parse(j);
    Simulation sim(sc.setup);
    sim.run(sc.duration);
    const Energies e = sim.energies();
    INFO("wall work " << e.wall_work << " J, kinetic " << e.kinetic << " J, residual "
                      << e.residual() << " J");
    CHECK(e.wall_work > 0.0);
    CHECK(e.kinetic + e.rotational > 0.1 * e.wall_work);
    CHECK(e.friction > 0.0);
    CHECK(closure(e) < 1e-3);
  }
}

TEST_CASE("A sphere rolling to rest: rolling resistance takes its kinetic energy",
          "[physics][energy]") {
  // Rolling without slip at v0 (spin v0 / r): (1/2) m v0^2 + (1/2) (2/5) m r^2 (v0 / r)^2 =
  // (7/10) m v0^2, all of it taken by the rolling torque while the contact sticks.
  const double r = 0.005, m = sphere_mass(r), v0 = 0.1;
  json j = {{"energy_budget", true},
            {"domain", {{"min", {-0.5, -0.5, -0.01}}, {"max", {0.5, 0.5, 0.05}}}},
            {"materials", {material("p", 1e8), material("wall", 2e11, 7800)}},
            {"interactions",
             {{{"materials", {"p", "wall"}},
               {"restitution", 0.5},
               {"friction", 0.5},
               {"rolling_friction", 0.05}}}},
            {"particles", json::array({sphere(1, {0, 0, r}, {v0, 0, 0}, r, {0, v0 / r, 0})})},
            {"walls", json::array({plane({0, 0, 0}, {0, 0, 1})})},
            {"time_step", 1e-6},
            {"duration", 0.4}};
  j["walls"][0]["name"] = "floor";
  const auto sc = demcal::testing::parse(j);
  Simulation sim(sc.setup);
  const double ke0 = 0.7 * m * v0 * v0;
  CHECK(sim.energies().kinetic + sim.energies().rotational == Approx(ke0).epsilon(1e-9));
  sim.run(sc.duration);
  const Energies e = sim.energies();
  INFO("rolling " << e.rolling << " J of " << ke0 << " J; residual " << e.residual());
  CHECK(e.kinetic + e.rotational < 1e-8 * ke0); // at rest
  CHECK(e.rolling == Approx(ke0).epsilon(1e-4));
  CHECK(std::abs(e.residual()) < 1e-3 * ke0);
}

TEST_CASE("The energy budget is restored from a checkpoint and is off unless asked for",
          "[physics][energy]") {
  json j = bed(1e-5);
  j["generate"][0]["count"] = 150;
  const auto sc = demcal::testing::parse(j);
  Simulation a(sc.setup);
  a.run(0.08);
  const std::string file = std::string(DEMCAL_BINARY_DIR) + "/test_energy_budget.bin";
  a.save_checkpoint(file);
  a.run(0.02);
  Simulation b(sc.setup);
  b.load_checkpoint(file);
  b.run(0.02);
  const Energies ea = a.energies(), eb = b.energies();
  CHECK(ea.normal_damping == eb.normal_damping);
  CHECK(ea.friction == eb.friction);
  CHECK(ea.rolling == eb.rolling);
  CHECK(ea.residual() == eb.residual());

  j.erase("energy_budget");
  Simulation c(demcal::testing::parse(j).setup);
  c.run(0.1);
  const Energies ec = c.energies();
  CHECK_FALSE(ec.budget);
  CHECK(ec.dissipated() == 0.0);
  // The budget is bookkeeping only: the trajectory is the same bit for bit.
  CHECK(ec.kinetic == ea.kinetic);
  CHECK(ec.potential == ea.potential);
  // A checkpoint of a run with the budget does not load into one without.
  CHECK_THROWS_WITH(c.load_checkpoint(file), Catch::Contains("energy_budget"));
}

TEST_CASE("energy.csv and summary.json report the budget after the existing columns",
          "[physics][energy]") {
  json j = bed(1e-5);
  j["generate"][0]["count"] = 60;
  j["output"] = {{"energy_steps", 1000}, {"history_particles", "none"}};
  for (bool budget : {true, false}) {
    j["energy_budget"] = budget;
    const auto sc = demcal::testing::parse(j);
    const std::string dir =
        std::string(DEMCAL_BINARY_DIR) + "/test_energy_budget_out_" + (budget ? "on" : "off");
    {
      Simulation sim(sc.setup);
      Recorder rec(dir, sc, sim.dt()); // closes its files when it goes
      rec.observe(sim);
      const RunSummary run = sim.run(0.05, [&](const Simulation& s) {
        rec.observe(s);
        return true;
      });
      rec.write_summary(sim, run, "summary.json");
    }
    std::ifstream csv(dir + "/energy.csv");
    std::string header, row, last;
    std::getline(csv, header);
    while (std::getline(csv, row))
      last = row;
    CHECK(header == "t,kinetic,rotational,elastic,potential,total,normal_damping,"
                    "tangential_damping,friction,rolling,plastic,dissipated,wall_work,residual");
    CHECK(std::count(last.begin(), last.end(), ',') == 13);
    const json summary = json::parse(std::ifstream(dir + "/summary.json"));
    const json& e = summary["energies"];
    CHECK(e["budget"] == budget);
    if (budget) {
      CHECK(e["dissipated"]["total"].get<double>() > 0.0);
      CHECK(e["closure"].get<double>() < 1e-3);
      CHECK(last.substr(last.rfind(',') + 1) != "");
    } else {
      CHECK_FALSE(e.contains("residual"));
      CHECK(last.back() == ',');
    }
  }
}
