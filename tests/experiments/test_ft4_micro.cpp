// The FT4 Basic Flow Energy test end to end at the micro preset (a few hundred pairs): the blank
// check, the measurement's sign conventions, and the contrasts a calibration relies on.
#include <catch2/catch.hpp>
#include <cmath>
#include <mutex>
#include <thread>

#include "demcal/experiments/ft4.hpp"
#include "demcal/experiments/materials.hpp"

using namespace demcal;
using namespace demcal::experiments;

namespace {

Ft4Options micro_options(std::uint64_t seed) {
  Ft4Options o;
  o.preset = "micro";
  o.seed = seed;
  o.threads = 1;
  return o;
}

Ft4Parameters p32() {
  return rescaled(load_material("P_32").defaults, ft4_preset("micro"), nullptr);
}

struct Job {
  Ft4Parameters params;
  std::uint64_t seed;
  Ft4Result result;
};

/// Runs the jobs on two threads (the CI machine has two cores; each run is serial).
void run_all(std::vector<Job>& jobs) {
  std::mutex m;
  std::size_t next = 0;
  auto worker = [&] {
    for (;;) {
      std::size_t k;
      {
        std::lock_guard<std::mutex> lock(m);
        if (next == jobs.size()) return;
        k = next++;
      }
      jobs[k].result = run_ft4(micro_options(jobs[k].seed), jobs[k].params);
    }
  };
  std::thread a(worker), b(worker);
  a.join();
  b.join();
}

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v)
    s += x;
  return s / static_cast<double>(v.size());
}

double sd(const std::vector<double>& v) {
  const double mu = mean(v);
  double s = 0.0;
  for (double x : v)
    s += (x - mu) * (x - mu);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

} // namespace

TEST_CASE("A blade turning in an empty vessel gives zero torque and no tared force",
          "[integration][ft4]") {
  Ft4Options o = micro_options(1);
  o.blank = true;
  const Ft4Result r = run_ft4(o, p32());
  REQUIRE(r.ok);
  REQUIRE(r.tests.size() == 1);
  const Ft4Test& t = r.tests[0];
  CHECK(t.curve.size() >= 160);
  CHECK(t.tare_N == 0.0);
  for (const Ft4Sample& s : t.curve) {
    CHECK(s.F_N == 0.0);
    CHECK(s.T_Nm == 0.0);
  }
  CHECK(t.E_T_mJ == 0.0);
  CHECK(r.bed_particles == 0);
}

TEST_CASE("FT4 micro: tare, rising base force and the friction contrast", "[integration][ft4]") {
  const Ft4Parameters base = p32();
  Ft4Parameters slippery = base;
  slippery.mu_pp = 0.2;
  std::vector<Job> jobs;
  for (std::uint64_t s : {1, 2, 3})
    jobs.push_back({base, s, {}});
  for (std::uint64_t s : {1, 2})
    jobs.push_back({slippery, s, {}});
  run_all(jobs);
  for (const Job& j : jobs) {
    INFO("seed " << j.seed << ": " << j.result.reason);
    REQUIRE(j.result.ok);
  }

  {
    // The bed and the tare.
    const Ft4Result& r = jobs[0].result;
    // The split bed: mass over the 80 mm vessel volume, a plausible solid fraction of pairs.
    const double volume = 3.14159265358979 * 0.025 * 0.025 * 0.08;
    CHECK(r.bulk_density == Approx(r.bed_mass_kg / volume));
    const double solid_fraction = r.bulk_density / r.parameters.rho_s;
    CHECK(solid_fraction > 0.35);
    CHECK(solid_fraction < 0.68);
    // Tared when the blade reaches the bed: the load cell then carries the bed's weight.
    CHECK(r.tests[0].tare_N == Approx(r.bed_mass_kg * 9.81).epsilon(0.05));
    // 70 mm at 8.716 mm/s in 50 ms windows.
    CHECK(r.tests[0].curve.size() >= 160);
    CHECK(r.tests[0].curve.size() <= 163);
  }

  {
    // The anti-clockwise stroke of the twisted blade compacts the powder ahead of it (NOTES.md
    // section 4): the vessel's tared force grows with depth and is positive at the bottom.
    for (std::size_t k = 0; k < 3; ++k) {
      const std::vector<Ft4Sample>& c = jobs[k].result.tests[0].curve;
      const std::size_t third = c.size() / 3;
      double early = 0.0, late = 0.0;
      for (std::size_t i = 0; i < third; ++i) {
        early += c[i].F_N;
        late += c[c.size() - third + i].F_N;
      }
      CHECK(late > early);
      CHECK(late > 0.0);
      CHECK(jobs[k].result.tests[0].E_T_mJ > 0.0);
    }
  }

  {
    // Friction raises E_T by more than 3 seed SDs. (Cohesion does not, at this preset: see
    // docs/ft4.md, "What the micro preset shows".)
    std::vector<double> a, f;
    for (std::size_t k = 0; k < 3; ++k)
      a.push_back(jobs[k].result.tests[0].E_T_mJ);
    for (std::size_t k = 3; k < 5; ++k)
      f.push_back(jobs[k].result.tests[0].E_T_mJ);
    const double noise = std::max(sd(a), sd(f));
    INFO("E_T at mu_pp 0.6: " << mean(a) << " mJ (SD " << sd(a) << "), at mu_pp 0.2: " << mean(f)
                              << " mJ (SD " << sd(f) << ")");
    CHECK(mean(a) - mean(f) > 3.0 * noise);
  }
}
