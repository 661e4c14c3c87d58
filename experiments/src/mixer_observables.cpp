#include "demcal/experiments/mixer_observables.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "demcal/util/error.hpp"

namespace demcal::experiments {

using engine::Vec3;

namespace {

/// SD / mean with the variance divided by n - ddof (ddof 1: Eq. 19, 0: Eq. 21); NaN below
/// ddof + 1 samples or at zero mean.
double relative_sd(const std::vector<double>& x, std::size_t ddof) {
  if (x.size() < ddof + 1) return kNaN;
  double mean = 0.0;
  for (double v : x)
    mean += v;
  mean /= static_cast<double>(x.size());
  if (mean == 0.0) return kNaN;
  double ss = 0.0;
  for (double v : x)
    ss += (mean - v) * (mean - v);
  return std::sqrt(ss / static_cast<double>(x.size() - ddof)) / mean;
}

} // namespace

double rsd_sample(const std::vector<double>& x) {
  return relative_sd(x, 1);
}

double rsd_population(const std::vector<double>& x) {
  return relative_sd(x, 0);
}

int PlanLattice::cell(double x, double y) const {
  if (!(x >= x_min && x <= x_max && y >= y_min && y <= y_max)) return -1;
  const int ix = std::min(nx - 1, static_cast<int>((x - x_min) / (x_max - x_min) * nx));
  const int iy = std::min(ny - 1, static_cast<int>((y - y_min) / (y_max - y_min) * ny));
  return iy * nx + ix;
}

bool on_shaft(const SurfaceRule& rule, const Vec3& x) {
  const double reach = rule.shaft_radius + rule.shaft_margin;
  return x.z > 0.0 && x.y * x.y + x.z * x.z <= reach * reach;
}

std::vector<CellSample> surface_cells(const std::vector<MixParticle>& particles,
                                      const PlanLattice& lattice, const SurfaceRule& rule) {
  const auto nc = static_cast<std::size_t>(lattice.cells());
  std::vector<double> top(nc, -1e300);
  std::vector<int> cell(particles.size(), -1);
  for (std::size_t i = 0; i < particles.size(); ++i) {
    const Vec3& x = particles[i].x;
    if (on_shaft(rule, x)) continue;
    cell[i] = lattice.cell(x.x, x.y);
    if (cell[i] >= 0)
      top[static_cast<std::size_t>(cell[i])] =
          std::max(top[static_cast<std::size_t>(cell[i])], x.z);
  }
  std::vector<CellSample> out(nc);
  for (std::size_t i = 0; i < particles.size(); ++i) {
    if (cell[i] < 0) continue;
    const auto c = static_cast<std::size_t>(cell[i]);
    if (particles[i].x.z < top[c] - rule.depth) continue;
    ++out[c].count;
    if (particles[i].powder == 0) ++out[c].count_a;
  }
  return out;
}

LatticeRsd lattice_rsd(const std::vector<CellSample>& cells, const std::vector<char>& include) {
  DEMCAL_ASSERT(include.empty() || include.size() == cells.size(),
                "region mask must have one entry per cell");
  LatticeRsd r;
  long total = 0;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    if (!include.empty() && !include[c]) continue;
    if (cells[c].count == 0) continue;
    ++r.occupied;
    total += cells[c].count;
  }
  if (r.occupied == 0) return r;
  r.mean_count = static_cast<double>(total) / static_cast<double>(r.occupied);
  std::vector<double> x;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    if (!include.empty() && !include[c]) continue;
    if (static_cast<double>(cells[c].count) > r.mean_count)
      x.push_back(static_cast<double>(cells[c].count_a) / static_cast<double>(cells[c].count));
  }
  r.samples = static_cast<long>(x.size());
  if (!x.empty()) {
    double m = 0.0;
    for (double v : x)
      m += v;
    r.mean_concentration = m / static_cast<double>(x.size());
  }
  r.rsd = rsd_sample(x);
  return r;
}

std::vector<int> cell_sampling_points(const PlanLattice& lattice,
                                      const std::vector<double>& points_x) {
  DEMCAL_ASSERT(!points_x.empty(), "no sampling points");
  std::vector<int> out(static_cast<std::size_t>(lattice.cells()));
  for (int ix = 0; ix < lattice.nx; ++ix) {
    const double xc = lattice.centre_x(ix);
    int best = 0;
    for (std::size_t k = 1; k < points_x.size(); ++k)
      if (std::abs(points_x[k] - xc) < std::abs(points_x[static_cast<std::size_t>(best)] - xc))
        best = static_cast<int>(k);
    for (int iy = 0; iy < lattice.ny; ++iy)
      out[static_cast<std::size_t>(iy * lattice.nx + ix)] = best + 1;
  }
  return out;
}

