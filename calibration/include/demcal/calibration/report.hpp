#pragma once
// The calibration report (docs/calibration.md, "The calibration report"): one Markdown file with
// its SVG plots, written for a DEM engineer who wants to know what was calibrated against what,
// how good the surrogate was, where the optimum is and how well the simulation there matches the
// measurement. `demcal calibrate` writes it; any program with a Summary can.
//
//   DIR/report.md              summary, data and provenance, targets, optimum with intervals,
//                              surrogate diagnostics, parity plots, E_c(z), rounds, failed runs
//   DIR/parity_<response>.svg  surrogate predictions against simulations (seed Fig. 8)
//   DIR/ec_curve.svg           measured against calibrated curve (seed Figs. 9-10), when given
#include <optional>
#include <string>
#include <vector>

#include "demcal/calibration/campaign.hpp"
#include "demcal/calibration/compare.hpp"
#include "demcal/calibration/simulator.hpp"

namespace demcal::calibration {

/// A measured curve and the curve simulated at the optimum, e.g. cumulative flow energy E_c
/// against blade height z.
struct ReportCurve {
  std::string title = "E_c(z): measured and calibrated";
  std::string x_label; ///< e.g. "blade height z [mm]"
  std::string y_label; ///< e.g. "E_c [mJ]"
  std::string measured_label = "measured";
  Curve measured;
  std::string calibrated_label = "calibrated (simulated at the optimum)";
  Curve calibrated; ///< may be empty (no verification run produced the curve)
};

struct ReportInput {
  std::string title;
  Summary summary;
  std::vector<TargetSpec> targets;
  double tolerance = 0.03; ///< the verified error the campaign had to reach (a fraction)
  // The campaign's setup, for the summary (describe_campaign fills them from the options).
  std::string material;
  std::string fidelity; ///< fidelity level or preset, e.g. "quick"
  std::string design;
  std::string surrogate;
  std::string optimiser;
  /// Parity data (compare_campaign, validate); one plot per response.
  std::vector<ResponseComparison> comparisons;
  /// Where every measured number comes from, one line each (the "Data and provenance" section).
  std::vector<std::string> provenance;
  std::optional<ReportCurve> curve;
  std::string parameter_file;        ///< the calibrated parameter file written, if any
  std::string command_line;          ///< how to reproduce the report
  std::optional<double> wall_time_s; ///< default: summary.wall_time_s
};

/// Fills material, fidelity, design, surrogate, optimiser and tolerance from a campaign.
void describe_campaign(ReportInput& in, const Options& options, const Simulator& simulator);

/// Writes DIR/report.md, DIR/parity_<response>.svg per comparison (the response name with every
/// character outside [A-Za-z0-9_-] replaced by '_') and DIR/ec_curve.svg when a measured curve is
/// given. Creates DIR; InputError naming the file when a file cannot be written.
void write_calibration_report(const std::string& dir, const ReportInput& in);

/// The parity plot of one comparison (points grouped by role, y = x and the tolerance band).
std::string parity_svg(const ResponseComparison& c, std::optional<double> tolerance);
/// "parity_<response>.svg" with the response name made safe for a file name.
std::string parity_file_name(const std::string& response);

} // namespace demcal::calibration
