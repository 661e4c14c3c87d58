// Measured datasets (experiments/dataset.hpp, docs/datasets.md): the bundled material and mixing
// files, schema validation errors that name the file and the JSON path, directories of files,
// the FT4 targets calibrate takes from them, and the provenance of every number.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/ft4_calibration.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "temp_dir.hpp"

using namespace demcal;
using namespace demcal::experiments;
using nlohmann::json;

namespace {

const std::string kSource = DEMCAL_SOURCE_DIR;
const char* kTwin = "synthetic twin, not a measurement";

/// A minimal valid versioned material data file, edited per case.
json material_doc() {
  return json::parse(R"({
    "format": "demcal-material", "schema_version": 1, "name": "P_32", "source": "test",
    "facts": {"colour": {"value": "pink", "source": "seed"},
              "colour_cielab": {"L": 60, "a": 30, "b": -3, "source": "estimate"}},
    "measurements": {
      "ft4_bfe": [{"test": 1, "tip_speed_mm_s": 100, "repeat": 1, "E_T_mJ": 1000,
                   "Ec_curve": [[10, 100], [20, 300]], "source": "lab A"},
                  {"test": 2, "tip_speed_mm_s": 100, "repeat": 2, "E_T_mJ": 1100, "source": "lab A"},
                  {"test": 3, "tip_speed_mm_s": 40, "repeat": 1, "E_T_mJ": 1300, "source": "lab A"}],
      "bulk_density_kg_m3": {"value": 700, "source": "lab B"}}})");
}

/// A minimal valid mixing file with two points and one stop.
json mixing_doc() {
  return json::parse(R"({
    "format": "demcal-mixing", "schema_version": 1, "name": "m", "source": "test", "mixer": "MLH12",
    "powders": [{"material": "P_32", "mass_g": 600, "side": "low_x", "source": "s"},
                {"material": "B_30", "mass_g": 600, "side": "high_x", "source": "s"}],
    "fill_level_percent": {"value": 16, "source": "s"},
    "shaft_speed_rpm": {"value": 40, "source": "s"},
    "sampling_points": {"frame": "mm", "source": "s",
                        "points": [{"point": 1, "position_mm": [20, 0, -60]},
                                   {"point": 2, "position_mm": [330, 0, -60]}]},
    "stops": [{"time_s": 0, "source": "s", "readings": [{"point": 2, "L": 52, "a": -5, "b": -30},
                                                        {"point": 1, "L": 60, "a": 30, "b": -3}]}]})");
}