std::vector<char> region_cells(const PlanLattice& lattice, const std::vector<double>& points_x,
                               const std::vector<int>& points) {
  const std::vector<int> owner = cell_sampling_points(lattice, points_x);
  std::vector<char> out(owner.size(), 0);
  for (std::size_t c = 0; c < owner.size(); ++c)
    out[c] = std::find(points.begin(), points.end(), owner[c]) != points.end() ? 1 : 0;
  return out;
}

std::vector<double> default_sampling_points(double vessel_length, int count) {
  std::vector<double> out;
  for (int k = 1; k <= count; ++k)
    out.push_back(-0.5 * vessel_length + (k - 0.5) * vessel_length / count);
  return out;
}

double chroma(const Lab& c) {
  return std::sqrt(c.a * c.a + c.b * c.b);
}

ColourMixing parse_colour_mixing(const std::string& name) {
  if (name == "linear_lab") return ColourMixing::linear_lab;
  if (name == "linear_xyz") return ColourMixing::linear_xyz;
  if (name == "power") return ColourMixing::power;
  throw InputError("colour mixing \"" + name +
                   "\" is unknown (allowed: linear_lab, linear_xyz, "
                   "power)");
}

const char* to_string(ColourMixing m) {
  switch (m) {
  case ColourMixing::linear_lab:
    return "linear_lab";
  case ColourMixing::linear_xyz:
    return "linear_xyz";
  case ColourMixing::power:
    return "power";
  }
  return "?";
}

namespace {
// CIE 15:2004: D65 white point and the piecewise cube root of L*a*b*.
constexpr double kXn = 95.047, kYn = 100.0, kZn = 108.883;
constexpr double kDelta = 6.0 / 29.0;
double lab_f(double t) {
  return t > kDelta * kDelta * kDelta ? std::cbrt(t) : t / (3.0 * kDelta * kDelta) + 4.0 / 29.0;
}
double lab_f_inv(double f) {
  return f > kDelta ? f * f * f : 3.0 * kDelta * kDelta * (f - 4.0 / 29.0);
}
} // namespace

Xyz lab_to_xyz(const Lab& c) {
  const double fy = (c.L + 16.0) / 116.0;
  const double fx = fy + c.a / 500.0;
  const double fz = fy - c.b / 200.0;
  return {kXn * lab_f_inv(fx), kYn * lab_f_inv(fy), kZn * lab_f_inv(fz)};
}

Lab xyz_to_lab(const Xyz& c) {
  const double fx = lab_f(c.X / kXn), fy = lab_f(c.Y / kYn), fz = lab_f(c.Z / kZn);
  return {116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)};
}

Lab mixed_colour(const ColourModel& m, double c) {
  if (!std::isfinite(c)) return {kNaN, kNaN, kNaN};
  c = std::clamp(c, 0.0, 1.0);
  auto lerp = [](const Lab& p, const Lab& q, double w) {
    return Lab{w * p.L + (1.0 - w) * q.L, w * p.a + (1.0 - w) * q.a, w * p.b + (1.0 - w) * q.b};
  };
  switch (m.mixing) {
  case ColourMixing::linear_lab:
    return lerp(m.first, m.second, c);
  case ColourMixing::power:
    return lerp(m.first, m.second, std::pow(c, m.exponent));
  case ColourMixing::linear_xyz: {
    const Xyz p = lab_to_xyz(m.first), q = lab_to_xyz(m.second);
    return xyz_to_lab(
        {c * p.X + (1.0 - c) * q.X, c * p.Y + (1.0 - c) * q.Y, c * p.Z + (1.0 - c) * q.Z});
  }
  }
  return {kNaN, kNaN, kNaN};
}

