// Protocols of several phases: removing bodies mid-run and re-planning wall and mesh motions.
#include <catch2/catch.hpp>
#include <cmath>

#include "demcal/engine/mesh.hpp"
#include "support.hpp"

using namespace demcal;
using namespace demcal::engine;
using nlohmann::json;

namespace {

json settled_bed(const char* shape) {
  json gen = {{"count", 120},
              {"material", "p"},
              {"radius", 2e-3},
              {"region",
               {{"type", "cylinder"},
                {"center", {0, 0, 0}},
                {"radius", 0.012},
                {"z_min", 0.003},
                {"z_max", 0.08}}}};
  if (std::string(shape) == "pair") {
    gen["shape"] = "pair";
    gen["aspect_ratio"] = 1.25;
  }
  return {{"domain", {{"min", {-0.02, -0.02, -0.01}}, {"max", {0.02, 0.02, 0.1}}}},
          {"seed", 3},
          {"materials",
           {{{"name", "p"}, {"shear_modulus", 1e6}, {"poisson_ratio", 0.25}, {"density", 1500}},
            {{"name", "glass"},
             {"shear_modulus", 2.6e10},
             {"poisson_ratio", 0.22},
             {"density", 2500}}}},
          {"interactions",
           {{{"materials", {"p", "p"}},
             {"model", "eepa"},
             {"restitution", 0.5},
             {"friction", 0.5},
             {"rolling_friction", 0.01},
             {"pull_off_force", -1e-5},
             {"surface_energy", 0.1}},
            {{"materials", {"p", "glass"}}, {"restitution", 0.5}, {"friction", 0.3}}}},
          {"generate", {gen}},
          {"walls", testing::vessel_walls(0.015, "glass")},
          {"time_step", {{"dt", 2e-5}, {"max_contact_fraction", 0.3}}},
          {"duration", 0.0}};
}

} // namespace

TEST_CASE("Removing bodies keeps the others and their contact histories", "[physics][protocol]") {
  for (const char* shape : {"sphere", "pair"}) {
    INFO(shape);
    Scenario sc = testing::parse(settled_bed(shape));
    Simulation sim(sc.setup);
    SettleOptions so;
    so.kinetic_energy = 1e-9;
    so.max_time = 1.5;
    const SettleResult st = sim.settle(so);
    REQUIRE(st.run.status == RunStatus::completed);
    const std::size_t before = sim.bodies().size();
    double top = 0.0;
    for (const Vec3& x : sim.bodies().x)
      top = std::max(top, x.z);
    const double cut = 0.6 * top;
    std::size_t above = 0;
    for (const Vec3& x : sim.bodies().x)
      above += x.z > cut;
    REQUIRE(above > 0);
    const std::size_t removed =
        sim.remove_bodies([&](std::size_t i) { return sim.bodies().x[i].z > cut; });
    CHECK(removed == above);
    CHECK(sim.bodies().size() == before - above);
    const std::size_t spheres = std::string(shape) == "pair" ? 2 : 1;
    CHECK(sim.particles().size() == spheres * sim.bodies().size());
    for (std::size_t i = 0; i < sim.bodies().size(); ++i) {
      CHECK(sim.bodies().x[i].z <= cut);
      for (std::size_t c = 0; c < sim.bodies().spheres[i]; ++c)
        CHECK(sim.particles().body[sim.bodies().slot[i][c]] == i);
    }
    // The bed below the cut was at rest with its plastic and tangential histories; kept, they
    // hold it still. Histories lost would let every cohesive contact spring back at once.
    const double ke0 = sim.kinetic_energy();
    const RunSummary r = sim.run(0.05);
    REQUIRE(r.status == RunStatus::completed);
    CHECK(sim.kinetic_energy() < 1e-6);
    CHECK(ke0 < 1e-8);
    CHECK(sim.remove_bodies([](std::size_t) { return false; }) == 0);
  }
}

