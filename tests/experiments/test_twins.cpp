// The synthetic twins bundled in experiments/data (docs/truth.md, "Twins"): every relation the
// seed paper reports (NOTES.md section 1) holds on the bundled data, and every bundled number says
// that it is synthetic and how it is regenerated. The data are those that
// experiments/truth/regenerate.sh writes; this suite reads them and simulates nothing.
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/util/json_input.hpp"

using namespace demcal;
using namespace demcal::experiments;

namespace {

const std::string kSource = DEMCAL_SOURCE_DIR;
const char* kSynthetic = "synthetic twin, not a measurement";

/// Which truth file generates each bundled material and mixing experiment.
const std::map<std::string, std::string> kTruthOf = {
    {"P_5", "dry_twin"},         {"W_6", "dry_twin"},          {"P_32", "wet_twin"},
    {"B_30", "wet_twin"},        {"P_14", "moist_twin"},       {"P_19", "moist_twin"},
    {"dry_P_5_W_6", "dry_twin"}, {"wet_P_32_B_30", "wet_twin"}};

void check_source(const std::string& source, const std::string& name) {
  INFO(source);
  CHECK(source.find(kSynthetic) == 0);
  CHECK(source.find("experiments/truth/" + kTruthOf.at(name) + ".json") != std::string::npos);
  CHECK(source.find("regenerate.sh") != std::string::npos);
}

/// The E_T of every test of a material at one tip speed, in file order.
std::vector<double> flow_energies(const MaterialData& m, double tip_speed) {
  std::vector<double> out;
  for (const Ft4BfeResult& r : m.measurements.ft4_bfe)
    if (r.tip_speed_mm_s == tip_speed) out.push_back(r.E_T_mJ);
  return out;
}

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v)
    s += x;
  return v.empty() ? std::nan("") : s / static_cast<double>(v.size());
}

/// Population relative standard deviation, as the seed's Eq. 21.
double rsd(const std::vector<double>& v) {
  const double m = mean(v);
  double s = 0.0;
  for (double x : v)
    s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size())) / m;
}

struct Colours {
  CielabColour low, high; // the pure powders at low x (A) and high x (B)
};

Colours pure_colours(const MixingExperiment& x) {
  Colours c;
  for (const MixingPowder& p : x.powders) {
    const MaterialFile m = load_material(p.material);
    REQUIRE(m.data.colour.has_value());
    (p.side == "high_x" ? c.high : c.low) = *m.data.colour;
  }
  return c;
}

/// Concentration of powder A in a reading: its projection on the line from B's colour to A's.
/// Chroma would not do: the wet pair's pure chromas are 30.1 and 30.4 (NOTES.md section 5).
double concentration(const LabReading& r, const Colours& c) {
  const double dL = c.low.L - c.high.L, da = c.low.a - c.high.a, db = c.low.b - c.high.b;
  const double t = ((r.L - c.high.L) * dL + (r.a - c.high.a) * da + (r.b - c.high.b) * db) /
                   (dL * dL + da * da + db * db);
  return t;
}

/// Concentrations per stop, points in order.
std::vector<std::vector<double>> concentrations(const MixingExperiment& x) {
  const Colours c = pure_colours(x);
  std::vector<std::vector<double>> out;
  for (const MixingStop& s : x.stops) {
    std::vector<double> row;
    for (const LabReading& r : s.readings)
      row.push_back(concentration(r, c));
    out.push_back(row);
  }
  return out;
}

MixingExperiment baseline_prediction(const std::string& name) {
  const std::string file = kSource + "/experiments/truth/baseline/" + name + ".prediction.json";
  return parse_mixing_experiment(JsonNode::load_file(file), file);
}

} // namespace

TEST_CASE("Every bundled twin number says it is synthetic and how it is regenerated",
          "[unit][twins]") {
  for (const char* name : {"P_5", "W_6", "P_32", "B_30", "P_14", "P_19"}) {
    INFO(name);
    const MaterialFile m = load_material(name);
    REQUIRE(m.data.measurements.bulk_density_kg_m3.has_value());
    check_source(m.data.measurements.bulk_density_kg_m3->source, name);
    for (const Ft4BfeResult& r : m.data.measurements.ft4_bfe)
      check_source(r.source, name);
    // The lab's protocol (docs/truth.md): 8 repeats at 100 mm/s, one test at each other speed.
    CHECK(flow_energies(m.data, 100).size() == 8);
    for (double v : {70.0, 40.0, 10.0})
      CHECK(flow_energies(m.data, v).size() == 1);
  }
  for (const char* name : {"dry_P_5_W_6", "wet_P_32_B_30"}) {
    INFO(name);
    const MixingExperiment x = find_mixing_experiment(name);
    REQUIRE(x.stops.size() >= 2);
    for (const MixingStop& s : x.stops)
      check_source(s.source, name);
  }
}

