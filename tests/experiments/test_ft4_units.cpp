// FT4 measurement model, parameter sets, presets and material files: closed forms, no DEM.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "demcal/experiments/ft4.hpp"
#include "demcal/experiments/ft4_measure.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/util/error.hpp"
#include "temp_dir.hpp"

using namespace demcal;
using namespace demcal::experiments;

namespace {
constexpr double kPi = 3.14159265358979323846;
const double kAlpha = 5.0 * kPi / 180.0;
} // namespace

TEST_CASE("Helix kinematics satisfy tan alpha = v_z over omega R", "[unit][ft4]") {
  // NOTES.md section 4: at 100 mm/s v_z = 8.716 mm/s and omega = 4.151 rad/s; 70 -> 6.101 and
  // 2.906; 40 -> 3.486 and 1.660; 10 -> 0.872 and 0.415.
  const double expect[4][3] = {{0.1, 8.716e-3, 4.151},
                               {0.07, 6.101e-3, 2.906},
                               {0.04, 3.486e-3, 1.660},
                               {0.01, 0.872e-3, 0.415}};
  for (const auto& row : expect) {
    const Helix h = helix(row[0], 0.024, kAlpha);
    CHECK(h.v_z == Approx(row[1]).epsilon(1e-3));
    CHECK(h.omega == Approx(row[2]).epsilon(1e-3));
    CHECK(h.v_z / (h.omega * 0.024) == Approx(std::tan(kAlpha)).epsilon(1e-3));
    CHECK(std::hypot(h.v_z, h.omega * 0.024) == Approx(row[0]).epsilon(1e-12));
  }
  // 70 mm of travel at 100 mm/s takes 8.0 s: about 161 samples at 20 Hz.
  CHECK(0.07 / helix(0.1, 0.024, kAlpha).v_z == Approx(8.03).epsilon(2e-3));
}

TEST_CASE("Window means average each 50 ms window", "[unit][ft4]") {
  WindowAverager avg(1.0, 0.05);
  std::vector<WindowMean> got;
  WindowMean m;
  // 10 steps of 5 ms per window; F = step index, so each mean is the window's middle index.
  for (int k = 1; k <= 40; ++k)
    if (avg.add(1.0 + 0.005 * k, 0.001 * k, k, 2.0 * k, -k, m)) got.push_back(m);
  REQUIRE(got.size() == 4);
  for (std::size_t w = 0; w < got.size(); ++w) {
    CHECK(got[w].n == 10);
    CHECK(got[w].force == Approx(10.0 * static_cast<double>(w) + 5.5));
    CHECK(got[w].torque == Approx(2.0 * (10.0 * static_cast<double>(w) + 5.5)));
    CHECK(got[w].blade_fz == Approx(-(10.0 * static_cast<double>(w) + 5.5)));
    CHECK(got[w].t_mid == Approx(1.0 + 0.05 * (static_cast<double>(w) + 0.5)));
  }
}

TEST_CASE("Flow energy of a prescribed force and torque signal has the closed form",
          "[unit][ft4]") {
  // F(z) = a + b z and T(z) = c z over 70 mm, sampled as the FT4 does (window means at 20 Hz,
  // dz = v_z / 20): E = a L + b L^2 / 2 + c L^2 / (2 R tan alpha). Window means of a linear
  // signal equal its value at the window centre, so the midpoint sum is exact.
  const double a = 0.3, b = 40.0, c = 0.05, R = 0.024, L = 0.07;
  const Helix h = helix(0.1, R, kAlpha);
  const double dt = 1e-4, window = 0.05;
  WindowAverager avg(0.0, window);
  std::vector<double> inc;
  WindowMean m;
  const long steps = std::lround(L / h.v_z / dt);
  for (long k = 1; k <= steps; ++k) {
    const double zc = h.v_z * (static_cast<double>(k) - 0.5) * dt; // mid-step depth
    if (avg.add(static_cast<double>(k) * dt, zc, a + b * zc, c * zc, 0.0, m))
      inc.push_back(flow_energy_increment(m.force, m.torque, R, kAlpha, h.v_z * window));
  }
  const std::vector<double> ec = cumulative(inc);
  const double z_end = h.v_z * window * static_cast<double>(inc.size());
  const double exact =
      a * z_end + b * z_end * z_end / 2 + c * z_end * z_end / (2 * R * std::tan(kAlpha));
  REQUIRE(!ec.empty());
  CHECK(ec.back() == Approx(exact).epsilon(1e-9));
  // The torque term dominates, as on the instrument: 1/(R tan alpha) = 476 per metre.
  CHECK(1.0 / (R * std::tan(kAlpha)) == Approx(476.2).epsilon(1e-3));
}

