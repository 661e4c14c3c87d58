// Checkpoint then restart continues bit for bit; unusable checkpoints are rejected clearly.
#include <catch2/catch.hpp>
#include <cstdio>
#include <fstream>

#include "demcal/util/error.hpp"
#include "support.hpp"

using namespace demcal;
using namespace demcal::engine;
using nlohmann::json;

namespace {

json bed() {
  return {
      {"seed", 11},
      {"domain", {{"min", {-0.03, -0.03, -0.005}}, {"max", {0.03, 0.03, 0.08}}}},
      {"materials",
       {{{"name", "powder"}, {"shear_modulus", 1e6}, {"poisson_ratio", 0.3}, {"density", 2000}},
        {{"name", "steel"}, {"youngs_modulus", 2e11}, {"poisson_ratio", 0.3}, {"density", 7800}}}},
      {"interactions",
       {{{"materials", {"powder", "powder"}},
         {"model", "eepa"},
         {"restitution", 0.5},
         {"friction", 0.5},
         {"rolling_friction", 0.01},
         {"surface_energy", 0.02},
         {"pull_off_force", -1e-5}},
        {{"materials", {"powder", "steel"}}, {"restitution", 0.5}, {"friction", 0.4}}}},
      {"generate",
       {{{"count", 120},
         {"material", "powder"},
         {"radius", 0.0015},
         {"shape", "pair"},
         {"region",
          {{"type", "cylinder"},
           {"center", {0, 0, 0}},
           {"radius", 0.02},
           {"z_min", 0.002},
           {"z_max", 0.05}}}},
        {{"count", 80},
         {"material", "powder"},
         {"radius", 0.0014},
         {"region",
          {{"type", "cylinder"},
           {"center", {0, 0, 0}},
           {"radius", 0.02},
           {"z_min", 0.05},
           {"z_max", 0.07}}}}}},
      {"walls",
       {{{"name", "base"},
         {"type", "mesh"},
         {"material", "steel"},
         {"shape",
          {{"type", "disc"}, {"center", {0, 0, 0}}, {"normal", {0, 0, 1}}, {"radius", 0.028}}},
         {"motion", {{"angular_velocity", 3.0}}}},
        {{"name", "vessel"},
         {"type", "cylinder"},
         {"point", {0, 0, 0}},
         {"radius", 0.025},
         {"material", "steel"}}}},
      {"time_step", 1e-5},
      {"duration", 0.01}};
}

std::string temp(const char* name) {
  return std::string(DEMCAL_BINARY_DIR) + "/" + name;
}

} // namespace

TEST_CASE("Checkpoint then restart gives the same trajectory as an uninterrupted run bit for bit",
          "[physics][checkpoint]") {
  const auto sc = demcal::testing::parse(bed());
  Simulation a(sc.setup);
  a.run(0.12); // pairs landing on the turning disc, contacts forming, list rebuilt many times
  const std::string file = temp("test_checkpoint.bin");
  a.save_checkpoint(file);
  a.run(0.03);
  Simulation b(sc.setup);
  b.load_checkpoint(file);
  CHECK(b.time() == Approx(0.12));
  b.run(0.03);
  REQUIRE(a.steps() == b.steps());
  const Bodies &ba = a.bodies(), &bb = b.bodies();
  std::size_t differ = 0;
  for (std::size_t i = 0; i < ba.size(); ++i) {
    differ += ba.x[i].x != bb.x[i].x || ba.x[i].y != bb.x[i].y || ba.x[i].z != bb.x[i].z;
    differ += ba.v[i].x != bb.v[i].x || ba.w[i].z != bb.w[i].z || ba.q[i].w != bb.q[i].w;
  }
  CHECK(differ == 0);
  CHECK(a.meshes()[0].force.z == b.meshes()[0].force.z);
  CHECK(a.contact_count() > 100); // the state carried real contact histories
}

TEST_CASE("Unusable checkpoints are rejected with a clear message", "[unit][checkpoint]") {
  const auto sc = demcal::testing::parse(bed());
  Simulation a(sc.setup);
  const std::string file = temp("test_checkpoint_bad.bin");
  SECTION("not a checkpoint") {
    std::ofstream(file) << "hello";
    CHECK_THROWS_WITH(a.load_checkpoint(file), Catch::Contains("missing DEMCALCK header"));
  }
  SECTION("truncated") {
    a.save_checkpoint(file);
    std::ifstream in(file, std::ios::binary);
    std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(file, std::ios::binary) << all.substr(0, all.size() / 2);
    CHECK_THROWS_WITH(a.load_checkpoint(file), Catch::Contains("truncated"));
  }
  SECTION("another setup") {
    a.save_checkpoint(file);
    json j = bed();
    j["generate"][1]["count"] = 79;
    Simulation other(demcal::testing::parse(j).setup);
    CHECK_THROWS_WITH(other.load_checkpoint(file), Catch::Contains("different setup"));
  }
  SECTION("missing") {
    CHECK_THROWS_AS(a.load_checkpoint(temp("no_such_checkpoint.bin")), InputError);
  }
}
