// Mixer observables and geometry against hand-computed and analytic values (docs/mixer.md): the
// RSDs of Eqs. 19 and 21, the lattice RSD of segregated and random fills against the
// finite-sample bound, the central region, colour mixing and chroma (Eq. 20), the Gaussian
// coarse-graining (Eqs. 23-24) of rigid motions and of a gas, the axial profile, the fill level,
// the procedural paddles and the cross-material rule.
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "demcal/engine/scenario.hpp"
#include "demcal/experiments/mixer.hpp"
#include "demcal/util/error.hpp"

using namespace demcal;
using namespace demcal::experiments;
using engine::Vec3;

namespace {

/// Particles on a cubic lattice of spacing a, n per side, centred on the origin, mass m.
std::vector<MixParticle> lattice_cube(int n, double a, double m) {
  std::vector<MixParticle> out;
  const double c = 0.5 * (n - 1);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        out.push_back({{(i - c) * a, (j - c) * a, (k - c) * a}, {}, m, m / 1000.0, 0});
  return out;
}

/// A bed on the plan-view lattice: in every cell a column of `count(ix, iy)` particles at 1 mm
/// height steps from z = -0.1, labelled by `label(ix, iy, k)` (0: A).
template <class Count, class Label>
std::vector<MixParticle> columns(const PlanLattice& lat, Count count, Label label) {
  std::vector<MixParticle> out;
  for (int iy = 0; iy < lat.ny; ++iy)
    for (int ix = 0; ix < lat.nx; ++ix)
      for (int k = 0; k < count(ix, iy); ++k)
        out.push_back({{lat.centre_x(ix), lat.centre_y(iy), -0.1 + 0.001 * k},
                       {},
                       1e-3,
                       1e-6,
                       label(ix, iy, k)});
  return out;
}

} // namespace

TEST_CASE("Eq. 19 uses the sample SD and Eq. 21 the population SD", "[unit][mixer]") {
  // x = 0.2, 0.4, 0.6, 0.8: mean 0.5, sum of squares 0.2.
  const std::vector<double> x = {0.2, 0.4, 0.6, 0.8};
  CHECK(rsd_sample(x) == Approx(std::sqrt(0.2 / 3.0) / 0.5).epsilon(1e-14));
  CHECK(rsd_sample(x) == Approx(0.5163977794943222).epsilon(1e-14));
  CHECK(rsd_population(x) == Approx(std::sqrt(0.2 / 4.0) / 0.5).epsilon(1e-14));
  CHECK(rsd_population(x) == Approx(0.4472135954999579).epsilon(1e-14));
  // Chroma values 10, 12, 14 (mean 12, squares 8): population RSD sqrt(8/3)/12.
  CHECK(rsd_population({10.0, 12.0, 14.0}) == Approx(std::sqrt(8.0 / 3.0) / 12.0));
  CHECK(std::isnan(rsd_sample({0.5})));
  CHECK(std::isnan(rsd_population({})));
  CHECK(rsd_sample({0.3, 0.3, 0.3}) == 0.0);
}

TEST_CASE("A fully segregated fill has a lattice RSD of sqrt(m/(m - 1)) near 1", "[unit][mixer]") {
  PlanLattice lat;
  // Alternating columns of 3 and 5 particles: the average is 4, so only the 5-particle cells are
  // samples; A fills x < 0 (cells 0-13), B x > 0.
  const auto bed = columns(
      lat, [](int ix, int iy) { return (ix + iy) % 2 == 0 ? 5 : 3; },
      [&](int ix, int, int) { return ix < lat.nx / 2 ? 0 : 1; });
  SurfaceRule rule;
  rule.depth = 1.0; // whole columns
  const auto cells = surface_cells(bed, lat, rule);
  const LatticeRsd r = lattice_rsd(cells);
  REQUIRE(r.occupied == 784);
  CHECK(r.mean_count == Approx(4.0));
  REQUIRE(r.samples == 392);
  CHECK(r.mean_concentration == Approx(0.5));
  const double m = 392.0;
  CHECK(r.rsd == Approx(std::sqrt(m / (m - 1.0))).epsilon(1e-12));
  CHECK(r.rsd == Approx(1.0).epsilon(0.002));
}

