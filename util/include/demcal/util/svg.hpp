#pragma once
// Small standalone SVG 1.1 plots for reports (docs/calibration.md, "Comparing the surrogate with
// simulations"): a parity plot of surrogate predictions against simulations, as in Fig. 8 of the
// seed paper (Pantaleev et al. 2017), and line plots such as E_c(z) measured against calibrated
// (Figs. 9-10). The output is one self-contained document (no scripts, no external fonts or
// styles) that browsers and GitHub's Markdown renderer display as it is, and that a DEM engineer
// can open or embed without a plotting stack.
//
// Axes use "nice" tick values (Heckbert, "Nice numbers for graph labels", Graphics Gems 1990):
// steps of 1, 2 or 5 times a power of ten, the axis extended to whole steps around the data.
// Markers and colours are told apart by shape as well as hue (Okabe-Ito palette), so a plot printed
// in grey or read by a colour-blind reader still separates its groups. The legend sits inside the
// plot area, in the corner that hides the fewest points.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace demcal {

/// Points (x, y) of a plot. Points with a non-finite coordinate are left out of the drawing.
using PlotPoints = std::vector<std::pair<double, double>>;

/// One set of points drawn with its own marker and colour and named in the legend.
struct PointGroup {
  std::string name;
  PlotPoints points;
  /// Optional tooltip per point (same length as points, or empty), e.g. "run 12, round 0".
  std::vector<std::string> labels;
  /// Marker shape and colour (an index, cycling); default: the group's position. A fixed style
  /// per meaning keeps plots with different subsets of groups consistent.
  std::optional<std::size_t> style;
};

/// Predicted against simulated: one marker per point, the line y = x and, optionally, the lines
/// y = (1 - t) x and y = (1 + t) x of a relative tolerance t. Both axes share one range.
struct ParityPlot {
  std::string title;
  std::string x_label = "simulated";
  std::string y_label = "predicted by the surrogate";
  std::vector<PointGroup> groups;  ///< markers in group order: circle, square, triangle, ...
  std::optional<double> tolerance; ///< a fraction (0.03 is +-3 %); no band when empty
  int width = 520;
  int height = 520;
};

/// One named polyline of a line plot.
struct LineSeries {
  std::string name;
  PlotPoints points;    ///< drawn in the given order
  bool markers = false; ///< a marker at every point as well as the line
  bool dashed = false;
};

struct LinePlot {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<LineSeries> series;
  int width = 680;
  int height = 440;
};

/// A standalone SVG 1.1 document.
std::string svg_parity(const ParityPlot& plot);
/// A standalone SVG 1.1 document.
std::string svg_lines(const LinePlot& plot);

/// Tick marks of one axis: values lo, lo + step, ..., hi, with hi - lo a whole number of steps.
struct AxisTicks {
  double lo = 0.0;
  double hi = 1.0;
  double step = 0.2;
  std::vector<double> values;
  int decimals = 1; ///< decimals that print every tick value exactly at this step
};

/// Heckbert's loose labelling of [lo, hi] with about `target` ticks (>= 2): the step is a nice
/// number near (hi - lo) / (target - 1), the axis runs from floor(lo / step) to ceil(hi / step)
/// steps. A degenerate range (lo == hi) is widened around its value first.
AxisTicks nice_ticks(double lo, double hi, int target = 5);
/// The nice number (1, 2, 5 or 10 times a power of ten) nearest x > 0 (`round`), or the smallest
/// one not below x.
double nice_number(double x, bool round);
/// The text with &, <, >, " and ' replaced by XML entities (safe in elements and attributes).
std::string xml_escape(std::string_view text);

} // namespace demcal
