#pragma once
// Mixing observables of the paddle mixer (docs/mixer.md, "Observables"; seed section 6;
// NOTES.md section 5). Pure functions of particle snapshots, independent of the engine run, so
// each is tested against hand-computed values.
//
// Frame as in mixer_geometry.hpp: shaft axis +x through the origin, gravity -z; the plan view is
// the (x, y) plane. "Powder A" is the first powder of a run (index 0), "B" the second; a
// concentration is the number fraction of A particles, x = N_A / N (seed Eq. 19's "concentration
// of particles of one of the powder materials").
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "demcal/engine/vec3.hpp"

namespace demcal::experiments {

/// A particle of a snapshot: centre of mass [m], velocity [m/s], mass [kg], solid volume [m^3],
/// powder 0 (A) or 1 (B).
struct MixParticle {
  engine::Vec3 x{};
  engine::Vec3 v{};
  double mass = 0.0;
  double volume = 0.0;
  int powder = 0;
};

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---------------------------------------------------------------------------------------------
// Relative standard deviations
// ---------------------------------------------------------------------------------------------

/// Seed Eq. 19: RSD = sigma / mean with the sample standard deviation
///   sigma = sqrt( sum_i (mean - x_i)^2 / (n - 1) ),  mean = sum_i x_i / n.
/// NaN for fewer than two values or a zero mean. Dimensionless.
double rsd_sample(const std::vector<double>& x);
/// Seed Eq. 21: RSD = sigma / mean with the population standard deviation
///   sigma = sqrt( sum_i (mean - C_i)^2 / n ).
/// NaN for no values or a zero mean. Dimensionless.
double rsd_population(const std::vector<double>& x);

// ---------------------------------------------------------------------------------------------
// Surface sampling on the plan-view lattice (seed section 6.1, Fig. 12)
// ---------------------------------------------------------------------------------------------

/// nx x ny cells over [x_min, x_max] x [y_min, y_max] of the plan view; cell index = iy nx + ix.
struct PlanLattice {
  int nx = 28;
  int ny = 28;
  double x_min = -0.175, x_max = 0.175;
  double y_min = -0.110, y_max = 0.110;
  int cells() const { return nx * ny; }
  /// Cell of a plan-view point, or -1 outside the lattice (the upper edges belong to the last
  /// cell).
  int cell(double x, double y) const;
  double centre_x(int ix) const { return x_min + (ix + 0.5) * (x_max - x_min) / nx; }
  double centre_y(int iy) const { return y_min + (iy + 0.5) * (y_max - y_min) / ny; }
};

/// Which particles form the sampled surface layer. A particle "resting on the shaft" has its
/// centre above the shaft axis (z > 0) within shaft_radius + shaft_margin of the axis; such
/// particles are ignored when the highest particle of a cell is detected (seed section 6.1), and
/// therefore lie above the sampled layer. The layer is every other particle whose centre is at
/// most `depth` below the highest one: depth 20 mm is the seed's surface sampling, 110 mm (the
/// vessel radius) the whole bed.
struct SurfaceRule {
  double depth = 0.020;
  double shaft_radius = 0.015;
  double shaft_margin = 0.0;
};
bool on_shaft(const SurfaceRule& rule, const engine::Vec3& x);

/// Particle counts of a cell's surface layer.
struct CellSample {
  long count = 0;
  long count_a = 0;
};
/// The surface layer of every lattice cell (SurfaceRule), by particle centre.
std::vector<CellSample> surface_cells(const std::vector<MixParticle>& particles,
                                      const PlanLattice& lattice, const SurfaceRule& rule);

struct LatticeRsd {
  double rsd = kNaN; // Eq. 19 over the samples used
  double mean_concentration = kNaN;
  long occupied = 0;       // cells of the region with at least one particle
  double mean_count = 0.0; // average particles per occupied cell
  long samples = 0;        // cells with more particles than mean_count (those used)
};
/// Seed Eq. 19 over the cells of a region (include[c] != 0; empty: every cell): the average
/// particle count of the region's occupied cells is computed and only cells holding more
/// particles than that average are samples (seed section 6.1, after its ref. 16).
LatticeRsd lattice_rsd(const std::vector<CellSample>& cells, const std::vector<char>& include = {});

/// The 1-based sampling point each lattice cell belongs to: the point nearest the cell centre
/// along the axis (ties to the lower point). points_x are the points' axial positions [m].
std::vector<int> cell_sampling_points(const PlanLattice& lattice,
                                      const std::vector<double>& points_x);
/// Cells belonging to the given 1-based sampling points (the seed's central region: points 3-6,
/// Fig. 16).
std::vector<char> region_cells(const PlanLattice& lattice, const std::vector<double>& points_x,
                               const std::vector<int>& points);

/// The 8 sampling locations of the experiment (seed Fig. 13) when none are given: the centres of
/// eight equal sections of the vessel, x_k = -L/2 + (k - 1/2) L / 8 [m].
std::vector<double> default_sampling_points(double vessel_length, int count = 8);

// ---------------------------------------------------------------------------------------------
// Colour (seed Eqs. 20-21)
// ---------------------------------------------------------------------------------------------

/// CIELAB colour (L* in [0, 100], a*, b*; dimensionless).
struct Lab {
  double L = 0.0, a = 0.0, b = 0.0;
};
/// Seed Eq. 20: chroma C* = sqrt(a*^2 + b*^2).
double chroma(const Lab& c);

/// How a scoop's concentration becomes a colour:
///  - linear_lab: each of L*, a*, b* mixed linearly, Lab = c Lab_A + (1 - c) Lab_B (NOTES.md
///    section 5's measurement model; default);
///  - linear_xyz: the tristimulus values mixed linearly, XYZ = c XYZ_A + (1 - c) XYZ_B, then back
///    to CIELAB (CIE 15:2004, D65 white): a colorimeter averages the light reflected by a mosaic
///    of particles of two colours, which is linear in XYZ and not in L*a*b*;
///  - power: linear_lab at the weight c^exponent (an empirical calibration curve of chroma
///    against concentration, the non-linearity the seed suspects in section 6.3).
enum class ColourMixing { linear_lab, linear_xyz, power };
/// "linear_lab", "linear_xyz" or "power"; InputError naming the allowed values otherwise.
ColourMixing parse_colour_mixing(const std::string& name);
const char* to_string(ColourMixing m);

struct ColourModel {
  Lab first;  // pure powder A
  Lab second; // pure powder B
  ColourMixing mixing = ColourMixing::linear_lab;
  double exponent = 1.0; // for power, > 0
};
/// Colour of a sample with number fraction c of powder A, c in [0, 1].
Lab mixed_colour(const ColourModel& model, double c);

/// CIE 1976 L*a*b* <-> XYZ for the D65 white (X_n, Y_n, Z_n) = (95.047, 100, 108.883).
struct Xyz {
  double X = 0.0, Y = 0.0, Z = 0.0;
};
Xyz lab_to_xyz(const Lab& c);
Lab xyz_to_lab(const Xyz& c);

// ---------------------------------------------------------------------------------------------
// Colorimetric scoop samples (seed section 6.2)
// ---------------------------------------------------------------------------------------------

/// A scoop: a circular footprint of `diameter` in plan view and `depth` below the highest
/// particle inside it (particles resting on the shaft ignored: the experiment sampled "the
/// surface underneath the shaft").
struct Scoop {
  double diameter = 0.040;
  double depth = 0.020;
};
/// The depth profile of a scoop: what the same footprint holds at every scoop depth
/// d_m = m kScoopProfileBinMm mm, m = 1 .. kScoopProfileBins (to 80 mm, the upper end of the
/// sampling_depth effect's range), so that a stored run can be re-measured at another depth
/// without simulating it again (docs/diagnosis.md, "Screening"). Exact at those depths: a
/// particle counts at d_m by the very test take_scoop applies at depth d_m.
inline constexpr double kScoopProfileBinMm = 0.5;
inline constexpr int kScoopProfileBins = 160;
/// The m-th depth of the profile [m], computed as take_scoop's depth of (m bin) mm is.
double scoop_profile_depth(int m);

struct ScoopSample {
  double x = 0.0, y = 0.0;      // footprint centre [m]
  long count = 0, count_a = 0;  // particles scooped
  double concentration = kNaN;  // N_A / N; NaN for an empty scoop
  Lab colour{kNaN, kNaN, kNaN}; // mixed_colour(concentration)
  double chroma = kNaN;         // Eq. 20
  /// Cumulative counts of the footprint at the profile's depths (kScoopProfileBins each):
  /// profile_count[m - 1] particles, profile_count_a[m - 1] of powder A, at d_m.
  std::vector<long> profile_count, profile_count_a;
};
ScoopSample take_scoop(const std::vector<MixParticle>& particles, double x, double y,
                       const Scoop& scoop, const SurfaceRule& rule, const ColourModel& colours);
/// The scoop's concentration, colour and chroma from its counts (NaN ones for an empty scoop).
void measure_scoop(ScoopSample& s, const ColourModel& colours);
/// Seed Eq. 21 over the scoops' chroma values (empty scoops left out).
double chroma_rsd(const std::vector<ScoopSample>& samples);

// ---------------------------------------------------------------------------------------------
// Coarse-grained fields (Goldhirsch 2010; seed section 6.4, Eqs. 23-24)
// ---------------------------------------------------------------------------------------------

/// Gaussian coarse-graining function of width w [m], truncated at cutoff widths and renormalised
/// so that it integrates to one over its support:
///   W(r) = exp(-|r|^2 / (2 w^2)) / ((2 pi)^(3/2) w^3 M3),  |r| < c w,
///   M3 = erf(c / sqrt 2) - sqrt(2/pi) c exp(-c^2 / 2)   [1/m^3];
/// its integral over a plane, for axial profiles:
///   W1(x) = exp(-x^2 / (2 w^2)) / (sqrt(2 pi) w M1),  |x| < c w,  M1 = erf(c / sqrt 2) [1/m].
class GaussianKernel {
public:
  explicit GaussianKernel(double width, double cutoff_widths = 3.0);
  double width() const { return w_; }
  double cutoff() const { return rc_; }
  double weight(double r2) const;
  double weight1(double dx) const;

private:
  double w_, rc_, n3_, n1_;
};

/// The mean velocity field the fluctuations V'_i = v_i - V are taken about:
///  - local_mean: V(r) = p(r) / rho(r), the coarse-grained mean at the point of calculation
///    (Goldhirsch; seed Eq. 23). A rigid rotation at omega then still shows the kernel's velocity
///    spread, (2/3) rho omega^2 w^2 for the untruncated kernel (tests);
///  - local_linear: V(r_i) = a + B (r_i - r), the kernel-weighted least-squares linear fit about r,
///    so that any rigid-body motion (velocity linear in position) has exactly zero kinetic stress.
///    Falls back to local_mean where fewer than four non-coplanar particles carry weight.
enum class MeanField { local_mean, local_linear };
MeanField parse_mean_field(const std::string& name);
const char* to_string(MeanField m);

struct CgValue {
  double density = 0.0;          // rho = sum m_i W [kg/m^3]
  double solid_fraction = 0.0;   // sum V_i W [-]
  double number_density = 0.0;   // sum W [1/m^3]
  engine::Vec3 velocity{};       // p / rho [m/s]
  double kinetic_pressure = 0.0; // P_k = tr(sigma_k) / 3, sigma_k = sum m_i V'_i V'_i W [Pa]
  double concentration = kNaN;   // sum_A W / sum W (number fraction of A); NaN where empty
};

/// Coarse-grained fields of one snapshot, evaluated at any point (a cell list of the kernel's
/// cutoff makes each evaluation visit only the particles within reach).
class CoarseGrainer {
public:
  CoarseGrainer(std::vector<MixParticle> particles, GaussianKernel kernel,
                MeanField mean = MeanField::local_mean);
  CgValue at(const engine::Vec3& r) const;
  const GaussianKernel& kernel() const { return kernel_; }

private:
  std::vector<MixParticle> p_;
  GaussianKernel kernel_;
  MeanField mean_;
  engine::Vec3 lo_{};
  int n_[3] = {1, 1, 1};
  double inv_cell_ = 1.0;
  std::vector<std::uint32_t> start_, order_;
};

/// The axial profile (seed Fig. 22): the fields averaged over every plane normal to the shaft,
/// which for a Gaussian kernel is exactly the 1-D kernel W1 along x:
///   concentration(x) = sum_A W1(x - x_i) / sum W1(x - x_i),  line_density(x) = sum W1 [1/m].
struct AxialProfile {
  std::vector<double> x;
  std::vector<double> concentration; // NaN where no particle reaches
  std::vector<double> line_density;
};
AxialProfile axial_profile(const std::vector<MixParticle>& particles, const GaussianKernel& kernel,
                           const std::vector<double>& xs);

} // namespace demcal::experiments
