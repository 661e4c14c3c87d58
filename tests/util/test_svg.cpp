// The SVG writers of util/svg.hpp: well-formed standalone documents (balanced tags, quoted
// attributes, escaped text, a viewBox), one marker per finite point, nice ticks on known ranges.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <regex>
#include <string>
#include <vector>

#include "demcal/util/svg.hpp"

using demcal::AxisTicks;
using demcal::LinePlot;
using demcal::LineSeries;
using demcal::nice_number;
using demcal::nice_ticks;
using demcal::ParityPlot;
using demcal::PointGroup;

namespace {

/// An empty string when `doc` is well-formed XML as far as these writers go (declaration, nested
/// elements with quoted attributes, entity references in text); otherwise what is wrong.
std::string xml_problem(const std::string& doc) {
  std::vector<std::string> open;
  std::size_t i = 0;
  bool root_seen = false;
  while (i < doc.size()) {
    const std::size_t lt = doc.find('<', i);
    const std::string text = doc.substr(i, lt == std::string::npos ? std::string::npos : lt - i);
    for (std::size_t a = text.find('&'); a != std::string::npos; a = text.find('&', a + 1)) {
      static const std::regex entity("^&(amp|lt|gt|quot|apos|#[0-9]+);");
      if (!std::regex_search(text.substr(a), entity)) return "bare & in text: " + text;
    }
    if (text.find('>') != std::string::npos) return "bare > in text: " + text;
    if (lt == std::string::npos) break;
    if (doc.compare(lt, 5, "<?xml") == 0) {
      if (lt != 0) return "XML declaration not at the start";
      i = doc.find("?>", lt) + 2;
      continue;
    }
    const std::size_t gt = doc.find('>', lt);
    if (gt == std::string::npos) return "unterminated tag";
    const std::string tag = doc.substr(lt + 1, gt - lt - 1);
    if (tag.find('<') != std::string::npos) return "< inside a tag: " + tag;
    if (std::count(tag.begin(), tag.end(), '"') % 2 != 0) return "unbalanced quotes: " + tag;
    if (tag.empty()) return "empty tag";
    if (tag[0] == '/') {
      const std::string name = tag.substr(1);
      if (open.empty() || open.back() != name)
        return "closing </" + name + "> does not match <" + (open.empty() ? "" : open.back()) + ">";
      open.pop_back();
    } else {
      const std::string name = tag.substr(0, tag.find_first_of(" \n/"));
      if (open.empty()) {
        if (root_seen) return "a second root element <" + name + ">";
        root_seen = true;
        if (name != "svg") return "root element is <" + name + ">, not <svg>";
      }
      if (tag.back() != '/') open.push_back(name);
    }
    i = gt + 1;
  }
  if (!open.empty()) return "unclosed <" + open.back() + ">";
  if (!root_seen) return "no root element";
  return "";
}

std::size_t occurrences(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1))
    ++n;
  return n;
}

double attribute(const std::string& element, const std::string& name) {
  const std::regex re(" " + name + "=\"([-0-9.]+)\"");
  std::smatch m;
  REQUIRE(std::regex_search(element, m, re));
  return std::stod(m[1].str());
}

/// Every `<circle class="marker" .../>` element of the document, in order.
std::vector<std::string> circles(const std::string& doc) {
  std::vector<std::string> out;
  const std::string open = "<circle class=\"marker\"";
  for (std::size_t at = doc.find(open); at != std::string::npos; at = doc.find(open, at + 1))
    out.push_back(doc.substr(at, doc.find('>', at) - at + 1));
  return out;
}

ParityPlot three_groups() {
  ParityPlot p;
  p.title = "E_T: linear surrogate";
  p.groups = {{"design", {{100, 101}, {110, 108}, {120, 121}}, {}, {}},
              {"refinement", {{105, 104}, {115, 116}}, {}, {}},
              {"verification", {{112, 113}}, {}, {}}};
  return p;
}

} // namespace

TEST_CASE("nice numbers are 1, 2 or 5 times a power of ten", "[util][svg]") {
  CHECK(nice_number(25.0, true) == Approx(20.0));
  CHECK(nice_number(0.6, false) == Approx(1.0));
  CHECK(nice_number(15.9, false) == Approx(20.0));
  CHECK(nice_number(1000.0, false) == Approx(1000.0));
  CHECK(nice_number(0.0032, true) == Approx(0.005));
  CHECK(nice_number(7.5, true) == Approx(10.0));
  CHECK(nice_number(1.4, true) == Approx(1.0));
}

