// Mesh walls in the force loop: equivalence with analytic walls, smooth sliding across shared
// edges, and a bed carried by a rotating mesh disc.
#include <catch2/catch.hpp>
#include <cmath>

#include "support.hpp"

using namespace demcal;
using namespace demcal::engine;
using nlohmann::json;

namespace {

json ball_scene(const json& floor, const json& velocity, double gravity) {
  return {
      {"domain", {{"min", {-0.1, -0.1, -0.01}}, {"max", {0.1, 0.1, 0.1}}}},
      {"gravity", {0, 0, gravity}},
      {"materials",
       {{{"name", "ball"}, {"youngs_modulus", 1e8}, {"poisson_ratio", 0.3}, {"density", 2500}},
        {{"name", "steel"}, {"youngs_modulus", 2e11}, {"poisson_ratio", 0.3}, {"density", 7800}}}},
      {"interactions",
       {{{"materials", {"ball", "steel"}},
         {"restitution", 0.5},
         {"friction", 0.3},
         {"rolling_friction", 0.01}}}},
      {"particles",
       {{{"id", 1},
         {"position", {-0.0031, 0.0017, 0.0051}},
         {"velocity", velocity},
         {"radius", 0.005},
         {"material", "ball"}}}},
      {"walls", {floor}},
      {"time_step", 1e-6},
      {"duration", 0.02}};
}

const json analytic_floor = {{"name", "floor"},
                             {"type", "plane"},
                             {"point", {0, 0, 0}},
                             {"normal", {0, 0, 1}},
                             {"material", "steel"}};
const json mesh_floor = {{"name", "floor"},
                         {"type", "mesh"},
                         {"material", "steel"},
                         {"shape",
                          {{"type", "rectangle"},
                           {"center", {0, 0, 0}},
                           {"normal", {0, 0, 1}},
                           {"size_u", 0.1},
                           {"size_v", 0.1},
                           {"nu", 20},
                           {"nv", 20}}}};

} // namespace

TEST_CASE("A sphere rebounds identically from an analytic plane and from its triangulated copy",
          "[physics][mesh]") {
  const json v = {0.3, -0.2, -1.0};
  const auto a = demcal::testing::parse(ball_scene(analytic_floor, v, 0.0));
  const auto m = demcal::testing::parse(ball_scene(mesh_floor, v, 0.0));
  const auto ta = demcal::testing::run_recorded(a.setup, a.duration, 100);
  const auto tm = demcal::testing::run_recorded(m.setup, m.duration, 100);
  const demcal::testing::Sample &ea = ta.of(1).back(), &em = tm.of(1).back();
  REQUIRE(ea.v.z > 0.3); // it did bounce (e = 0.5 with plastic-free Hertz)
  CHECK(em.v.z == Approx(ea.v.z).epsilon(0.005));
  CHECK(em.v.x == Approx(ea.v.x).epsilon(0.005));
  CHECK(em.v.y == Approx(ea.v.y).epsilon(0.005));
  CHECK(em.w.x == Approx(ea.w.x).epsilon(0.005));
}

TEST_CASE("A sphere sliding across shared mesh edges feels no force jump", "[physics][mesh]") {
  // Resting under gravity and sliding over 20 x 20 cells (a hundred edge and vertex crossings):
  // force and trajectory must follow the analytic plane's.
  const json v = {0.8, 0.35, 0.0};
  json ja = ball_scene(analytic_floor, v, -9.81), jm = ball_scene(mesh_floor, v, -9.81);
  const double m = 2500.0 * 4.0 / 3.0 * M_PI * 1.25e-7,
               es = 1.0 / ((1 - 0.09) / 1e8 + (1 - 0.09) / 2e11);
  const double d = std::pow(m * 9.81 / (4.0 / 3.0 * es * std::sqrt(0.005)), 2.0 / 3.0);
  for (json* j : {&ja, &jm}) {
    (*j)["particles"][0]["position"] = {-0.04, -0.02, 0.005 - d};
    (*j)["duration"] = 0.08;
  }
  Simulation sa(demcal::testing::parse(ja).setup), sm(demcal::testing::parse(jm).setup);
  double worst_f = 0, worst_x = 0;
  sa.run(0.08, [&](const Simulation&) {
    sm.step();
    worst_f = std::max(worst_f, norm(sm.meshes()[0].force - sa.walls()[0].force));
    worst_x = std::max(worst_x, norm(sm.particles().x[0] - sa.particles().x[0]));
    return true;
  });
  INFO("largest force difference " << worst_f << " N (weight " << m * 9.81 << " N), position "
                                   << worst_x << " m");
  CHECK(worst_f < 1e-6 * m * 9.81);
  CHECK(worst_x < 1e-9);
  CHECK(sm.particles().x[0].x > 0.0); // it really crossed the patch
}

