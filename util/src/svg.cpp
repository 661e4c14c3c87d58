#include "demcal/util/svg.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <iterator>
#include <limits>

#include "demcal/util/format.hpp"

namespace demcal {

namespace {

// Okabe and Ito's colour-blind-safe palette; groups beyond it cycle (their shapes still differ).
constexpr const char* kColours[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                    "#E69F00", "#56B4E9", "#000000"};
constexpr std::size_t kColourCount = sizeof kColours / sizeof kColours[0];
constexpr std::size_t kShapeCount = 6;
constexpr double kMarker = 4.5;    // marker half-size [px]
constexpr double kLineHeight = 18; // legend rows [px]
constexpr double kCharWidth = 6.6; // estimated width of a 12 px sans-serif character [px]

const char* colour(std::size_t i) {
  return kColours[i % kColourCount];
}

/// A coordinate or length in the document, to 0.01 px.
std::string num(double v) {
  if (std::abs(v) < 0.005) return "0";
  return fmt_f(v, 2);
}

/// A tick label: `decimals` digits, never "-0".
std::string tick_label(double v, int decimals) {
  std::string s = fmt_f(v, decimals);
  if (s.find_first_not_of("-0.") == std::string::npos && s.front() == '-') s.erase(0, 1);
  return s;
}

double text_width(const std::string& s) {
  return kCharWidth * static_cast<double>(s.size());
}

bool finite(const std::pair<double, double>& p) {
  return std::isfinite(p.first) && std::isfinite(p.second);
}

/// Maps data to the plot area of the document.
struct Frame {
  double left = 0, top = 0, width = 0, height = 0;
  AxisTicks x, y;
  double px(double v) const { return left + (v - x.lo) / (x.hi - x.lo) * width; }
  double py(double v) const { return top + height - (v - y.lo) / (y.hi - y.lo) * height; }
};

std::string open_document(int width, int height, const std::string& title) {
  const std::string w = std::to_string(width), h = std::to_string(height);
  std::string s = "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\"?>\n";
  s += "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" + w + "\" height=\"" +
       h + "\" viewBox=\"0 0 " + w + " " + h +
       "\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\" font-size=\"12\">\n";
  s += "<title>" + xml_escape(title) + "</title>\n";
  s += "<rect x=\"0\" y=\"0\" width=\"" + w + "\" height=\"" + h + "\" fill=\"#ffffff\"/>\n";
  if (!title.empty())
    s += "<text x=\"" + num(width / 2.0) +
         "\" y=\"22\" text-anchor=\"middle\" font-size=\"15\" font-weight=\"bold\">" +
         xml_escape(title) + "</text>\n";
  return s;
}

/// Grid, frame, ticks with their labels, axis labels and the clip path of the plot area.
std::string axes(const Frame& f, const std::string& x_label, const std::string& y_label) {
  std::string s = "<defs><clipPath id=\"plot-area\"><rect x=\"" + num(f.left) + "\" y=\"" +
                  num(f.top) + "\" width=\"" + num(f.width) + "\" height=\"" + num(f.height) +
                  "\"/></clipPath></defs>\n";
  s += "<g class=\"grid\" stroke=\"#e3e3e3\" stroke-width=\"1\">\n";
  for (double v : f.x.values)
    s += "<line x1=\"" + num(f.px(v)) + "\" y1=\"" + num(f.top) + "\" x2=\"" + num(f.px(v)) +
         "\" y2=\"" + num(f.top + f.height) + "\"/>\n";
  for (double v : f.y.values)
    s += "<line x1=\"" + num(f.left) + "\" y1=\"" + num(f.py(v)) + "\" x2=\"" +
         num(f.left + f.width) + "\" y2=\"" + num(f.py(v)) + "\"/>\n";
  s += "</g>\n";
  s += "<g class=\"axes\" stroke=\"#333333\" stroke-width=\"1\">\n";
  s += "<rect x=\"" + num(f.left) + "\" y=\"" + num(f.top) + "\" width=\"" + num(f.width) +
       "\" height=\"" + num(f.height) + "\" fill=\"none\"/>\n";
  const double bottom = f.top + f.height;
  for (double v : f.x.values)
    s += "<line x1=\"" + num(f.px(v)) + "\" y1=\"" + num(bottom) + "\" x2=\"" + num(f.px(v)) +
         "\" y2=\"" + num(bottom + 5) + "\"/>\n";
  for (double v : f.y.values)
    s += "<line x1=\"" + num(f.left - 5) + "\" y1=\"" + num(f.py(v)) + "\" x2=\"" + num(f.left) +
         "\" y2=\"" + num(f.py(v)) + "\"/>\n";
  s += "</g>\n";
  s += "<g class=\"tick-labels\" fill=\"#333333\">\n";
  for (double v : f.x.values)
    s += "<text x=\"" + num(f.px(v)) + "\" y=\"" + num(bottom + 19) + "\" text-anchor=\"middle\">" +
         tick_label(v, f.x.decimals) + "</text>\n";
  for (double v : f.y.values)
    s += "<text x=\"" + num(f.left - 8) + "\" y=\"" + num(f.py(v) + 4) + "\" text-anchor=\"end\">" +
         tick_label(v, f.y.decimals) + "</text>\n";
  s += "</g>\n";
  s += "<text class=\"x-label\" x=\"" + num(f.left + f.width / 2) + "\" y=\"" + num(bottom + 42) +
       "\" text-anchor=\"middle\" font-size=\"13\">" + xml_escape(x_label) + "</text>\n";
  const double yx = f.left - 58, yy = f.top + f.height / 2;
  s += "<text class=\"y-label\" x=\"" + num(yx) + "\" y=\"" + num(yy) +
       "\" text-anchor=\"middle\" font-size=\"13\" transform=\"rotate(-90 " + num(yx) + " " +
       num(yy) + ")\">" + xml_escape(y_label) + "</text>\n";
  return s;
}

/// One marker of shape `group % kShapeCount` centred on (cx, cy); `cls` is its class attribute.
std::string marker(std::size_t group, double cx, double cy, const char* cls,
                   const std::string& label) {
  const char* c = colour(group);
  const double m = kMarker;
  const std::string paint = std::string(" fill=\"") + (group % kShapeCount == 5 ? "#ffffff" : c) +
                            "\" fill-opacity=\"0.85\" stroke=\"" +
                            (group % kShapeCount == 5 ? c : "#222222") + "\" stroke-width=\"" +
                            (group % kShapeCount == 5 ? "1.6" : "0.7") + "\"";
  auto polygon = [&](std::initializer_list<std::pair<double, double>> pts) {
    std::string p;
    for (const auto& [x, y] : pts) {
      if (!p.empty()) p += ' ';
      p += num(cx + x) + "," + num(cy + y);
    }
    return "<polygon class=\"" + std::string(cls) + "\" points=\"" + p + "\"" + paint;
  };
  std::string s;
  switch (group % kShapeCount) {
  case 1:
    s = "<rect class=\"" + std::string(cls) + "\" x=\"" + num(cx - m * 0.9) + "\" y=\"" +
        num(cy - m * 0.9) + "\" width=\"" + num(1.8 * m) + "\" height=\"" + num(1.8 * m) + "\"" +
        paint;
    break;
  case 2:
    s = polygon({{0.0, -1.2 * m}, {-1.1 * m, 0.8 * m}, {1.1 * m, 0.8 * m}});
    break;
  case 3:
    s = polygon({{0.0, -1.25 * m}, {1.05 * m, 0.0}, {0.0, 1.25 * m}, {-1.05 * m, 0.0}});
    break;
  case 4:
    s = polygon({{0.0, 1.2 * m}, {-1.1 * m, -0.8 * m}, {1.1 * m, -0.8 * m}});
    break;
  default: // 0: filled circle, 5: open circle
    s = "<circle class=\"" + std::string(cls) + "\" cx=\"" + num(cx) + "\" cy=\"" + num(cy) +
        "\" r=\"" + num(m) + "\"" + paint;
    break;
  }
  const std::string element = s.substr(1, s.find(' ') - 1);
  if (label.empty()) return s + "/>\n";
  return s + "><title>" + xml_escape(label) + "</title></" + element + ">\n";
}

struct LegendEntry {
  std::string text;
  enum class Kind { marker, line, dashed_line } kind = Kind::marker;
  std::size_t group = 0;       ///< marker shape and colour
  std::string stroke = "#000"; ///< line colour
  bool with_marker = false;    ///< a line with a marker on it
};

double legend_width(const std::vector<LegendEntry>& entries) {
  double w = 0;
  for (const LegendEntry& e : entries)
    w = std::max(w, text_width(e.text));
  return w + 44;
}

double legend_height(const std::vector<LegendEntry>& entries) {
  return kLineHeight * static_cast<double>(entries.size()) + 8;
}

std::string legend(const std::vector<LegendEntry>& entries, double x, double y) {
  if (entries.empty()) return {};
  const double w = legend_width(entries);
  const double h = legend_height(entries);
  std::string s = "<g class=\"legend\">\n<rect x=\"" + num(x) + "\" y=\"" + num(y) + "\" width=\"" +
                  num(w) + "\" height=\"" + num(h) +
                  "\" fill=\"#ffffff\" fill-opacity=\"0.9\" stroke=\"#bbbbbb\"/>\n";
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const LegendEntry& e = entries[i];
    const double cy = y + 4 + kLineHeight * (static_cast<double>(i) + 0.5);
    const double x0 = x + 8, x1 = x + 30;
    if (e.kind == LegendEntry::Kind::marker) {
      s += marker(e.group, (x0 + x1) / 2, cy, "legend-marker", "");
    } else {
      s += "<line x1=\"" + num(x0) + "\" y1=\"" + num(cy) + "\" x2=\"" + num(x1) + "\" y2=\"" +
           num(cy) + "\" stroke=\"" + e.stroke + "\" stroke-width=\"1.6\"" +
           (e.kind == LegendEntry::Kind::dashed_line ? " stroke-dasharray=\"5,3\"" : "") + "/>\n";
      if (e.with_marker) s += marker(e.group, (x0 + x1) / 2, cy, "legend-marker", "");
    }
    s += "<text x=\"" + num(x1 + 6) + "\" y=\"" + num(cy + 4) + "\">" + xml_escape(e.text) +
         "</text>\n";
  }
  return s + "</g>\n";
}

/// The smallest and largest finite value of the chosen coordinates; nullopt when none.
std::optional<std::pair<double, double>> extent(const std::vector<const PlotPoints*>& sets, bool x,
                                                bool y) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const PlotPoints* pts : sets)
    for (const auto& p : *pts) {
      if (!finite(p)) continue;
      if (x) lo = std::min(lo, p.first), hi = std::max(hi, p.first);
      if (y) lo = std::min(lo, p.second), hi = std::max(hi, p.second);
    }
  if (!(lo <= hi)) return std::nullopt;
  return std::make_pair(lo, hi);
}