TEST_CASE("A randomly labelled fill has a lattice RSD within the binomial finite-sample bound",
          "[unit][mixer]") {
  PlanLattice lat;
  engine::Random rng(7);
  const int n = 40; // particles in the sampled cells
  const auto bed = columns(
      lat, [&](int ix, int iy) { return (ix + iy) % 2 == 0 ? n : 30; },
      [&](int, int, int) { return rng.uniform() < 0.5 ? 0 : 1; });
  SurfaceRule rule;
  rule.depth = 1.0;
  const LatticeRsd r = lattice_rsd(surface_cells(bed, lat, rule));
  REQUIRE(r.samples == 392);
  // Binomial cells: sd(x) = sqrt(p (1 - p) / n), RSD = sqrt((1 - p) / (p n)) = 0.158 at p = 1/2;
  // the sample SD of m cells scatters by a relative 1 / sqrt(2 (m - 1)) (3.6 %): 4 of those.
  const double expected = std::sqrt(0.5 / (0.5 * n));
  const double tol = 4.0 / std::sqrt(2.0 * (static_cast<double>(r.samples) - 1.0));
  CHECK(r.rsd < expected * (1.0 + tol));
  CHECK(r.rsd > expected * (1.0 - tol));
  CHECK(r.rsd < 0.2);
}

TEST_CASE("Surface sampling takes the layer below the highest particle and ignores the shaft",
          "[unit][mixer]") {
  PlanLattice lat;
  lat.nx = lat.ny = 1;
  lat.x_min = lat.y_min = -0.05;
  lat.x_max = lat.y_max = 0.05;
  std::vector<MixParticle> p;
  // Column A below B: z = -0.06 ... -0.03 (A), -0.025 ... -0.005 (B); 5 mm apart.
  for (int k = 0; k < 12; ++k)
    p.push_back({{0.0, 0.01, -0.06 + 0.005 * k}, {}, 1.0, 1.0, k < 7 ? 0 : 1});
  // A particle resting on the shaft (radius 15 mm, centre above the axis).
  p.push_back({{0.0, 0.0, 0.02}, {}, 1.0, 1.0, 0});
  SurfaceRule rule;
  rule.depth = 0.022; // between the 4th and 5th particle below the top (no tie at 20 mm)
  rule.shaft_radius = 0.015;
  rule.shaft_margin = 0.01;
  CHECK(on_shaft(rule, {0.0, 0.0, 0.02}));
  CHECK_FALSE(on_shaft(rule, {0.0, 0.0, -0.02}));
  const auto cells = surface_cells(p, lat, rule);
  // Top -0.005; the layer down to -0.027 holds five B particles.
  CHECK(cells[0].count == 5);
  CHECK(cells[0].count_a == 0);
  rule.depth = 0.110;
  const auto all = surface_cells(p, lat, rule);
  CHECK(all[0].count == 12);
  CHECK(all[0].count_a == 7);
}