TEST_CASE("A bed of pairs settles in a rotating mesh bowl and turns with it without losing one",
          "[physics][mesh]") {
  const double omega = 2.0;
  json j = {
      {"seed", 3},
      {"domain", {{"min", {-0.08, -0.08, -0.01}}, {"max", {0.08, 0.08, 0.06}}}},
      {"materials",
       {{{"name", "powder"}, {"youngs_modulus", 5e6}, {"poisson_ratio", 0.3}, {"density", 2500}},
        {{"name", "steel"}, {"youngs_modulus", 2e11}, {"poisson_ratio", 0.3}, {"density", 7800}}}},
      {"interactions",
       {{{"materials", {"powder", "powder"}},
         {"restitution", 0.4},
         {"friction", 0.5},
         {"rolling_friction", 0.1}},
        {{"materials", {"powder", "steel"}},
         {"restitution", 0.4},
         {"friction", 0.6},
         {"rolling_friction", 0.1}}}},
      {"generate",
       {{{"count", 150},
         {"material", "powder"},
         {"radius", 0.0012},
         {"shape", "pair"},
         {"region",
          {{"type", "cylinder"},
           {"center", {0, 0, 0}},
           {"radius", 0.03},
           {"z_min", 0.001},
           {"z_max", 0.03}}}}}},
      {"walls",
       {{{"name", "disc"},
         {"type", "mesh"},
         {"material", "steel"},
         {"shape",
          {{"type", "disc"},
           {"center", {0, 0, 0}},
           {"normal", {0, 0, 1}},
           {"radius", 0.06},
           {"segments", 48},
           {"rings", 6}}},
         {"motion",
          {{"angular_velocity", omega},
           {"axis", {0, 0, 1}},
           {"origin", {0, 0, 0}},
           {"start", 0.2}}}},
        {{"name", "rim"},
         {"type", "mesh"},
         {"material", "steel"},
         {"shape",
          {{"type", "cylinder"},
           {"center", {0, 0, 0}},
           {"axis", {0, 0, 1}},
           {"radius", 0.045},
           {"z_min", 0.0},
           {"z_max", 0.04},
           {"segments", 96},
           {"layers", 4},
           {"inward", true}}},
         {"motion",
          {{"angular_velocity", omega},
           {"axis", {0, 0, 1}},
           {"origin", {0, 0, 0}},
           {"start", 0.2}}}}}},
      {"time_step", 1e-5},
      {"duration", 0.5}};
  const auto sc = demcal::testing::parse(j);
  Simulation sim(sc.setup);
  const RunSummary s = sim.run(sc.duration);
  REQUIRE(s.status == RunStatus::completed);
  const Bodies& p = sim.bodies();
  REQUIRE(p.size() == 150);
  REQUIRE(sim.particles().size() == 300);
  // Mean angular velocity of the bed about the disc axis, (x v_y - y v_x)/rho^2 weighted by rho^2.
  double num = 0, den = 0;
  std::size_t above = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    num += p.x[i].x * p.v[i].y - p.x[i].y * p.v[i].x;
    den += p.x[i].x * p.x[i].x + p.x[i].y * p.x[i].y;
    above += p.x[i].z > 0.0;
  }
  CHECK(above == p.size());
  CHECK(num / den == Approx(omega).epsilon(0.05));
  // The disc and its rim carry the weight of the bed.
  double weight = 0;
  for (double mass : p.m)
    weight += mass * 9.81;
  CHECK(-(sim.meshes()[0].force.z + sim.meshes()[1].force.z) == Approx(weight).epsilon(0.05));
}

