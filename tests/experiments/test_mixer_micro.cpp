// The paddle mixer on the engine at the micro preset: the agitator's kinematics and torque, the
// whole protocol with its outputs, and bad input refused by `demcal simulate mixer` with exit
// status 2 before anything is simulated.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "demcal/engine/simulation.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/experiments/mixer.hpp"
#include "demcal_process.hpp"
#include "experiment_support.hpp"

using namespace demcal;
using namespace demcal::experiments;
using engine::Vec3;

namespace {

MixerOptions micro() {
  MixerOptions o;
  o.preset = "micro";
  o.threads = 1;
  return o;
}

MixerPowder powder(const std::string& name) {
  return demcal::testing::mixer_powder(name);
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  return s;
}

} // namespace

TEST_CASE("Paddles turn at the set rpm and take torque only when touching particles",
          "[integration][mixer]") {
  MixerOptions o = micro();
  o.blank = true;
  o.rpm = 40.0;
  const MixerPreset& pre = mixer_preset("micro");
  const Ft4Parameters p = rescaled_to_mixer(load_material("P_5").defaults, pre, nullptr);
  MixerBuild build = build_mixer(o, p, 0.6, p, 0.6);
  REQUIRE(build.setup.pairs.empty());
  REQUIRE(build.mesh_names.size() == 7);
  // One sphere resting on the vessel bottom under paddle 1 (at phase 0 its blade points along
  // +y; turning positively about +x it reaches the bottom after 3/4 of a turn).
  const PaddlePlacement pad = paddle_layout(o.geometry)[0];
  const double r = pre.particle_radius, R = o.geometry.vessel_radius;
  build.setup.particles.add(0, {pad.x, 0.0, -(R - r)}, {}, {}, r, p.rho_s, 0);
  engine::Simulation sim(build.setup);
  const double omega = rpm_to_rad_s(o.rpm);
  const double duration = 1.5 * std::numbers::pi / omega + 0.4;
  for (std::size_t k = 0; k < sim.meshes().size(); ++k)
    sim.set_mesh_motion(k, agitator_motion(omega, 0.0, 0.0, duration));
  long touching = 0, torque_without_contact = 0, torque_with_contact = 0, others = 0;
  double max_angle_error = 0.0;
  sim.run(duration, [&](const engine::Simulation& s) {
    const engine::MeshWall& paddle = s.meshes()[1];
    // The motion ends at `duration`; run() may step a fraction of a step beyond it.
    max_angle_error = std::max(
        max_angle_error, std::abs(paddle.pose.angle() - omega * std::min(s.time(), duration)));
    engine::MeshContact c[4];
    const Vec3 x = s.particles().x[0];
    const bool touch = paddle.grid->contacts(paddle.pose.to_body(x), r, c, 4) > 0;
    const double tq = paddle.axial_torque();
    touching += touch;
    if (touch && std::abs(tq) > 0.0) ++torque_with_contact;
    if (!touch && tq != 0.0) ++torque_without_contact;
    for (std::size_t k = 2; k < s.meshes().size(); ++k)
      if (s.meshes()[k].axial_torque() != 0.0) ++others;
    return true;
  });
  CHECK(max_angle_error < 1e-9);
  // A blade vertex has turned by omega t about the axis.
  const engine::MeshWall& pw = sim.meshes()[1];
  const Vec3 v0 = pw.grid->mesh().vertices[0];
  const Vec3 v1 = pw.pose.to_world(v0);
  const double turned = std::atan2(v0.y * v1.z - v0.z * v1.y, v0.y * v1.y + v0.z * v1.z);
  const double want = std::remainder(omega * duration, 2.0 * std::numbers::pi);
  CHECK(turned == Approx(want).margin(1e-9));
  CHECK(v1.x == Approx(v0.x).margin(1e-15));
  CHECK(touching > 10);
  CHECK(torque_with_contact == touching);
  CHECK(torque_without_contact == 0);
  CHECK(others == 0);
  // The sphere was pushed: it moved along the direction of motion at the bottom (-y at phase
  // 270 deg: e_t = (0, -sin phi, cos phi) = (0, 1, 0)... the blade sweeps it towards +y).
  CHECK(std::abs(sim.particles().x[0].y) > 0.5 * r);
}