TEST_CASE("The central region is exactly the cells of sampling points 3 to 6", "[unit][mixer]") {
  PlanLattice lat; // 28 x 28 over 350 mm x 220 mm
  const std::vector<double> pts = default_sampling_points(0.350);
  REQUIRE(pts.size() == 8);
  CHECK(pts[0] == Approx(-0.175 + 0.021875));
  CHECK(pts[7] == Approx(0.175 - 0.021875));
  const std::vector<int> owner = cell_sampling_points(lat, pts);
  const std::vector<char> central = region_cells(lat, pts, {3, 4, 5, 6});
  long n = 0;
  for (int iy = 0; iy < lat.ny; ++iy)
    for (int ix = 0; ix < lat.nx; ++ix) {
      const auto c = static_cast<std::size_t>(iy * lat.nx + ix);
      // Points 3-6 cover the middle half, -87.5 mm to 87.5 mm: cell columns 7 to 20.
      const bool in_band = ix >= 7 && ix <= 20;
      CHECK(static_cast<bool>(central[c]) == in_band);
      CHECK((owner[c] >= 3 && owner[c] <= 6) == in_band);
      // Each cell belongs to the point nearest its centre along the axis.
      for (double x : pts)
        CHECK(std::abs(lat.centre_x(ix) - pts[static_cast<std::size_t>(owner[c] - 1)]) <=
              std::abs(lat.centre_x(ix) - x) + 1e-12);
      n += central[c];
    }
  CHECK(n == 14 * 28);
  // The central RSD uses only those cells: A in the central columns 7-13, B elsewhere.
  const auto bed = columns(
      lat, [](int ix, int iy) { return (ix + iy) % 2 == 0 ? 5 : 3; },
      [](int ix, int, int) { return ix >= 7 && ix <= 13 ? 0 : 1; });
  SurfaceRule rule;
  rule.depth = 1.0;
  const LatticeRsd c = lattice_rsd(surface_cells(bed, lat, rule), central);
  CHECK(c.samples == 14 * 14);
  CHECK(c.mean_concentration == Approx(0.5));
  const LatticeRsd w = lattice_rsd(surface_cells(bed, lat, rule));
  CHECK(w.mean_concentration == Approx(0.25));
}

TEST_CASE("Colour mixing gives the pure colours at the ends and chroma by Eq. 20",
          "[unit][mixer]") {
  const Lab pink{72.0, 28.0, 4.0}, blue{52.0, -4.0, -32.0};
  CHECK(chroma({50.0, 3.0, 4.0}) == Approx(5.0));
  ColourModel m{pink, blue, ColourMixing::linear_lab, 1.0};
  const Lab half = mixed_colour(m, 0.5);
  CHECK(half.L == Approx(62.0));
  CHECK(half.a == Approx(12.0));
  CHECK(half.b == Approx(-14.0));
  // Linear a*, b* of pink and blue pass towards the neutral axis (NOTES.md section 5): chroma
  // is not monotonic in the concentration (minimum 18.3 at c = 0.552 against 28.3 and 32.2).
  double cmin = 1e9;
  for (int k = 0; k <= 1000; ++k)
    cmin = std::min(cmin, chroma(mixed_colour(m, k / 1000.0)));
  CHECK(cmin == Approx(std::hypot(32.0 * 0.5517241 - 4.0, 36.0 * 0.5517241 - 32.0)).epsilon(1e-4));
  CHECK(cmin < std::min(chroma(pink), chroma(blue)) - 5.0);
  m.mixing = ColourMixing::power;
  m.exponent = 2.0;
  CHECK(mixed_colour(m, 0.5).a == Approx(0.25 * 28.0 + 0.75 * -4.0));
  m.mixing = ColourMixing::linear_xyz;
  for (double c : {0.0, 1.0}) {
    const Lab e = mixed_colour(m, c);
    const Lab want = c == 1.0 ? pink : blue;
    CHECK(e.L == Approx(want.L).margin(1e-9));
    CHECK(e.a == Approx(want.a).margin(1e-9));
    CHECK(e.b == Approx(want.b).margin(1e-9));
  }
  // D65 white: L* = 100, a* = b* = 0 at (95.047, 100, 108.883); round trip of a dark colour
  // (the linear segment of f below (6/29)^3).
  const Lab white = xyz_to_lab({95.047, 100.0, 108.883});
  CHECK(white.L == Approx(100.0));
  CHECK(white.a == Approx(0.0).margin(1e-12));
  for (const Lab& c : {pink, blue, Lab{5.0, 2.0, -3.0}}) {
    const Lab back = xyz_to_lab(lab_to_xyz(c));
    CHECK(back.L == Approx(c.L).margin(1e-10));
    CHECK(back.a == Approx(c.a).margin(1e-10));
    CHECK(back.b == Approx(c.b).margin(1e-10));
  }
  // Mixing light (XYZ) is not mixing L*a*b*: the half-and-half lightness differs.
  CHECK(std::abs(mixed_colour(m, 0.5).L - 62.0) > 0.5);
  CHECK_THROWS_AS(parse_colour_mixing("cmyk"), InputError);
}