TEST_CASE("axis ticks are nice steps covering the range", "[util][svg]") {
  auto check = [](double lo, double hi, double step, std::vector<double> values, int decimals) {
    INFO("range [" << lo << ", " << hi << "]");
    const AxisTicks t = nice_ticks(lo, hi);
    CHECK(t.step == Approx(step));
    REQUIRE(t.values.size() == values.size());
    for (std::size_t i = 0; i < values.size(); ++i)
      CHECK(t.values[i] == Approx(values[i]).margin(1e-12));
    CHECK(t.lo == Approx(values.front()).margin(1e-12));
    CHECK(t.hi == Approx(values.back()).margin(1e-12));
    CHECK(t.decimals == decimals);
  };
  check(0, 100, 20, {0, 20, 40, 60, 80, 100}, 0);
  check(0.3, 0.9, 0.2, {0.2, 0.4, 0.6, 0.8, 1.0}, 1);
  check(-3.7, 12.2, 5, {-5, 0, 5, 10, 15}, 0);
  check(120, 135, 5, {120, 125, 130, 135}, 0);
  check(0.0012, 0.0047, 0.001, {0.001, 0.002, 0.003, 0.004, 0.005}, 3);
  // Reversed bounds are the same axis; a single value gets a range around it.
  check(100, 0, 20, {0, 20, 40, 60, 80, 100}, 0);
  const AxisTicks one = nice_ticks(5, 5);
  CHECK(one.lo < 5.0);
  CHECK(one.hi > 5.0);
  CHECK(one.values.size() >= 2);
  // No negative zero in the values.
  for (double v : nice_ticks(-1, 1).values)
    CHECK_FALSE((std::signbit(v) && v == 0.0));
}

TEST_CASE("a parity plot is a well-formed SVG with one marker per point", "[util][svg]") {
  ParityPlot p = three_groups();
  p.tolerance = 0.03;
  const std::string svg = svg_parity(p);
  INFO(svg);
  CHECK(xml_problem(svg) == "");
  CHECK_THAT(svg, Catch::Contains("xmlns=\"http://www.w3.org/2000/svg\"") &&
                      Catch::Contains("version=\"1.1\"") &&
                      Catch::Contains("viewBox=\"0 0 520 520\""));
  CHECK(occurrences(svg, "class=\"marker\"") == 6);
  // Groups are told apart by shape: circles, squares, then triangles.
  CHECK(occurrences(svg, "<circle class=\"marker\"") == 3);
  CHECK(occurrences(svg, "<rect class=\"marker\"") == 2);
  CHECK(occurrences(svg, "<polygon class=\"marker\"") == 1);
  CHECK(occurrences(svg, "class=\"legend-marker\"") == 3);
  CHECK(occurrences(svg, "class=\"identity\"") == 1);
  CHECK(occurrences(svg, "class=\"tolerance\"") == 2);
  CHECK_THAT(svg, Catch::Contains(">design (3)<") && Catch::Contains(">refinement (2)<") &&
                      Catch::Contains(">verification (1)<") && Catch::Contains(">y = x<"));
  CHECK_THAT(svg,
             Catch::Contains(">simulated<") && Catch::Contains(">predicted by the surrogate<"));
  // Ticks at nice values around 100..121.
  CHECK_THAT(svg, Catch::Contains(">100<") && Catch::Contains(">110<") && Catch::Contains(">120<"));

  p.tolerance.reset();
  CHECK(occurrences(svg_parity(p), "class=\"tolerance\"") == 0);
}

TEST_CASE("parity markers of equal coordinates lie on the identity line", "[util][svg]") {
  ParityPlot p;
  p.groups = {{"design", {{1, 1}, {2.5, 2.5}, {7, 7}}, {}, {}}};
  const auto c = circles(svg_parity(p));
  REQUIRE(c.size() == 3);
  // The plot area is square with a shared range: y = x runs corner to corner, so cx + cy is the
  // same for every point on it.
  const double sum = attribute(c[0], "cx") + attribute(c[0], "cy");
  for (const std::string& e : c)
    CHECK(attribute(e, "cx") + attribute(e, "cy") == Approx(sum).margin(0.02));
  CHECK(attribute(c[2], "cx") > attribute(c[1], "cx"));
  CHECK(attribute(c[2], "cy") < attribute(c[1], "cy"));
}