ScoopSample take_scoop(const std::vector<MixParticle>& particles, double x, double y,
                       const Scoop& scoop, const SurfaceRule& rule, const ColourModel& colours) {
  ScoopSample s;
  s.x = x;
  s.y = y;
  const double r2 = 0.25 * scoop.diameter * scoop.diameter;
  double top = -1e300;
  auto inside = [&](const MixParticle& p) {
    const double dx = p.x.x - x, dy = p.x.y - y;
    return dx * dx + dy * dy <= r2 && !on_shaft(rule, p.x);
  };
  for (const MixParticle& p : particles)
    if (inside(p)) top = std::max(top, p.x.z);
  // Per particle, the first profile depth that holds it (0 .. bins - 1; bins: none).
  std::vector<long> first(kScoopProfileBins + 1, 0), first_a(kScoopProfileBins + 1, 0);
  auto held = [&](const MixParticle& p, int m) { return !(p.x.z < top - scoop_profile_depth(m)); };
  for (const MixParticle& p : particles) {
    if (!inside(p)) continue;
    if (!(p.x.z < top - scoop.depth)) {
      ++s.count;
      if (p.powder == 0) ++s.count_a;
    }
    const double below = (top - p.x.z) / (kScoopProfileBinMm * 1e-3);
    int m = std::clamp(static_cast<int>(std::ceil(below)), 1, kScoopProfileBins + 1);
    while (m > 1 && held(p, m - 1))
      --m;
    while (m <= kScoopProfileBins && !held(p, m))
      ++m;
    ++first[m - 1];
    if (p.powder == 0) ++first_a[m - 1];
  }
  s.profile_count.resize(kScoopProfileBins);
  s.profile_count_a.resize(kScoopProfileBins);
  long n = 0, n_a = 0;
  for (int m = 0; m < kScoopProfileBins; ++m) {
    n += first[m];
    n_a += first_a[m];
    s.profile_count[m] = n;
    s.profile_count_a[m] = n_a;
  }
  measure_scoop(s, colours);
  return s;
}

double scoop_profile_depth(int m) {
  return (kScoopProfileBinMm * m) * 1e-3;
}

void measure_scoop(ScoopSample& s, const ColourModel& colours) {
  if (s.count == 0) {
    s.concentration = s.chroma = kNaN;
    s.colour = {kNaN, kNaN, kNaN};
    return;
  }
  s.concentration = static_cast<double>(s.count_a) / static_cast<double>(s.count);
  s.colour = mixed_colour(colours, s.concentration);
  s.chroma = chroma(s.colour);
}

double chroma_rsd(const std::vector<ScoopSample>& samples) {
  std::vector<double> c;
  for (const ScoopSample& s : samples)
    if (s.count > 0) c.push_back(s.chroma);
  return rsd_population(c);
}

GaussianKernel::GaussianKernel(double width, double cutoff_widths)
    : w_(width), rc_(cutoff_widths * width) {
  if (!(width > 0.0) || !std::isfinite(width))
    throw InputError("coarse-graining width must be > 0 m");
  if (!(cutoff_widths >= 1.0 && cutoff_widths <= 10.0))
    throw InputError("coarse-graining cutoff must be in [1, 10] widths");
  const double c = cutoff_widths;
  const double m3 = std::erf(c / std::numbers::sqrt2) -
                    std::sqrt(2.0 / std::numbers::pi) * c * std::exp(-0.5 * c * c);
  const double m1 = std::erf(c / std::numbers::sqrt2);
  n3_ = 1.0 / (std::pow(2.0 * std::numbers::pi, 1.5) * w_ * w_ * w_ * m3);
  n1_ = 1.0 / (std::sqrt(2.0 * std::numbers::pi) * w_ * m1);
}

double GaussianKernel::weight(double r2) const {
  return r2 < rc_ * rc_ ? n3_ * std::exp(-0.5 * r2 / (w_ * w_)) : 0.0;
}

double GaussianKernel::weight1(double dx) const {
  return std::abs(dx) < rc_ ? n1_ * std::exp(-0.5 * dx * dx / (w_ * w_)) : 0.0;
}

MeanField parse_mean_field(const std::string& name) {
  if (name == "local_mean") return MeanField::local_mean;
  if (name == "local_linear") return MeanField::local_linear;
  throw InputError("mean field \"" + name + "\" is unknown (allowed: local_mean, local_linear)");
}

const char* to_string(MeanField m) {
  return m == MeanField::local_mean ? "local_mean" : "local_linear";
}