TEST_CASE("The bundled twins' flow energies show the seed's relations", "[unit][twins]") {
  auto et = [](const char* n, double v) { return mean(flow_energies(load_material(n).data, v)); };
  // E_T(wettest) about 4 x E_T(driest) at 100 mm/s.
  const double ratio = et("P_32", 100) / et("P_5", 100);
  INFO("E_T(P_32) / E_T(P_5) = " << ratio);
  CHECK(ratio >= 3.0);
  CHECK(ratio <= 5.5);
  // Not monotonic in moisture: P_14 above P_19.
  CHECK(et("P_14", 100) > et("P_19", 100));
  // The dry powders' E_T rises markedly as the tip speed falls from 100 to 10 mm/s: by a quarter
  // at least (noise-free, the twins' simulations rise by 41 % for P_5 and 46 % for W_6; a single
  // test at 10 mm/s carries the repeat scatter of 2.5 %, and the bundled P_5 test is 7.6 % below
  // its simulation, a 3-sigma draw). The 100 and 70 mm/s tests differ by less than the scatter,
  // so only 40 and 10 are ordered.
  for (const char* n : {"P_5", "W_6"}) {
    INFO(n << ": E_T at 100, 40, 10 mm/s = " << et(n, 100) << ", " << et(n, 40) << ", "
           << et(n, 10));
    CHECK(et(n, 10) / et(n, 100) >= 1.25);
    CHECK(et(n, 40) > et(n, 100));
    CHECK(et(n, 10) > et(n, 40));
  }
}

TEST_CASE("The bundled dry mixing twin: the calibrated model mixes too slowly, most at the ends",
          "[unit][twins]") {
  // The model the seed calibrated (the 100 mm/s flow energy alone, baseline/) against the twin's
  // readings. Only the dry pair: the wet twin of this version mixes more slowly than its baseline
  // and than the dry pair (its powder-steel adhesion holds powder on the paddles and walls), the
  // opposite of the seed, so its truth is to be redesigned (docs/truth.md, "Twins").
  const MixingExperiment twin = find_mixing_experiment("dry_P_5_W_6");
  const MixingExperiment base = baseline_prediction("dry_baseline");
  REQUIRE(base.stops.size() == twin.stops.size());
  REQUIRE(twin.sampling_points.size() == 8);
  const auto ct = concentrations(twin), cb = concentrations(base);
  // Mixes too slowly: once the mixing is under way (the stops from 15 s on; at 2 and 6 s the two
  // RSDs differ by 0.03, the size of the readings' own scatter), the baseline's concentration
  // RSD over the 8 points is above the twin's.
  std::size_t later = 0;
  for (std::size_t k = 1; k < ct.size(); ++k) {
    if (twin.stops[k].time_s < 15.0) continue;
    ++later;
    INFO("stop at " << twin.stops[k].time_s << " s: RSD baseline " << rsd(cb[k]) << ", twin "
                    << rsd(ct[k]));
    CHECK(rsd(cb[k]) > rsd(ct[k]));
  }
  CHECK(later == 2);
  // More near the end walls than in the centre (seed: agreement improved in the central region,
  // points 3-6, and dead zones formed at both end walls): the baseline's excess unmixedness
  // |c_i - mean c| over the twin's, at the last stop, is positive at the end points 1, 2, 7 and 8
  // and larger there than at the central points.
  const auto unmixed = [](const std::vector<double>& c, std::size_t i) {
    return std::abs(c[i] - mean(c));
  };
  double end = 0.0, centre = 0.0;
  for (std::size_t i = 0; i < 8; ++i) {
    const double excess = unmixed(cb.back(), i) - unmixed(ct.back(), i);
    (i >= 2 && i <= 5 ? centre : end) += excess / 4.0;
  }
  INFO("at " << twin.stops.back().time_s << " s the baseline's excess unmixedness: end points "
             << end << ", central " << centre);
  CHECK(end > 0.0);
  CHECK(end > centre);
}