TEST_CASE("A scoop samples the layer under its footprint and maps it to colour", "[unit][mixer]") {
  std::vector<MixParticle> p;
  // Under the footprint (radius 20 mm at x = 0): 3 A and 1 B in the top 20 mm, deeper B.
  p.push_back({{0.0, 0.0, -0.040}, {}, 1, 1, 0});
  p.push_back({{0.005, 0.0, -0.045}, {}, 1, 1, 0});
  p.push_back({{-0.005, 0.005, -0.050}, {}, 1, 1, 0});
  p.push_back({{0.0, -0.01, -0.055}, {}, 1, 1, 1});
  p.push_back({{0.0, 0.0, -0.070}, {}, 1, 1, 1});
  p.push_back({{0.05, 0.0, -0.02}, {}, 1, 1, 1}); // outside the footprint
  const ColourModel m{{70.0, 30.0, 0.0}, {90.0, 0.0, 0.0}, ColourMixing::linear_lab, 1.0};
  const ScoopSample s = take_scoop(p, 0.0, 0.0, Scoop{0.040, 0.020}, SurfaceRule{}, m);
  CHECK(s.count == 4);
  CHECK(s.count_a == 3);
  CHECK(s.concentration == Approx(0.75));
  CHECK(s.colour.a == Approx(22.5));
  CHECK(s.chroma == Approx(22.5));
  const ScoopSample empty = take_scoop(p, 0.15, 0.0, Scoop{0.040, 0.020}, SurfaceRule{}, m);
  CHECK(empty.count == 0);
  CHECK(std::isnan(empty.chroma));
  CHECK(chroma_rsd({s, empty}) == 0.0); // one valid sample: sigma = 0

  // The depth profile: the top is at z = -40 mm, the others 5, 10, 15 and 30 mm below it. At
  // 0.5 mm steps the first profile depth holding each is 0.5, 5, 10, 15 and 30 mm, so the
  // profile is 1 A to 4.5 mm, 2 A to 9.5, 3 A to 14.5, 3 A + 1 B to 29.5 and all five from 30.
  REQUIRE(s.profile_count.size() == static_cast<std::size_t>(kScoopProfileBins));
  REQUIRE(s.profile_count_a.size() == s.profile_count.size());
  auto at_mm = [&](double mm) { return static_cast<std::size_t>(mm / kScoopProfileBinMm) - 1; };
  CHECK(s.profile_count[at_mm(0.5)] == 1);
  CHECK(s.profile_count[at_mm(4.5)] == 1);
  CHECK(s.profile_count[at_mm(5.0)] == 2);
  CHECK(s.profile_count[at_mm(14.5)] == 3);
  CHECK(s.profile_count[at_mm(15.0)] == 4);
  CHECK(s.profile_count_a[at_mm(15.0)] == 3);
  CHECK(s.profile_count[at_mm(29.5)] == 4);
  CHECK(s.profile_count[at_mm(30.0)] == 5);
  CHECK(s.profile_count_a.back() == 3);
  CHECK(kScoopProfileBinMm * kScoopProfileBins == 80.0);
  // Every profile depth holds what a scoop of that depth takes, by the same test.
  for (int b = 1; b <= kScoopProfileBins; ++b) {
    const ScoopSample at =
        take_scoop(p, 0.0, 0.0, Scoop{0.040, scoop_profile_depth(b)}, SurfaceRule{}, m);
    CHECK(at.count == s.profile_count[b - 1]);
    CHECK(at.count_a == s.profile_count_a[b - 1]);
  }
}