TEST_CASE("Parameter sets rescale f0 with L^2 and surface energy with L", "[unit][ft4]") {
  Ft4Parameters p;
  p.preset = "quick";
  p.f0 = -1e-4;
  p.surface_energy = 2.0;
  std::string warning;
  const Ft4Preset& micro = ft4_preset("micro");
  const Ft4Parameters q = rescaled(p, micro, &warning);
  const double s = micro.particle_radius / ft4_preset("quick").particle_radius;
  CHECK(q.preset == "micro");
  CHECK(q.f0 == Approx(p.f0 * s * s));
  CHECK(q.surface_energy == Approx(p.surface_energy * s));
  CHECK(q.e == p.e);
  CHECK(q.rho_s == p.rho_s);
  CHECK(warning.find("rescaled") != std::string::npos);
  const Ft4Parameters back = rescaled(q, ft4_preset("quick"), &warning);
  CHECK(back.f0 == Approx(p.f0));
  CHECK(rescaled(p, ft4_preset("quick"), &warning).f0 == p.f0);
  CHECK(warning.empty());
}

TEST_CASE("Parameter files round trip and reject bad values with the JSON path", "[unit][ft4]") {
  demcal::testing::TempDir dir;
  Ft4Parameters p;
  p.material = "P_32";
  p.preset = "micro";
  p.source = "test";
  p.mu_pp = 0.7;
  p.f0 = -3e-4;
  const std::string file = (dir.path() / "p.json").string();
  save_parameters(p, file);
  const Ft4Parameters q = load_parameters(file);
  CHECK(q.material == "P_32");
  CHECK(q.preset == "micro");
  CHECK(q.mu_pp == p.mu_pp);
  CHECK(q.f0 == p.f0);
  auto write = [&](const std::string& text) {
    std::ofstream(file) << text;
    return file;
  };
  auto message = [&](const std::string& text) {
    try {
      load_parameters(write(text));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  CHECK_THAT(message(R"({"parameters": {"f0": 1e-4}})"), Catch::Contains("/parameters/f0"));
  CHECK_THAT(message(R"({"parameters": {"chi": 1.5}})"), Catch::Contains("/parameters/chi"));
  CHECK_THAT(message(R"({"parameters": {"lambda_p": 1.0}})"),
             Catch::Contains("/parameters/lambda_p"));
  CHECK_THAT(message(R"({"parameters": {"mu": 0.5}})"), Catch::Contains("unknown DEM parameter"));
  CHECK_THAT(message(R"({"preset": "huge", "parameters": {}})"), Catch::Contains("micro, quick"));
  Ft4Parameters r;
  CHECK_THROWS_AS(set_parameter(r, "e", 0.0), InputError);
  CHECK_THROWS_AS(set_parameter(r, "psi", 1.01), InputError);
  CHECK_NOTHROW(set_parameter(r, "psi", 1.0));
}

TEST_CASE("Every bundled material file loads with its name and sources", "[unit][ft4]") {
  const std::vector<std::string> names = material_names();
  for (const char* want : {"P_5", "P_14", "P_19", "P_32", "B_30", "W_6"})
    CHECK(std::find(names.begin(), names.end(), want) != names.end());
  for (const std::string& n : names) {
    const MaterialFile m = load_material(n);
    CHECK(m.name == n);
    CHECK(m.json.at("name").get<std::string>() == n);
    CHECK(!m.defaults.source.empty());
    CHECK(m.defaults.material == n);
    CHECK(m.ranges.size() == ft4_factor_names().size());
    for (const auto& [factor, range] : m.ranges) {
      const double v = get_parameter(m.defaults, factor);
      CHECK(v >= range.first);
      CHECK(v <= range.second);
    }
    for (const auto& item : m.json.at("facts").items())
      CHECK(item.value().contains("source"));
  }
  CHECK_THROWS_WITH(load_material("P_99"), Catch::Contains("unknown material \"P_99\""));
}

TEST_CASE("FT4 options are validated before anything is simulated", "[unit][ft4]") {
  Ft4Parameters p;
  p.preset = "micro";
  Ft4Options o;
  o.preset = "micro";
  CHECK_NOTHROW(validate(o, p));
  auto rejects = [&](auto edit, const char* text) {
    Ft4Options bad = o;
    edit(bad);
    CHECK_THROWS_WITH(validate(bad, p), Catch::Contains(text));
  };
  rejects([](Ft4Options& x) { x.tip_speed = 0.0; }, "tip speed");
  rejects([](Ft4Options& x) { x.tip_speed = -0.1; }, "tip speed");
  rejects([](Ft4Options& x) { x.split_height = 0.06; }, "lower than the stroke");
  rejects([](Ft4Options& x) { x.fill_pairs = 20; }, "lower than the split height");
  rejects([](Ft4Options& x) { x.split = "scrape"; }, "delete, sweep");
  rejects([](Ft4Options& x) { x.helix_angle_deg = 90.0; }, "helix angle");
  rejects([](Ft4Options& x) { x.preset = "tiny"; }, "unknown fidelity preset");
  Ft4Parameters wet = p;
  wet.f0 = 1e-3;
  CHECK_THROWS_WITH(validate(o, wet), Catch::Contains("f0"));
}
