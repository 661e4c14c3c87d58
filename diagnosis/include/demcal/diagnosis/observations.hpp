#pragma once
// Observations of the sim-to-real gap and the groups the diagnosis reports (docs/diagnosis.md,
// "Observables and groups").
//
// An observation is one measured number D with the simulation's prediction S of it and the
// uncertainty components of ASME V&V 20-2009 (section 2): the comparison error is E = S - D, and
// the validation uncertainty u_val combines the uncertainty of the data (u_meas), of the
// simulation's seed (u_seed), of its inputs (u_input) and of its numerics (u_num).
//
// Observation ids follow one grammar (parse_id / format_id):
//   ft4/<material>/E_T@<v>                 total flow energy at tip speed v [mm/s]
//   ft4/<material>/Ef@<v>/<a>-<b>mm        flow energy of the depth segment a..b mm at speed v
//   ft4/<material>/bulk_density            split (conditioned) bulk density
//   mix/<experiment>/chroma@<t>s/p<k>      chroma C* of sampling point k (1-based) at stop t [s]
//   mix/<experiment>/rsd@<t>s              relative standard deviation of the mixture at stop t
//   mix/<experiment>/fill_level            fill level of the vessel
// Names are [A-Za-z0-9_.-]+; numbers are plain decimals (digits, optionally '.' and digits).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace demcal::diagnosis {

struct Observation {
  std::string id;       // canonical id, see above
  double measured = 0;  // D: the mean of the repeats when there are repeats
  double predicted = 0; // S: the mean over the simulation's replicas
  double u_meas = 0;    // standard uncertainty of D (repeat scatter / sqrt(n), or instrument noise)
  double u_seed = 0;    // seed-to-seed standard deviation of S / sqrt(replicas)
  double u_input = 0;   // spread of S over the parameter sets that fit the calibration equally well
  double u_num = 0;     // discretisation error of the fidelity preset
  std::string block;    // correlation block (one experiment); empty: a block of its own
  /// S by each of the K >= 2 in-tolerance parameter sets behind u_input (set_input_predictions),
  /// the same sets in the same order for every member of the block, so that u_input correlates
  /// inside the block as the sets' predictions do (statistics.hpp, Eq. 1). Empty: u_input is
  /// fully correlated inside the block.
  std::vector<double> input_predictions;
  /// Degrees of freedom of the estimated components (the tests' reference distribution, Eq. 3c of
  /// statistics.hpp): u_meas from n repeats n - 1, u_seed from R replicas R - 1, u_input from K
  /// sets K - 1 (set_input_predictions). +inf: the component is known or stated (an instrument's
  /// noise, a stated CV, a user's own value; u_num always), so it carries no estimation error.
  double dof_meas = std::numeric_limits<double>::infinity();
  double dof_seed = std::numeric_limits<double>::infinity();
  double dof_input = std::numeric_limits<double>::infinity();
};

/// Sets o.input_predictions, o.u_input, their sample standard deviation, and o.dof_input = K - 1.
/// At least 2 values, all finite (InputError otherwise).
void set_input_predictions(Observation& o, std::vector<double> predictions);

/// A named set of observations (indices into the observation vector, ascending). Groups may
/// overlap: one chroma reading is in its stop's group and in its region's group.
struct Group {
  std::string name;
  std::vector<std::size_t> members;
};

enum class Observable { ft4_energy, ft4_segment, bulk_density, chroma, rsd, fill_level };

/// The parsed form of an observation id. Fields a kind does not use stay zero.
struct ObservationId {
  Observable kind = Observable::ft4_energy;
  std::string subject;      // material (ft4) or mixing experiment (mix)
  double tip_speed = 0;     // mm/s; ft4_energy, ft4_segment (> 0)
  double depth_from_mm = 0; // ft4_segment (>= 0)
  double depth_to_mm = 0;   // ft4_segment (> depth_from_mm)
  double time_s = 0;        // chroma, rsd (>= 0)
  int point = 0;            // chroma, 1-based sampling point
};

/// An uncertainty u of an observation measured at D as a weight's scale: u itself, or 0.1 % of
/// |D| where u is 0 (an observation without any uncertainty still weighs, and finitely).
inline double weight_scale(double u, double measured) {
  return u > 0.0 ? u : std::max(1e-3 * std::abs(measured), 1e-300);
}
/// Parses an id of the grammar above; InputError naming the id and the grammar otherwise.
ObservationId parse_id(const std::string& id);
/// The canonical spelling (numbers in their shortest decimal form, "100", "0.5"), so
/// format_id(parse_id(s)) == s for every canonical s. InputError for an invalid name or number.
std::string format_id(const ObservationId& id);

std::string ft4_energy_id(const std::string& material, double tip_speed);
std::string ft4_segment_id(const std::string& material, double tip_speed, double depth_from_mm,
                           double depth_to_mm);
std::string bulk_density_id(const std::string& material);
std::string chroma_id(const std::string& experiment, double time_s, int point);
std::string rsd_id(const std::string& experiment, double time_s);
std::string fill_level_id(const std::string& experiment);

/// The sampling points of the mixer's central region (docs/mixer.md): points 3-6 of 8.
inline const std::vector<int> kCentralPoints = {3, 4, 5, 6};

/// Checks what the statistics rely on: ids non-empty and unique, D and S finite, every component
/// finite and >= 0, and at least one of them > 0 (otherwise u_val is 0 and z undefined); input
/// predictions, where given, at least 2, finite, with u_input their sample standard deviation, and
/// inside a block given for every member with u_input > 0 and of one count (else the covariance of
/// Eq. 1 need not be positive semi-definite). InputError naming the observation.
void validate_observations(const std::vector<Observation>& observations);

/// The groups the diagnosis reports, built from the ids (all of which must parse):
///   ft4/<m>/E_T@<v>        the total flow energy at one tip speed
///   ft4/<m>/Ef@<v>         the depth segments ft4/<m>/Ef@<v>/* at one tip speed
///   ft4/<m>/bulk_density   the bulk density
///   mix/<e>/chroma@<t>s    the chroma of every point at one stop
///   mix/<e>/chroma/central the chroma of the points in `central` at every stop
///   mix/<e>/chroma/end     the chroma of the other points at every stop
///   mix/<e>/rsd            the RSD at every stop
///   mix/<e>/fill_level     the fill level
/// Only non-empty groups are returned, in the order their first observation appears (a chroma
/// reading opens its stop's group before its region's). Duplicate ids are an InputError.
std::vector<Group> standard_groups(const std::vector<Observation>& observations,
                                   const std::vector<int>& central = kCentralPoints);

} // namespace demcal::diagnosis