std::string material_error(const json& doc) {
  try {
    parse_material_data(doc, "bad.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "accepted";
}

std::string mixing_error(const json& doc) {
  try {
    parse_mixing_experiment(doc, "bad.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "accepted";
}

void write(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

} // namespace

TEST_CASE("The six bundled materials follow schema 1 with sourced colours and targets",
          "[unit][dataset]") {
  for (const char* name : {"P_5", "P_14", "P_19", "P_32", "B_30", "W_6"}) {
    INFO(name);
    const MaterialFile m = load_material(name);
    CHECK(m.data.versioned);
    CHECK(m.data.schema_version == kDatasetSchemaVersion);
    CHECK(m.json.at("format") == "demcal-material");
    REQUIRE(m.data.colour.has_value());
    CHECK(m.data.colour->source.find("demcal estimate, not a measurement") == 0);
    // The key the mixer's measurement model reads.
    CHECK(m.json.at("facts").at("colour_cielab").at("L").get<double>() == m.data.colour->L);
    REQUIRE(m.data.has_measurements);
    REQUIRE(!m.data.measurements.ft4_bfe.empty());
    REQUIRE(m.data.measurements.bulk_density_kg_m3.has_value());
    CHECK(m.data.measurements.bulk_density_kg_m3->source.find(kTwin) == 0);
    for (const Ft4BfeResult& r : m.data.measurements.ft4_bfe)
      CHECK(r.source.find(kTwin) == 0);
    // calibrate's target: the mean of the 8 repeats at 100 mm/s (the synthetic twins',
    // docs/truth.md).
    const Ft4Measurements t = ft4_targets(m.data);
    CHECK(t.repeats == 8);
    double sum = 0.0;
    for (const Ft4BfeResult& r : m.data.measurements.ft4_bfe)
      if (r.tip_speed_mm_s == 100.0) sum += r.E_T_mJ;
    CHECK(t.E_T_mJ == Approx(sum / 8.0).epsilon(1e-12));
    CHECK(t.has_bulk_density);
    CHECK(t.bulk_density == m.data.measurements.bulk_density_kg_m3->value);
  }
  // The relations among the bundled numbers are the twins' test (test_twins.cpp).
}

TEST_CASE("The unversioned micro target still loads", "[unit][dataset]") {
  const Dataset d = load_dataset(kSource + "/tests/experiments/data/P_32_micro_target.json");
  REQUIRE(d.materials.size() == 1);
  CHECK(!d.materials[0].versioned);
  const Ft4Measurements t = ft4_targets(d.material("P_32"));
  CHECK(t.E_T_mJ == 3846.8);
  CHECK(t.bulk_density == 1065.7);
  CHECK(t.bulk_density_source == "simulated: the same run's split bed");
}

TEST_CASE("Material schema errors name the file and the JSON path", "[unit][dataset]") {
  CHECK(material_error(material_doc()) == "accepted");
  auto edited = [](auto edit) {
    json d = material_doc();
    edit(d);
    return material_error(d);
  };
  using Catch::Contains;
  CHECK_THAT(edited([](json& d) { d["format"] = "demcal-widget"; }), Contains("bad.json: /format"));
  CHECK_THAT(edited([](json& d) { d["schema_version"] = 2; }),
             Contains("bad.json: /schema_version: schema version 2 is newer"));
  CHECK_THAT(edited([](json& d) { d.erase("schema_version"); }),
             Contains("missing required key \"schema_version\""));
  CHECK_THAT(edited([](json& d) { d["colour_lab"] = 1; }), Contains("/colour_lab: unknown key"));
  CHECK_THAT(edited([](json& d) { d["name"] = "P 32"; }), Contains("/name"));
  CHECK_THAT(edited([](json& d) { d["facts"]["colour_cielab"]["L"] = 120; }),
             Contains("/facts/colour_cielab/L: value 120 out of range; allowed: [0, 100]"));
  CHECK_THAT(edited([](json& d) { d["facts"]["colour_cielab"].erase("source"); }),
             Contains("/facts/colour_cielab: missing required key \"source\""));
  CHECK_THAT(edited([](json& d) { d["facts"]["colour"]["source"] = " "; }),
             Contains("/facts/colour/source: empty \"source\""));
  CHECK_THAT(edited([](json& d) { d["measurements"]["ft4_bfe"][1]["E_T_mJ"] = -5; }),
             Contains("bad.json: /measurements/ft4_bfe/1/E_T_mJ: value -5 out of range"));
  CHECK_THAT(edited([](json& d) { d["measurements"]["ft4_bfe"][0]["E_T_mJ"] = "1000"; }),
             Contains("/measurements/ft4_bfe/0/E_T_mJ: expected a number"));
  CHECK_THAT(edited([](json& d) { d["measurements"]["ft4_bfe"][2].erase("source"); }),
             Contains("/measurements/ft4_bfe/2: missing required key \"source\""));
  CHECK_THAT(edited([](json& d) { d["measurements"]["ft4_bfe"][1]["repeat"] = 1; }),
             Contains("/measurements/ft4_bfe/1/repeat: repeat 1 at 100 mm/s appears twice (also "
                      "/measurements/ft4_bfe/0)"));
  CHECK_THAT(edited([](json& d) { d["measurements"]["ft4_bfe"][2]["test"] = 1; }),
             Contains("/measurements/ft4_bfe/2/test: test 1 appears twice"));
  CHECK_THAT(edited([](json& d) { d["measurements"]["ft4_bfe"][0]["Ec_curve"][1][0] = 5; }),
             Contains("/measurements/ft4_bfe/0/Ec_curve/1/0: depth 5 mm is not below"));
  CHECK_THAT(edited([](json& d) { d["measurements"]["ft4_bfe"][0]["cv_percent"] = 150; }),
             Contains("/measurements/ft4_bfe/0/cv_percent"));
  CHECK_THAT(edited([](json& d) { d["measurements"]["ft4_bfe"][0]["tip_speed_mm_s"] = 0; }),
             Contains("/measurements/ft4_bfe/0/tip_speed_mm_s"));
  CHECK_THAT(edited([](json& d) { d["measurements"]["bulk_density_kg_m3"].erase("source"); }),
             Contains("/measurements/bulk_density_kg_m3: missing required key \"source\""));
  CHECK_THAT(edited([](json& d) { d["measurements"]["bulk_density"] = 700; }),
             Contains("/measurements/bulk_density: unknown key"));
}

TEST_CASE("Mixing schema errors name the file and the JSON path", "[unit][dataset]") {
  CHECK(mixing_error(mixing_doc()) == "accepted");
  auto edited = [](auto edit) {
    json d = mixing_doc();
    edit(d);
    return mixing_error(d);
  };
  using Catch::Contains;
  CHECK_THAT(edited([](json& d) { d["powders"].erase(1); }),
             Contains("bad.json: /powders: a mixing experiment mixes two powders, got 1"));
  CHECK_THAT(edited([](json& d) { d["powders"][1]["material"] = "P_32"; }),
             Contains("/powders/1/material: the two powders are the same material"));
  CHECK_THAT(edited([](json& d) { d["powders"][1]["side"] = "low_x"; }),
             Contains("/powders/1/side"));
  CHECK_THAT(edited([](json& d) { d["powders"][0]["mass_g"] = 0; }),
             Contains("/powders/0/mass_g: value 0 out of range"));
  CHECK_THAT(edited([](json& d) { d["fill_level_percent"]["value"] = 120; }),
             Contains("/fill_level_percent/value"));
  CHECK_THAT(edited([](json& d) { d["shaft_speed_rpm"].erase("source"); }),
             Contains("/shaft_speed_rpm: missing required key \"source\""));
  CHECK_THAT(edited([](json& d) { d["sampling_points"]["points"][1]["point"] = 3; }),
             Contains("/sampling_points/points/1/point: sampling points are numbered"));
  CHECK_THAT(edited([](json& d) { d["stops"][0]["readings"].erase(0); }),
             Contains("/stops/0/readings: no reading at point(s) 2"));
  CHECK_THAT(edited([](json& d) { d["stops"][0]["readings"][1]["point"] = 2; }),
             Contains("/stops/0/readings/1/point: a second reading at point 2"));
  CHECK_THAT(edited([](json& d) { d["stops"][0]["readings"][0]["point"] = 9; }),
             Contains("/stops/0/readings/0/point: value 9 out of range; allowed: [1, 2]"));
  CHECK_THAT(edited([](json& d) { d["stops"][0]["readings"][0]["a"] = 300; }),
             Contains("/stops/0/readings/0/a"));
  CHECK_THAT(edited([](json& d) { d["stops"][0]["readingz"] = json::array(); }),
             Contains("/stops/0/readingz: unknown key"));
  CHECK_THAT(edited([](json& d) { d["stops"].push_back(d["stops"][0]); }),
             Contains("/stops/1/time_s: stop at 0 s is not after the previous stop"));
  CHECK_THAT(edited([](json& d) { d.erase("stops"); }), Contains("\"stops\""));
  CHECK_THAT(edited([](json& d) { d.erase("format"); }), Contains("\"format\""));
  json no_stops = mixing_doc();
  no_stops.erase("stops");
  CHECK_NOTHROW(parse_mixing_experiment(no_stops, "template.json", false));
  // Readings are kept in point order whatever order the file lists them in.
  const MixingExperiment x = parse_mixing_experiment(mixing_doc(), "m.json");
  CHECK(x.stops[0].readings[0].point == 1);
  CHECK(x.stops[0].readings[1].L == 52.0);
}

TEST_CASE("The bundled data directory loads as one dataset", "[unit][dataset]") {
  const Dataset d = load_dataset(data_directory());
  CHECK(d.materials.size() == 6);
  REQUIRE(d.mixing.size() == 2);
  CHECK(d.material("B_30").name == "B_30");
  CHECK_THROWS_WITH(d.material("P_99"), Catch::Contains("no material file named P_99"));
  const MixingExperiment& wet = d.mixing_experiment("wet_P_32_B_30");
  CHECK(wet.powders[0].material == "P_32");
  CHECK(wet.powders[0].mass_g == 600.0);
  CHECK(wet.sampling_points.size() == 8);
  CHECK(wet.stops.front().source.find(kTwin) == 0);
  // The first stop is the segregated fill: the pure powders' colours at the two ends, within
  // the twin's colorimeter noise (0.3 per channel) and scoop scatter (docs/truth.md).
  const CielabColour pink = *d.material("P_32").colour;
  CHECK(wet.stops.front().readings.front().a == Approx(pink.a).margin(2.0));
  CHECK(find_mixing_experiment("dry_P_5_W_6").powders[1].material == "W_6");
  CHECK_THROWS_WITH(find_mixing_experiment("nowhere"), Catch::Contains("bundled: dry_P_5_W_6"));
}

TEST_CASE("A dataset directory refuses ambiguous and broken files", "[unit][dataset]") {
  demcal::testing::TempDir dir;
  write(dir.file("a.json"), material_doc().dump());
  write(dir.file("m.json"), mixing_doc().dump());
  const Dataset ok = load_dataset(dir.path().string());
  CHECK(ok.materials.size() == 1);
  CHECK(ok.mixing.size() == 1);
  CHECK(ft4_targets(ok.material("P_32")).repeats == 2);
  std::filesystem::create_directories(dir.path() / "sub");
  write((dir.path() / "sub" / "b.json").string(), material_doc().dump());
  CHECK_THROWS_WITH(load_dataset(dir.path().string()).material("P_32"),
                    Catch::Contains("is in several files"));
  json broken = mixing_doc();
  broken["stops"][0]["readings"][0]["L"] = -1;
  write((dir.path() / "sub" / "b.json").string(), broken.dump());
  CHECK_THROWS_WITH(load_dataset(dir.path().string()),
                    Catch::Contains("b.json: /stops/0/readings/0/L"));
  write((dir.path() / "sub" / "b.json").string(), R"({"format": "demcal-parameters"})");
  CHECK_THROWS_WITH(load_dataset(dir.path().string()),
                    Catch::Contains("/format: unknown dataset format"));
  demcal::testing::TempDir empty;
  CHECK_THROWS_WITH(load_dataset(empty.path().string()), Catch::Contains("no dataset files"));
  CHECK_THROWS_WITH(load_dataset(empty.file("none.json")), Catch::Contains("cannot open"));
  // A single file for another material is refused by name.
  json b30 = material_doc();
  b30["name"] = "B_30";
  write(empty.file("b30.json"), b30.dump());
  CHECK_THROWS_WITH(load_dataset(empty.file("b30.json")).material("P_32"),
                    Catch::Contains("/name is \"B_30\", but the data is wanted for P_32"));
}

TEST_CASE("FT4 targets: mean and CV of the repeats at the tip speed with their sources",
          "[unit][dataset]") {
  const Ft4Measurements t = ft4_targets(parse_material_data(material_doc(), "d.json"));
  CHECK(t.repeats == 2);
  CHECK(t.E_T_mJ == Approx(1050.0));
  CHECK(!t.E_T_cv_stated);
  CHECK(t.E_T_cv == Approx(std::sqrt(5000.0) / 1050.0));
  CHECK(t.Ec.size() == 2);
  CHECK(t.bulk_density_source == "lab B");
  json stated = material_doc();
  stated["measurements"]["ft4_bfe"][1]["cv_percent"] = 3.5;
  const Ft4Measurements s = ft4_targets(parse_material_data(stated, "d.json"));
  CHECK(s.E_T_cv_stated);
  CHECK(s.E_T_cv == Approx(0.035));
  const Ft4Measurements slow = ft4_targets(parse_material_data(material_doc(), "d.json"), 40.0);
  CHECK(slow.E_T_mJ == 1300.0);
  CHECK_THROWS_WITH(ft4_targets(parse_material_data(material_doc(), "d.json"), 10.0),
                    Catch::Contains("d.json: /measurements/ft4_bfe: no E_T measured at 10 mm/s"));
  json none = material_doc();
  none.erase("measurements");
  CHECK_THROWS_WITH(ft4_targets(parse_material_data(none, "d.json")),
                    Catch::Contains("no \"measurements\""));
  // Without a repeat index the repeats are numbered in file order.
  json unnumbered = material_doc();
  for (json& e : unnumbered["measurements"]["ft4_bfe"])
    e.erase("repeat");
  const MaterialData u = parse_material_data(unnumbered, "d.json");
  CHECK(u.measurements.ft4_bfe[1].repeat == 2);
  CHECK(u.measurements.ft4_bfe[2].repeat == 1);
}

TEST_CASE("Provenance names the source of every number", "[unit][dataset]") {
  const MaterialFile m = load_material("P_32");
  const std::vector<std::string> lines = provenance_lines(m.data);
  auto has = [&](const std::string& text) {
    for (const std::string& l : lines)
      if (l.find(text) != std::string::npos) return true;
    return false;
  };
  CHECK(has("moisture_content_wet_basis_percent = 32: Pantaleev"));
  CHECK(has("colour L* = 60, a* = 30, b* = -3: demcal estimate"));
  // Every number with its source: the bundled twins' first test and bulk density.
  const Ft4BfeResult& first = m.data.measurements.ft4_bfe.front();
  const std::string first_line =
      "FT4 BFE test 1 at 100 mm/s, repeat 1: E_T = " + fmt_g(first.E_T_mJ, 10) +
      " mJ, CV of the repeats ";
  CHECK(has(first_line));
  CHECK(has("E_c(z) at " + std::to_string(first.Ec_curve.size()) + " depths: " + first.source));
  CHECK(has("split-bed bulk density = " + fmt_g(m.data.measurements.bulk_density_kg_m3->value, 10) +
            " kg/m^3: " + kTwin));
  const std::vector<std::string> cal = provenance(m, ft4_targets(m.data));
  REQUIRE(cal.size() >= 4);
  CHECK(cal[0].find("schema version 1") != std::string::npos);
  CHECK(cal[2].find("repeat 1 (test 1): E_T = " + fmt_g(first.E_T_mJ, 10) + " mJ") !=
        std::string::npos);
  CHECK(cal[2].find(kTwin) != std::string::npos);
  const MixingExperiment wet = find_mixing_experiment("wet_P_32_B_30");
  const std::vector<std::string> mix = provenance_lines(wet);
  CHECK(mix.size() == 2 + 4 + wet.stops.size());
  CHECK(mix[3].find("shaft speed = 40 rpm: example value, not a measurement") == 0);
}