TEST_CASE("a fixed style keeps a group's marker whatever its position", "[util][svg]") {
  ParityPlot p;
  p.groups = {{"verification", {{1, 1}, {2, 2}}, {}, std::size_t{2}}};
  const std::string svg = svg_parity(p);
  CHECK(xml_problem(svg) == "");
  CHECK(occurrences(svg, "<polygon class=\"marker\"") == 2);
  CHECK(occurrences(svg, "<polygon class=\"legend-marker\"") == 1);
  CHECK(occurrences(svg, "<circle class=\"marker\"") == 0);
}

TEST_CASE("non-finite points are not drawn and not counted", "[util][svg]") {
  ParityPlot p;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  p.groups = {{"design", {{1, 1}, {2, nan}, {std::numeric_limits<double>::infinity(), 3}}, {}, {}}};
  const std::string svg = svg_parity(p);
  CHECK(xml_problem(svg) == "");
  CHECK(occurrences(svg, "class=\"marker\"") == 1);
  CHECK_THAT(svg, Catch::Contains(">design (1)<"));
  CHECK_THAT(svg, !Catch::Contains("nan") && !Catch::Contains("inf"));
}

TEST_CASE("text is escaped in titles, labels, legends and tooltips", "[util][svg]") {
  ParityPlot p;
  p.title = "E_c <z> & \"quoted\" 'single'";
  p.x_label = "a < b";
  p.y_label = "c > d & e";
  p.groups = {{"<group>", {{1, 2}}, {"run 1 & \"more\""}, {}}};
  const std::string svg = svg_parity(p);
  INFO(svg);
  CHECK(xml_problem(svg) == "");
  CHECK_THAT(svg, Catch::Contains("E_c &lt;z&gt; &amp; &quot;quoted&quot; &apos;single&apos;"));
  CHECK_THAT(svg, Catch::Contains(">a &lt; b<") && Catch::Contains(">c &gt; d &amp; e<"));
  CHECK_THAT(svg, Catch::Contains("&lt;group&gt; (1)"));
  CHECK_THAT(svg, Catch::Contains("<title>run 1 &amp; &quot;more&quot;</title></circle>"));
  CHECK(demcal::xml_escape("<&>\"'") == "&lt;&amp;&gt;&quot;&apos;");
}

TEST_CASE("an empty parity plot is still a well-formed document", "[util][svg]") {
  const std::string svg = svg_parity(ParityPlot{});
  CHECK(xml_problem(svg) == "");
  CHECK(occurrences(svg, "class=\"marker\"") == 0);
  CHECK(occurrences(svg, "class=\"identity\"") == 1);
}

TEST_CASE("a line plot draws one polyline per series and its markers", "[util][svg]") {
  LinePlot p;
  p.title = "E_c(z): measured and calibrated";
  p.x_label = "blade height z [mm]";
  p.y_label = "E_c [mJ]";
  p.series = {LineSeries{"measured", {{0, 0}, {10, 20}, {20, 45}, {30, 80}}, true, false},
              LineSeries{"calibrated", {{0, 0}, {15, 33}, {30, 78}}, false, true}};
  const std::string svg = svg_lines(p);
  INFO(svg);
  CHECK(xml_problem(svg) == "");
  CHECK_THAT(svg, Catch::Contains("viewBox=\"0 0 680 440\""));
  CHECK(occurrences(svg, "<polyline class=\"line\"") == 2);
  CHECK(occurrences(svg, "class=\"marker\"") == 4);
  CHECK(occurrences(svg, "stroke-dasharray=\"6,4\"") == 1);
  CHECK_THAT(svg, Catch::Contains(">measured<") && Catch::Contains(">calibrated<"));
  CHECK_THAT(svg, Catch::Contains(">blade height z [mm]<") && Catch::Contains(">E_c [mJ]<"));
  // A polyline has one coordinate pair per point.
  const std::size_t at = svg.find("<polyline class=\"line\" points=\"");
  const std::size_t from = svg.find('"', svg.find("points=", at)) + 1;
  const std::string pts = svg.substr(from, svg.find('"', from) - from);
  CHECK(occurrences(pts, ",") == 4);
  CHECK(xml_problem(svg_lines(LinePlot{})) == "");
}