TEST_CASE("The coarse-graining kernel integrates to one", "[unit][mixer]") {
  const GaussianKernel k(0.004, 3.0);
  // Sum over a fine lattice approximates the integral (spacing w/4).
  const double a = 0.001;
  double sum3 = 0.0, sum1 = 0.0;
  for (int i = -14; i <= 14; ++i) {
    sum1 += k.weight1(i * a) * a;
    for (int j = -14; j <= 14; ++j)
      for (int l = -14; l <= 14; ++l)
        sum3 += k.weight((i * i + j * j + l * l) * a * a) * a * a * a;
  }
  CHECK(sum1 == Approx(1.0).epsilon(2e-3));
  CHECK(sum3 == Approx(1.0).epsilon(2e-2)); // the truncation shell is resolved coarsely
  CHECK(k.weight(0.0121 * 0.0121) == 0.0);  // beyond 3 w
  CHECK_THROWS_AS(GaussianKernel(0.0), InputError);
}

TEST_CASE("Kinetic pressure of a rigid translation is zero and of a rigid rotation is the kernel "
          "spread",
          "[unit][mixer]") {
  const double w = 0.004, a = 0.5 * w, m = 2e-4;
  const double rho = m / (a * a * a);
  std::vector<MixParticle> p = lattice_cube(41, a, m);
  for (MixParticle& q : p)
    q.v = {0.3, -0.2, 0.1};
  const GaussianKernel k(w, 5.0); // practically untruncated: second moment w^2 per axis
  {
    const CoarseGrainer cg(p, k, MeanField::local_mean);
    const CgValue v = cg.at({0.0, 0.0, 0.0});
    CHECK(v.density == Approx(rho).epsilon(1e-6));
    CHECK(v.velocity.x == Approx(0.3));
    CHECK(v.kinetic_pressure <= 1e-12 * rho * 0.14);
  }
  const double omega = 5.0;
  for (MixParticle& q : p)
    q.v = cross(Vec3{0.0, 0.0, omega}, q.x);
  const Vec3 at{0.002, -0.004, 0.002}; // a lattice point off the axis
  {
    // sigma_k = rho omega^2 w^2 diag(1, 1, 0) for the untruncated Gaussian: P_k = (2/3) rho
    // omega^2 w^2.
    const CoarseGrainer cg(p, k, MeanField::local_mean);
    const CgValue v = cg.at(at);
    CHECK(v.velocity.x == Approx(-omega * at.y).epsilon(1e-9));
    CHECK(v.kinetic_pressure == Approx(2.0 / 3.0 * rho * omega * omega * w * w).epsilon(5e-4));
  }
  {
    const CoarseGrainer cg(p, k, MeanField::local_linear);
    const CgValue v = cg.at(at);
    CHECK(v.kinetic_pressure <= 1e-9 * rho * omega * omega * w * w);
  }
}