TEST_CASE("The micro mixer runs the whole protocol and writes every output",
          "[integration][mixer]") {
  MixerOptions o = micro();
  o.stops = {0.5};
  demcal::testing::TempDir dir;
  const MixerPowder a = powder("P_5"), b = powder("W_6");
  const MixerResult r = run_mixer(o, a, b);
  INFO(r.reason);
  REQUIRE(r.ok);
  REQUIRE(r.stops.size() == 2);
  CHECK(r.particles_a > 100);
  CHECK(r.particles_b > 100);
  CHECK(r.mass_a >= 0.6);
  CHECK(r.mass_a < 0.61);
  // 1.2 kg of zeolite fills the 13.3 l vessel to some 10 to 30 % (seed: 12 and 25 %).
  CHECK(r.fill_level_percent > 5.0);
  CHECK(r.fill_level_percent < 40.0);
  // The lateral fill is segregated: A on the left, B on the right.
  const MixerStop& s0 = r.stops[0];
  CHECK(s0.t_s == 0.0);
  CHECK(s0.whole.rsd > 0.6);
  CHECK(s0.samples.size() == 8);
  CHECK(s0.samples[0].concentration == Approx(1.0).margin(0.2));
  CHECK(s0.samples[7].concentration == Approx(0.0).margin(0.2));
  const MixerProfileRow& p0 = r.profiles.front();
  CHECK(p0.stop);
  CHECK(p0.profile.concentration.front() > 0.9);
  CHECK(p0.profile.concentration.back() < 0.1);
  CHECK(r.stops[1].t_s == Approx(0.5).margin(r.dt));
  CHECK(r.pk_samples >= 9);
  double pk = 0.0;
  for (double v : r.pk_paddle)
    if (std::isfinite(v)) pk = std::max(pk, v);
  CHECK(pk > 0.0);
  double torque = 0.0;
  for (const MixerTorqueRow& t : r.torque)
    torque += t.shaft_Nm;
  CHECK(torque > 0.0); // the motor drives the paddles through the powder
  write_mixer_outputs(r, o, a, b, dir.path().string());
  const std::string rsd = slurp(dir.file("rsd.csv"));
  CHECK(rsd.rfind("t_s,rsd_whole,rsd_central,rsd_chroma\n", 0) == 0);
  CHECK(std::count(rsd.begin(), rsd.end(), '\n') == 3);
  const std::string samples = slurp(dir.file("samples.csv"));
  CHECK(samples.rfind("t_s,point,x_mm,concentration,L,a,b,chroma\n", 0) == 0);
  CHECK(std::count(samples.begin(), samples.end(), '\n') == 17);
  for (const char* f :
       {"axial_profile.csv", "kinetic_pressure.csv", "kinetic_pressure_paddles.csv", "planes.csv",
        "torque.csv", "rsd.svg", "axial_map.svg", "kinetic_pressure.svg", "torque.svg"})
    CHECK(std::filesystem::file_size(dir.file(f)) > 40);
  const nlohmann::json j = nlohmann::json::parse(slurp(dir.file("summary.json")));
  CHECK(j["fill_level_percent"].get<double>() == Approx(r.fill_level_percent));
  CHECK(j["phases"].size() == r.phases.size());
  CHECK(j["wall_time_s"].get<double>() > 0.0);
}

#ifdef DEMCAL_EXE
TEST_CASE("simulate mixer refuses bad input with exit status 2 before simulating",
          "[integration][mixer]") {
  demcal::testing::TempDir dir;
  const std::string out = dir.file("out");
  const std::string geometry = dir.file("wide.json");
  std::ofstream(geometry) << R"({"paddle_width_mm": 100})";
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"--materials", "P_5", "X_9"}, "unknown material"},
      {{"--materials", "P_5", "W_6", "--rpm", "-5"}, "--rpm"},
      {{"--materials", "P_5", "W_6", "--geometry", geometry}, "overlap"},
      {{"--materials", "P_5", "W_6", "--masses", "20000,20000"}, "vessel"},
      {{"--materials", "P_5", "W_6", "--stops", "2,1"}, "stops must increase"},
      {{"--materials", "P_5"}, "two powders"},
      {{"--materials", "P_5", "W_6", "--fidelity", "huge"}, "preset"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"simulate", "mixer", "--out", out};
    if (std::find(c.args.begin(), c.args.end(), "--fidelity") == c.args.end())
      args.insert(args.end(), {"--fidelity", "micro"});
    args.insert(args.end(), c.args.begin(), c.args.end());
    const auto p = demcal::testing::run_demcal(args);
    INFO(c.message << ": " << p.err);
    CHECK(p.rc == 2);
    CHECK(p.err.find(c.message) != std::string::npos);
    CHECK_FALSE(std::filesystem::exists(out));
  }
}
#endif