/// [lo, hi] widened by `fraction` of its length on each side, so that markers at the extremes are
/// not cut by the frame, but not across zero: data starting at 0 keeps its axis starting at 0.
std::pair<double, double> padded(double lo, double hi, double fraction) {
  const double pad = fraction * (hi - lo);
  double a = lo - pad, b = hi + pad;
  if (lo >= 0.0 && a < 0.0) a = 0.0;
  if (hi <= 0.0 && b > 0.0) b = 0.0;
  return {a, b};
}

/// The top-left corner of the legend inside the plot area: of the four corners (top left first),
/// the one whose box covers the fewest data points.
std::pair<double, double> legend_corner(const Frame& f, const std::vector<LegendEntry>& entries,
                                        const std::vector<const PlotPoints*>& sets) {
  const double w = legend_width(entries), h = legend_height(entries), m = 8;
  const std::pair<double, double> corners[] = {{f.left + m, f.top + m},
                                               {f.left + f.width - m - w, f.top + f.height - m - h},
                                               {f.left + f.width - m - w, f.top + m},
                                               {f.left + m, f.top + f.height - m - h}};
  std::size_t best = 0, best_count = std::numeric_limits<std::size_t>::max();
  for (std::size_t c = 0; c < std::size(corners); ++c) {
    const auto [x, y] = corners[c];
    std::size_t n = 0;
    for (const PlotPoints* pts : sets)
      for (const auto& p : *pts) {
        if (!finite(p)) continue;
        const double px = f.px(p.first), py = f.py(p.second);
        n += px >= x - kMarker && px <= x + w + kMarker && py >= y - kMarker &&
             py <= y + h + kMarker;
      }
    if (n < best_count) best = c, best_count = n;
  }
  return corners[best];
}