TEST_CASE("Kinetic pressure of a gas of known velocity variance is rho s^2", "[unit][mixer]") {
  const double w = 0.003, a = w / 3.0, m = 1e-4, s = 0.05;
  const double rho = m / (a * a * a);
  std::vector<MixParticle> p = lattice_cube(40, a, m);
  engine::Random rng(11);
  auto gauss = [&] {
    // Box-Muller.
    const double u1 = 1.0 - rng.uniform(), u2 = rng.uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  };
  for (MixParticle& q : p)
    q.v = {s * gauss(), s * gauss(), s * gauss()};
  const GaussianKernel k(w, 3.0);
  const CoarseGrainer cg(p, k);
  // Eight independent points 2.7 widths apart; the local mean removes 1/N_eff of the variance,
  // N_eff = (sum W)^2 / sum W^2 (about 1200 here).
  double sw = 0.0, sw2 = 0.0;
  for (const MixParticle& q : p) {
    const double W = k.weight(norm2(q.x - Vec3{a * 0.5, a * 0.5, a * 0.5}));
    sw += W;
    sw2 += W * W;
  }
  const double expected = rho * s * s * (1.0 - sw2 / (sw * sw));
  double mean = 0.0;
  int n = 0;
  for (int i = -1; i <= 1; i += 2)
    for (int j = -1; j <= 1; j += 2)
      for (int l = -1; l <= 1; l += 2) {
        mean += cg.at({(i * 4 + 0.5) * a, (j * 4 + 0.5) * a, (l * 4 + 0.5) * a}).kinetic_pressure;
        ++n;
      }
  mean /= n;
  // Per point P_k scatters by sqrt(2 / (3 N_eff)) = 2.4 %; the mean of 8 by 0.8 %: 4 of those.
  CHECK(mean == Approx(expected).epsilon(0.035));
  // A colder gas is measured colder (the test can fail).
  CHECK(mean > 0.8 * rho * s * s);
}

TEST_CASE("The axial profile averages the planes normal to the shaft", "[unit][mixer]") {
  std::vector<MixParticle> p;
  for (int i = 0; i < 70; ++i)
    for (int j = 0; j < 5; ++j)
      p.push_back(
          {{-0.175 + 0.0025 + 0.005 * i, 0.01 * j - 0.02, -0.05}, {}, 1, 1, i < 35 ? 0 : 1});
  const GaussianKernel k(0.007);
  std::vector<double> xs;
  for (int i = 0; i < 35; ++i)
    xs.push_back(-0.17 + 0.01 * i);
  const AxialProfile prof = axial_profile(p, k, xs);
  CHECK(prof.concentration[2] == Approx(1.0));
  CHECK(prof.concentration[32] == Approx(0.0).margin(1e-12));
  CHECK(prof.concentration[17] == Approx(0.5).margin(0.01)); // x = 0: the interface
  // 5 particles per 5 mm: 1000 per metre away from the ends.
  CHECK(prof.line_density[10] == Approx(1000.0).epsilon(0.01));
}

TEST_CASE("The fill level of a flat bed is its circular segment", "[unit][mixer]") {
  const double R = 0.110, L = 0.350, zs = -0.040;
  std::vector<MixParticle> p;
  for (double x = -0.174; x < 0.175; x += 0.002)
    for (double y = -0.109; y < 0.110; y += 0.002)
      for (double z = -0.109; z <= zs; z += 0.002)
        if (y * y + z * z < R * R) p.push_back({{x, y, z}, {}, 1, 1, 0});
  PlanLattice lat;
  lat.nx = 18;
  lat.ny = 11;
  SurfaceRule rule;
  const double zt = -0.041; // highest lattice z at or below zs
  const double h = R + zt;
  const double segment = R * R * std::acos((R - h) / R) - (R - h) * std::sqrt(2 * R * h - h * h);
  const double expected = 100.0 * segment / (std::numbers::pi * R * R);
  CHECK(fill_level_percent(p, lat, R, L, 0.0, rule) == Approx(expected).epsilon(1e-9));
  // A 1 mm higher surface fills 2 sqrt(R^2 - z^2) L more per unit height.
  const double more = fill_level_percent(p, lat, R, L, 0.001, rule) - expected;
  CHECK(more ==
        Approx(100.0 * 2.0 * std::sqrt(R * R - zt * zt) * 0.001 / (std::numbers::pi * R * R))
            .epsilon(0.01));
}