TEST_CASE("Near lists find the same mesh contacts as a grid query at every step",
          "[physics][mesh]") {
  // A bed of paired particles stirred by two paddles (closed box meshes) turning at 20 rad/s, on
  // two threads (600 spheres: the parallel loops): the near lists must be rebuilt
  // as the paddles turn (a tip moves a skin in a few dozen steps), and the run must be bit for
  // bit the one that queries the mesh grid for every sphere.
  auto scene = [](bool near_lists) {
    json walls = demcal::testing::vessel_walls(0.03, "steel");
    // A closed box turning about z at 20 rad/s from t = 0.05 s.
    auto paddle = [](const char* name, const json& lo, const json& hi) {
      return json{
          {"name", name},
          {"type", "mesh"},
          {"material", "steel"},
          {"shape",
           {{"type", "box"}, {"min", lo}, {"max", hi}, {"inward", false}, {"divisions", 3}}},
          {"motion",
           {{"angular_velocity", 20.0},
            {"axis", {0, 0, 1}},
            {"origin", {0, 0, 0}},
            {"start", 0.05}}}};
    };
    walls.push_back(paddle("paddle", {-0.025, -0.003, 0.004}, {0.025, 0.003, 0.012}));
    // A second, one-armed paddle at right angles to the first, clear of it and turning with it:
    // the skipped (sphere, mesh) entries of the gather and the slots a rebuild carries are per
    // mesh.
    walls.push_back(paddle("cross_paddle", {-0.003, 0.006, 0.004}, {0.003, 0.025, 0.012}));
    json j = {
        {"domain", {{"min", {-0.04, -0.04, -0.01}}, {"max", {0.04, 0.04, 0.3}}}},
        {"gravity", {0, 0, -9.81}},
        {"materials",
         {{{"name", "powder"}, {"youngs_modulus", 5e6}, {"poisson_ratio", 0.3}, {"density", 2500}},
          {{"name", "steel"},
           {"youngs_modulus", 2e11},
           {"poisson_ratio", 0.3},
           {"density", 7800}}}},
        {"interactions",
         {{{"materials", {"powder", "powder"}},
           {"restitution", 0.5},
           {"friction", 0.5},
           {"rolling_friction", 0.05}},
          {{"materials", {"powder", "steel"}},
           {"restitution", 0.4},
           {"friction", 0.4},
           {"rolling_friction", 0.05}}}},
        {"generate",
         {{{"count", 300},
           {"material", "powder"},
           {"radius", 0.0015},
           {"shape", "pair"},
           {"region",
            {{"type", "cylinder"},
             {"center", {0, 0, 0}},
             {"radius", 0.026},
             {"z_min", 0.002},
             {"z_max", 0.05}}}}}},
        {"walls", walls},
        {"neighbor", {{"mesh_near_lists", near_lists}}},
        {"seed", 11},
        {"threads", 2},
        {"time_step", 1e-5},
        {"duration", 0.15}};
    return demcal::testing::parse(j);
  };
  const auto a = scene(true), b = scene(false);
  Simulation with(a.setup), without(b.setup);
  const RunSummary sa = with.run(a.duration), sb = without.run(b.duration);
  REQUIRE(sa.status == RunStatus::completed);
  REQUIRE(sb.status == RunStatus::completed);
  const Particles &pa = with.particles(), &pb = without.particles();
  REQUIRE(pa.size() == pb.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < pa.size(); ++i)
    differ += pa.id[i] != pb.id[i] || pa.x[i].x != pb.x[i].x || pa.x[i].y != pb.x[i].y ||
              pa.x[i].z != pb.x[i].z || pa.v[i].x != pb.v[i].x || pa.w[i].z != pb.w[i].z;
  CHECK(differ == 0);
  CHECK(with.meshes()[0].torque.z == without.meshes()[0].torque.z);
  CHECK(with.meshes()[1].torque.z == without.meshes()[1].torque.z);
  CHECK(std::abs(with.meshes()[1].torque.z) > 0.0);
  // The paddle touched the bed, and the turning paddle forced rebuilds of its own: at 20 rad/s the
  // corners of the bed's box, about 37 mm from the axis, move half the 0.6 mm skin in 41 steps, so
  // the 10000 steps it turns take more than 200 builds whatever the particles do.
  CHECK(std::abs(with.meshes()[0].torque.z) > 0.0);
  CHECK(with.neighbor_list().builds > 200);
}