std::string line_coords(double x1, double y1, double x2, double y2) {
  return "x1=\"" + num(x1) + "\" y1=\"" + num(y1) + "\" x2=\"" + num(x2) + "\" y2=\"" + num(y2) +
         "\"";
}

} // namespace

double nice_number(double x, bool round) {
  if (!(x > 0.0) || !std::isfinite(x)) return 1.0;
  double exponent = std::floor(std::log10(x));
  double f = x / std::pow(10.0, exponent);
  // log10 may land a hair below an exact power of ten.
  if (f >= 10.0) {
    f /= 10.0;
    exponent += 1.0;
  }
  double nice;
  if (round)
    nice = f < 1.5 ? 1.0 : f < 3.0 ? 2.0 : f < 7.0 ? 5.0 : 10.0;
  else
    nice = f <= 1.0 ? 1.0 : f <= 2.0 ? 2.0 : f <= 5.0 ? 5.0 : 10.0;
  return nice * std::pow(10.0, exponent);
}

AxisTicks nice_ticks(double lo, double hi, int target) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) lo = 0.0, hi = 1.0;
  if (lo > hi) std::swap(lo, hi);
  target = std::max(target, 2);
  if (hi - lo <= 1e-12 * std::max(std::abs(lo), std::abs(hi))) {
    // One value: a range around it (or [-1, 1] around zero), so that the point sits mid-axis.
    const double pad = lo == 0.0 ? 1.0 : 0.1 * std::abs(lo);
    lo -= pad;
    hi += pad;
  }
  AxisTicks t;
  const double range = nice_number(hi - lo, false);
  t.step = nice_number(range / (target - 1), true);
  // A small allowance, so that a bound equal to a tick up to rounding does not add a step.
  const double eps = 1e-9;
  const double first = std::floor(lo / t.step + eps);
  const double last = std::ceil(hi / t.step - eps);
  t.lo = first * t.step;
  t.hi = last * t.step;
  const auto steps = static_cast<long long>(std::llround(last - first));
  for (long long i = 0; i <= steps; ++i) {
    const double v = (first + static_cast<double>(i)) * t.step;
    t.values.push_back(v == 0.0 ? 0.0 : v); // no -0
  }
  t.decimals = std::max(0, static_cast<int>(-std::floor(std::log10(t.step) + eps)));
  return t;
}

