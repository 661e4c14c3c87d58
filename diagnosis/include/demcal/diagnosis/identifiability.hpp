#pragma once
// Identifiability (docs/diagnosis.md, "Identifiability"): do parameter sets that fit the
// calibration data equally well predict the held-out data differently, and which additional
// measurement would best tell them apart?
//
// The sets are the in-tolerance sample of u_input (parameter sets whose surrogate predictions
// are within the calibration's tolerance of its targets), each simulated at seed 1. For an
// observation i with predictions P_ki of K >= 2 sets, s_i is their sample standard deviation and
// u_i = sqrt(u_meas^2 + u_seed^2 + u_num^2) the uncertainty a comparison with a measurement of it
// would carry besides the sets' own spread. A measurement M (the observations one lab test
// yields, below) separates the sets by
//   X_M = sum_{i in M} (s_i / u_i)^2,                                                  (Eq. 10)
// the mean over pairs of sets of half their squared distance in units of u, since
// s_i^2 = sum_{k<l} (P_ki - P_li)^2 / (K (K - 1)). Were the sets to predict M alike but for the
// noise u, X_M would be about chi-square with |M| degrees of freedom; M separates them when X_M
// exceeds its upper alpha quantile, and the calibration is not unique for the held-out data
// when a held-out measurement does. The best additional measurement is the held-out one with
// the largest X_M over its quantile.
//
// Measurements, from the observation ids (observations.hpp):
//   ft4/<m>/E_T@<v>           tip_speed     the BFE test's total flow energy at v
//   ft4/<m>/Ef@<v>            ec_shape      the E_c(z) curve's depth segments at v
//   ft4/<m>/bulk_density      bulk_density
//   mix/<e>/stop@<t>s         mixing_stop   the chroma of every point and the RSD at stop t
//   mix/<e>/fill_level        fill_level
#include <cstddef>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "demcal/diagnosis/observations.hpp"

namespace demcal::diagnosis {

struct MeasurementSeparation {
  std::string measurement;      // as above
  std::string kind;             // tip_speed, ec_shape, bulk_density, mixing_stop, fill_level
  std::size_t observations = 0; // with a spread (predictions of >= 2 sets)
  std::size_t sets = 0;         // the fewest sets predicting one of them
  double separation = 0.0;      // Eq. 10
  double threshold = 0.0;       // chi-square upper alpha quantile at `observations`
  bool separates = false;       // separation > threshold
  bool in_calibration = false;  // every observation of it is calibration data
  double max_ratio = 0.0;       // the largest s_i / u_i
  std::string max_observation;  // where it is
};

struct Identifiability {
  std::size_t sets = 0; // the most sets compared on any observation (0: no spread at all)
  /// No held-out measurement separates the sets: the calibration data determine what the
  /// held-out data see. False as soon as one does.
  bool unique = true;
  std::vector<MeasurementSeparation> measurements; // largest separation / threshold first
  std::string best; // the held-out measurement with the largest ratio; empty when none
};

/// Eq. 10 over `observations`: `set_predictions` maps an observation id to its predictions by
/// the sets (observations with fewer than 2 are left out); `calibration` indexes the calibration
/// observations. InputError for alpha outside (0, 1).
Identifiability identifiability(const std::vector<Observation>& observations,
                                const std::map<std::string, std::vector<double>>& set_predictions,
                                const std::vector<std::size_t>& calibration, double alpha = 0.05);

/// {"sets", "unique", "best", "measurements": [{"measurement", "kind", "observations", "sets",
/// "separation", "threshold", "separates", "in_calibration", "max_ratio", "max_observation"}]}.
nlohmann::json to_json(const Identifiability& r);

} // namespace demcal::diagnosis