TEST_CASE("The procedural paddles sweep R minus the clearance and overlapping paddles are refused",
          "[unit][mixer]") {
  MixerGeometry g;
  REQUIRE_NOTHROW(validate(g));
  const auto pads = paddle_layout(g);
  REQUIRE(pads.size() == 6);
  CHECK(pads[0].x == Approx(-0.175 + 0.350 / 12.0));
  CHECK(pads[0].angle > 0.0); // the -x end paddle pushes towards the centre (+x)
  CHECK(pads[5].angle < 0.0);
  const engine::TriangleMesh shaft = make_mixer_shaft(g);
  CHECK(engine::is_closed(shaft));
  CHECK(engine::signed_volume(shaft) ==
        Approx(std::numbers::pi * 0.015 * 0.015 * 0.35).epsilon(0.01));
  for (int k = 0; k < 6; ++k) {
    const engine::TriangleMesh m = make_mixer_paddle(g, k);
    CHECK(engine::is_closed(m));
    CHECK(engine::signed_volume(m) > 0.0);
    CHECK(swept_radius_x(m) == Approx(g.vessel_radius - g.wall_clearance).epsilon(1e-12));
    double lo = 1e9, hi = -1e9;
    for (const Vec3& v : m.vertices) {
      lo = std::min(lo, v.x);
      hi = std::max(hi, v.x);
    }
    CHECK(hi - lo == Approx(2.0 * paddle_half_extent(g, pads[k].angle)).epsilon(1e-9));
  }
  MixerGeometry wide = g;
  wide.paddle_width = 0.1;
  try {
    validate(wide);
    FAIL("overlapping paddles accepted");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("overlap") != std::string::npos);
  }
  MixerGeometry tall = g;
  tall.paddle_height = 0.1;
  CHECK_THROWS_AS(validate(tall), InputError);
  MixerGeometry out = g;
  out.paddle_positions = {-0.2, -0.1, -0.03, 0.03, 0.1, 0.15};
  CHECK_THROWS_AS(validate(out), InputError);
}

TEST_CASE("The cross-material rule averages the two parameter sets by default", "[unit][mixer]") {
  Ft4Parameters a, b;
  a.e = 0.4;
  b.e = 0.6;
  a.mu_pp = 0.2;
  b.mu_pp = 0.8;
  a.f0 = -1e-4;
  b.f0 = -4e-4;
  a.surface_energy = 1.0;
  b.surface_energy = 4.0;
  const Ft4Parameters avg = cross_parameters(a, b, CrossRule::average);
  CHECK(avg.e == Approx(0.5));
  CHECK(avg.mu_pp == Approx(0.5));
  CHECK(avg.f0 == Approx(-2.5e-4));
  CHECK(avg.surface_energy == Approx(2.5));
  const Ft4Parameters geo = cross_parameters(a, b, CrossRule::geometric);
  CHECK(geo.mu_pp == Approx(0.4));
  CHECK(geo.f0 == Approx(-2e-4));
  CHECK(geo.surface_energy == Approx(2.0));
  CHECK(cross_parameters(a, b, CrossRule::second).mu_pp == 0.8);
  CHECK(parse_cross_rule("average") == CrossRule::average);
  CHECK_THROWS_AS(parse_cross_rule("harmonic"), InputError);
}

TEST_CASE("Parameter sets are rescaled from their FT4 preset to the mixer preset",
          "[unit][mixer]") {
  Ft4Parameters p;
  p.preset = "quick";
  p.f0 = -2e-4;
  p.surface_energy = 3.0;
  std::string warning;
  const MixerPreset& to = mixer_preset("micro");
  const Ft4Parameters q = rescaled_to_mixer(p, to, &warning);
  const double s = to.particle_radius / ft4_preset("quick").particle_radius;
  CHECK(q.f0 == Approx(-2e-4 * s * s));
  CHECK(q.surface_energy == Approx(3.0 * s));
  CHECK(q.mu_pp == p.mu_pp);
  CHECK(warning.find("rescaled") != std::string::npos);
  CHECK_THROWS_AS(mixer_preset("huge"), InputError);
}