std::string xml_escape(std::string_view text) {
  std::string s;
  s.reserve(text.size());
  for (char c : text) {
    switch (c) {
    case '&':
      s += "&amp;";
      break;
    case '<':
      s += "&lt;";
      break;
    case '>':
      s += "&gt;";
      break;
    case '"':
      s += "&quot;";
      break;
    case '\'':
      s += "&apos;";
      break;
    default:
      s += c;
    }
  }
  return s;
}

std::string svg_parity(const ParityPlot& plot) {
  std::vector<const PlotPoints*> sets;
  for (const PointGroup& g : plot.groups)
    sets.push_back(&g.points);
  const auto range = extent(sets, true, true);
  const auto [lo, hi] =
      range ? padded(range->first, range->second, 0.04) : std::make_pair(0.0, 1.0);
  Frame f;
  f.x = nice_ticks(lo, hi);
  f.y = f.x;
  constexpr double kLeft = 78, kRight = 22, kTop = 40, kBottom = 58;
  const double side =
      std::max(60.0, std::min(plot.width - kLeft - kRight, plot.height - kTop - kBottom));
  f.left = kLeft;
  f.top = kTop;
  f.width = side;
  f.height = side;

  std::string s = open_document(plot.width, plot.height, plot.title);
  s += axes(f, plot.x_label, plot.y_label);
  s += "<g class=\"data\" clip-path=\"url(#plot-area)\">\n";
  // y = x across the whole axis; the band lines y = (1 +- t) x run across it and are clipped.
  s += "<line class=\"identity\" " +
       line_coords(f.px(f.x.lo), f.py(f.x.lo), f.px(f.x.hi), f.py(f.x.hi)) +
       " stroke=\"#444444\" stroke-width=\"1.2\"/>\n";
  const bool band = plot.tolerance && std::isfinite(*plot.tolerance) && *plot.tolerance > 0.0;
  if (band)
    for (double k : {1.0 - *plot.tolerance, 1.0 + *plot.tolerance})
      s += "<line class=\"tolerance\" " +
           line_coords(f.px(f.x.lo), f.py(k * f.x.lo), f.px(f.x.hi), f.py(k * f.x.hi)) +
           " stroke=\"#888888\" stroke-width=\"1\" stroke-dasharray=\"5,3\"/>\n";
  for (std::size_t g = 0; g < plot.groups.size(); ++g) {
    const PointGroup& group = plot.groups[g];
    s += "<g class=\"group\">\n";
    for (std::size_t i = 0; i < group.points.size(); ++i) {
      const auto& p = group.points[i];
      if (!finite(p)) continue;
      s += marker(group.style.value_or(g), f.px(p.first), f.py(p.second), "marker",
                  i < group.labels.size() ? group.labels[i] : std::string());
    }
    s += "</g>\n";
  }
  s += "</g>\n";

  std::vector<LegendEntry> entries;
  for (std::size_t g = 0; g < plot.groups.size(); ++g) {
    std::size_t n = 0;
    for (const auto& p : plot.groups[g].points)
      n += finite(p) ? 1 : 0;
    entries.push_back({plot.groups[g].name + " (" + std::to_string(n) + ")",
                       LegendEntry::Kind::marker, plot.groups[g].style.value_or(g), "", false});
  }
  entries.push_back({"y = x", LegendEntry::Kind::line, 0, "#444444", false});
  if (band)
    entries.push_back({"\u00b1" + fmt_g(100.0 * *plot.tolerance, 3) + " %",
                       LegendEntry::Kind::dashed_line, 0, "#888888", false});
  const auto [lx, ly] = legend_corner(f, entries, sets);
  s += legend(entries, lx, ly);
  return s + "</svg>\n";
}