CoarseGrainer::CoarseGrainer(std::vector<MixParticle> particles, GaussianKernel kernel,
                             MeanField mean)
    : p_(std::move(particles)), kernel_(kernel), mean_(mean) {
  // Cell list with cells of the cutoff radius: a point's particles lie in its 27 cells.
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const MixParticle& q : p_) {
    lo = {std::min(lo.x, q.x.x), std::min(lo.y, q.x.y), std::min(lo.z, q.x.z)};
    hi = {std::max(hi.x, q.x.x), std::max(hi.y, q.x.y), std::max(hi.z, q.x.z)};
  }
  if (p_.empty()) lo = hi = Vec3{};
  const double cell = kernel_.cutoff();
  inv_cell_ = 1.0 / cell;
  lo_ = lo;
  const double span[3] = {hi.x - lo.x, hi.y - lo.y, hi.z - lo.z};
  for (int a = 0; a < 3; ++a)
    n_[a] = std::clamp(static_cast<int>(span[a] * inv_cell_) + 1, 1, 4096);
  const std::size_t nc = static_cast<std::size_t>(n_[0]) * n_[1] * n_[2];
  std::vector<std::uint32_t> cell_of(p_.size());
  start_.assign(nc + 1, 0);
  for (std::size_t i = 0; i < p_.size(); ++i) {
    const Vec3 d = p_[i].x - lo_;
    const int ix = std::min(n_[0] - 1, static_cast<int>(d.x * inv_cell_));
    const int iy = std::min(n_[1] - 1, static_cast<int>(d.y * inv_cell_));
    const int iz = std::min(n_[2] - 1, static_cast<int>(d.z * inv_cell_));
    cell_of[i] =
        static_cast<std::uint32_t>((static_cast<std::size_t>(iz) * n_[1] + iy) * n_[0] + ix);
    ++start_[cell_of[i] + 1];
  }
  for (std::size_t c = 0; c < nc; ++c)
    start_[c + 1] += start_[c];
  order_.resize(p_.size());
  std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
  for (std::size_t i = 0; i < p_.size(); ++i)
    order_[fill[cell_of[i]]++] = static_cast<std::uint32_t>(i);
}

namespace {

/// Solves the 4x4 system A x = b by Gaussian elimination with partial pivoting; false when a
/// pivot falls below tol times the largest diagonal entry (the fit is not determined).
bool solve4(std::array<std::array<double, 4>, 4> a, std::array<double, 4>& b, double tol) {
  double scale = 0.0;
  for (int i = 0; i < 4; ++i)
    scale = std::max(scale, std::abs(a[i][i]));
  if (!(scale > 0.0)) return false;
  for (int c = 0; c < 4; ++c) {
    int piv = c;
    for (int r = c + 1; r < 4; ++r)
      if (std::abs(a[r][c]) > std::abs(a[piv][c])) piv = r;
    if (!(std::abs(a[piv][c]) > tol * scale)) return false;
    std::swap(a[c], a[piv]);
    std::swap(b[c], b[piv]);
    for (int r = c + 1; r < 4; ++r) {
      const double f = a[r][c] / a[c][c];
      for (int k = c; k < 4; ++k)
        a[r][k] -= f * a[c][k];
      b[r] -= f * b[c];
    }
  }
  for (int c = 3; c >= 0; --c) {
    for (int k = c + 1; k < 4; ++k)
      b[c] -= a[c][k] * b[k];
    b[c] /= a[c][c];
  }
  return true;
}

} // namespace