TEST_CASE("A re-planned motion continues the path without a jump", "[unit][protocol]") {
  // A helix in two segments (set at run time) lands where one uninterrupted helix does.
  Motion whole;
  whole.velocity = {0, 0, -0.01};
  whole.angular_velocity = 4.0;
  whole.origin = {0, 0, 0.1};
  Motion first = whole;
  first.end = 0.3;
  Motion second = whole;
  second.start = 0.3;
  second.offset = first.shift(0.3);
  second.angle0 = first.angle(0.3);
  for (double t : {0.0, 0.1, 0.3, 0.5, 1.2}) {
    const Motion& m = t < 0.3 ? first : second;
    CHECK(norm(m.shift(t) - whole.shift(t)) < 1e-15);
    CHECK(m.angle(t) == Approx(whole.angle(t)).margin(1e-14));
    const RigidPose a = RigidPose::at(m, t), b = RigidPose::at(whole, t);
    const Vec3 p{0.02, 0.01, 0.1};
    CHECK(norm(a.to_world(p) - b.to_world(p)) < 1e-14);
  }
  // A wall follows the same closed form.
  Wall w;
  w.geometry.type = WallType::plane;
  w.geometry.point = {0.01, 0, 0.1};
  w.motion = second;
  w.place(0.8);
  Wall ref = w;
  ref.motion = whole;
  ref.place(0.8);
  CHECK(norm(w.current.point - ref.current.point) < 1e-15);
}

TEST_CASE("The energy budget still closes after bodies are removed", "[physics][protocol]") {
  json j = settled_bed("pair");
  j["energy_budget"] = true;
  Scenario sc = testing::parse(j);
  Simulation sim(sc.setup);
  REQUIRE(sim.run(0.3).status == RunStatus::completed);
  const Energies e0 = sim.energies();
  REQUIRE(e0.budget);
  const double scale = e0.dissipated();
  REQUIRE(scale > 0.0);
  const double before = std::abs(e0.residual()) / scale;
  double top = 0.0;
  for (const Vec3& x : sim.bodies().x)
    top = std::max(top, x.z);
  REQUIRE(sim.remove_bodies([&](std::size_t i) { return sim.bodies().x[i].z > 0.5 * top; }) > 0);
  const Energies e1 = sim.energies();
  CHECK(e1.removed > 0.0);
  // The removal itself books exactly what left: the residual does not move, and neither do the
  // dissipated terms.
  CHECK(std::abs(e1.residual() - e0.residual()) < 1e-12 * std::abs(e0.initial) + 1e-15);
  CHECK(e1.friction == Approx(e0.friction).epsilon(1e-12));
  CHECK(e1.plastic == Approx(e0.plastic).epsilon(1e-12));
  REQUIRE(sim.run(0.1).status == RunStatus::completed);
  const Energies e2 = sim.energies();
  CHECK(std::abs(e2.residual()) / e2.dissipated() < std::max(2.0 * before, 1e-3));
}

TEST_CASE("Re-planning a wall's motion keeps every wall contact history", "[physics][protocol]") {
  // The bed with a lid far above it. Re-planning the lid's motion (moving, then still) changes
  // which walls are near which spheres between rebuilds; the base and vessel contacts must keep
  // their tangential springs through it, so the bed moves bit for bit as it does without the
  // re-plan (the lid never touches a sphere).
  json j = settled_bed("sphere");
  j["walls"].push_back({{"name", "lid"},
                        {"type", "plane"},
                        {"point", {0, 0, 0.095}},
                        {"normal", {0, 0, -1}},
                        {"material", "glass"}});
  const Scenario sc = testing::parse(j);
  Simulation plain(sc.setup), replanned(sc.setup);
  for (Simulation* sim : {&plain, &replanned})
    REQUIRE(sim->run(0.1).status == RunStatus::completed);
  const std::size_t lid = 2;
  REQUIRE(replanned.walls()[lid].name == "lid");
  Motion up;
  up.velocity = {0, 0, 1e-3};
  up.start = replanned.time();
  replanned.set_wall_motion(lid, up);
  REQUIRE(plain.run(0.02).status == RunStatus::completed);
  REQUIRE(replanned.run(0.02).status == RunStatus::completed);
  Motion still;
  still.offset = up.shift(replanned.time());
  still.start = replanned.time();
  replanned.set_wall_motion(lid, still);
  REQUIRE(plain.run(0.02).status == RunStatus::completed);
  REQUIRE(replanned.run(0.02).status == RunStatus::completed);
  CHECK(replanned.walls()[lid].current.point.z > 0.095);
  CHECK(plain.contact_count() > 0);
  const Particles &a = plain.particles(), &b = replanned.particles();
  REQUIRE(a.size() == b.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    differ += (a.x[i].x != b.x[i].x || a.x[i].y != b.x[i].y || a.x[i].z != b.x[i].z ||
               a.w[i].x != b.w[i].x || a.w[i].y != b.w[i].y || a.w[i].z != b.w[i].z)
                  ? 1
                  : 0;
  CHECK(differ == 0);
  for (std::size_t w = 0; w < 2; ++w) {
    CHECK(plain.walls()[w].force.x == replanned.walls()[w].force.x);
    CHECK(plain.walls()[w].force.z == replanned.walls()[w].force.z);
  }
}