std::string svg_lines(const LinePlot& plot) {
  std::vector<const PlotPoints*> sets;
  for (const LineSeries& l : plot.series)
    sets.push_back(&l.points);
  const auto xr = extent(sets, true, false);
  const auto yr = extent(sets, false, true);
  Frame f;
  f.x = nice_ticks(xr ? xr->first : 0.0, xr ? xr->second : 1.0, 6);
  const auto [ylo, yhi] = yr ? padded(yr->first, yr->second, 0.03) : std::make_pair(0.0, 1.0);
  f.y = nice_ticks(ylo, yhi, 6);

  std::vector<LegendEntry> entries;
  for (std::size_t i = 0; i < plot.series.size(); ++i) {
    const LineSeries& l = plot.series[i];
    entries.push_back({l.name, l.dashed ? LegendEntry::Kind::dashed_line : LegendEntry::Kind::line,
                       i, colour(i), l.markers});
  }
  constexpr double kLeft = 78, kRight = 22, kTop = 40, kBottom = 58;
  f.left = kLeft;
  f.top = kTop;
  f.width = std::max(60.0, plot.width - kLeft - kRight);
  f.height = std::max(60.0, plot.height - kTop - kBottom);

  std::string s = open_document(plot.width, plot.height, plot.title);
  s += axes(f, plot.x_label, plot.y_label);
  s += "<g class=\"data\" clip-path=\"url(#plot-area)\">\n";
  for (std::size_t i = 0; i < plot.series.size(); ++i) {
    const LineSeries& l = plot.series[i];
    std::string pts;
    for (const auto& p : l.points) {
      if (!finite(p)) continue;
      if (!pts.empty()) pts += ' ';
      pts += num(f.px(p.first)) + "," + num(f.py(p.second));
    }
    s += "<g class=\"series\">\n";
    if (!pts.empty())
      s += "<polyline class=\"line\" points=\"" + pts + "\" fill=\"none\" stroke=\"" + colour(i) +
           "\" stroke-width=\"1.8\"" + (l.dashed ? " stroke-dasharray=\"6,4\"" : "") + "/>\n";
    if (l.markers)
      for (const auto& p : l.points)
        if (finite(p)) s += marker(i, f.px(p.first), f.py(p.second), "marker", "");
    s += "</g>\n";
  }
  s += "</g>\n";
  const auto [lx, ly] = legend_corner(f, entries, sets);
  s += legend(entries, lx, ly);
  return s + "</svg>\n";
}

} // namespace demcal