CgValue CoarseGrainer::at(const Vec3& r) const {
  CgValue out;
  if (p_.empty()) return out;
  const double rc = kernel_.cutoff(), w = kernel_.width();
  const Vec3 d0 = r - lo_;
  int lo[3], hi[3];
  const double dd[3] = {d0.x, d0.y, d0.z};
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(0, static_cast<int>(std::floor((dd[a] - rc) * inv_cell_)));
    hi[a] = std::min(n_[a] - 1, static_cast<int>(std::floor((dd[a] + rc) * inv_cell_)));
    if (lo[a] > hi[a]) return out;
  }
  // Moments of the kernel-weighted particles about r, offsets in units of w (conditioning).
  double s0 = 0.0, vol = 0.0, num = 0.0, num_a = 0.0, svv = 0.0;
  Vec3 pv{};
  std::array<double, 3> s1{};
  std::array<std::array<double, 3>, 3> s2{}, pvd{};
  for (int iz = lo[2]; iz <= hi[2]; ++iz)
    for (int iy = lo[1]; iy <= hi[1]; ++iy)
      for (int ix = lo[0]; ix <= hi[0]; ++ix) {
        const std::size_t c = (static_cast<std::size_t>(iz) * n_[1] + iy) * n_[0] + ix;
        for (std::uint32_t h = start_[c]; h < start_[c + 1]; ++h) {
          const MixParticle& q = p_[order_[h]];
          const Vec3 d = q.x - r;
          const double W = kernel_.weight(norm2(d));
          if (W == 0.0) continue;
          const double mw = q.mass * W;
          s0 += mw;
          vol += q.volume * W;
          num += W;
          if (q.powder == 0) num_a += W;
          pv = pv + q.v * mw;
          svv += mw * norm2(q.v);
          if (mean_ == MeanField::local_linear) {
            const double u[3] = {d.x / w, d.y / w, d.z / w};
            const double v[3] = {q.v.x, q.v.y, q.v.z};
            for (int i = 0; i < 3; ++i) {
              s1[i] += mw * u[i];
              for (int j = 0; j < 3; ++j) {
                s2[i][j] += mw * u[i] * u[j];
                pvd[i][j] += mw * v[i] * u[j];
              }
            }
          }
        }
      }
  if (!(s0 > 0.0)) return out;
  out.density = s0;
  out.solid_fraction = vol;
  out.number_density = num;
  out.concentration = num_a / num;
  out.velocity = pv * (1.0 / s0);
  // Zeroth order: sum m W |v - V|^2 = sum m W |v|^2 - |p|^2 / rho (expanding the square with
  // sum m W v = p); seed Eq. 24: P_k = tr(sigma_k) / 3.
  double fluct = svv - norm2(pv) / s0;
  if (mean_ == MeanField::local_linear) {
    // Least squares v ~ a + B u per component: normal equations with the 4x4 moment matrix; the
    // residual sum of squares is sum m W v_c^2 - beta_c . rhs_c.
    std::array<std::array<double, 4>, 4> A{};
    A[0][0] = s0;
    for (int i = 0; i < 3; ++i) {
      A[0][i + 1] = A[i + 1][0] = s1[static_cast<std::size_t>(i)];
      for (int j = 0; j < 3; ++j)
        A[i + 1][j + 1] = s2[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
    }
    const double pvc[3] = {pv.x, pv.y, pv.z};
    double explained = 0.0;
    bool ok = true;
    for (int c = 0; c < 3 && ok; ++c) {
      std::array<double, 4> rhs{pvc[c], pvd[static_cast<std::size_t>(c)][0],
                                pvd[static_cast<std::size_t>(c)][1],
                                pvd[static_cast<std::size_t>(c)][2]};
      const std::array<double, 4> keep = rhs;
      ok = solve4(A, rhs, 1e-9);
      if (ok)
        for (int k = 0; k < 4; ++k)
          explained += rhs[static_cast<std::size_t>(k)] * keep[static_cast<std::size_t>(k)];
    }
    if (ok) fluct = svv - explained;
  }
  // Round-off can leave a tiny negative residual for a perfectly rigid motion.
  out.kinetic_pressure = std::max(fluct, 0.0) / 3.0;
  return out;
}

AxialProfile axial_profile(const std::vector<MixParticle>& particles, const GaussianKernel& kernel,
                           const std::vector<double>& xs) {
  AxialProfile out;
  out.x = xs;
  out.concentration.assign(xs.size(), kNaN);
  out.line_density.assign(xs.size(), 0.0);
  std::vector<double> num_a(xs.size(), 0.0);
  if (xs.empty()) return out;
  DEMCAL_ASSERT(std::is_sorted(xs.begin(), xs.end()), "axial profile positions must ascend");
  // xs ascending: each particle touches the window [x_i - rc, x_i + rc].
  for (const MixParticle& p : particles) {
    const auto first = std::lower_bound(xs.begin(), xs.end(), p.x.x - kernel.cutoff());
    for (auto it = first; it != xs.end() && *it <= p.x.x + kernel.cutoff(); ++it) {
      const auto k = static_cast<std::size_t>(it - xs.begin());
      const double W = kernel.weight1(*it - p.x.x);
      out.line_density[k] += W;
      if (p.powder == 0) num_a[k] += W;
    }
  }
  for (std::size_t k = 0; k < xs.size(); ++k)
    if (out.line_density[k] > 0.0) out.concentration[k] = num_a[k] / out.line_density[k];
  return out;
}

} // namespace demcal::experiments
