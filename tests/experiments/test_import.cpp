// CSV import and export of measured datasets (experiments/import.hpp): CSV cells, the FT4 export
// in both layouts with column mapping and unit conversion, every kind of malformed row reported
// with its line number, and the round trip export -> import of every bundled dataset file.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/import.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/util/error.hpp"

using namespace demcal;
using namespace demcal::experiments;
using Catch::Contains;
using nlohmann::json;

namespace {

Ft4CsvImport ft4(const std::string& text, const CsvImportOptions& options = {}) {
  return import_ft4_csv(parse_csv(text, "f.csv"), options);
}

std::string ft4_error(const std::string& text, const CsvImportOptions& options = {}) {
  try {
    ft4(text, options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "accepted";
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line))
    out.push_back(line);
  return out;
}

std::string join_lines(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines)
    out += l + "\n";
  return out;
}

} // namespace

TEST_CASE("CSV cells with quotes commas and line breaks keep their line numbers",
          "[unit][import]") {
  const CsvTable t = parse_csv("\xEF\xBB\xBF"
                               "a, b ,c\r\n1,\"x, y\",\"say \"\"hi\"\"\"\r\n,,\r\n"
                               "2,\"two\nlines\",3\n4,5,6",
                               "t.csv");
  CHECK(t.header == std::vector<std::string>{"a", "b", "c"});
  REQUIRE(t.rows.size() == 3);
  CHECK(t.rows[0] == std::vector<std::string>{"1", "x, y", "say \"hi\""});
  CHECK(t.rows[1][1] == "two\nlines");
  CHECK(t.lines == std::vector<long>{2, 4, 6});
  for (const std::string cell : {"plain", "a,b", "say \"hi\"", "two\nlines", " padded", ""}) {
    const CsvTable back = parse_csv("h\n" + csv_field(cell) + ",x\n", "r.csv");
    REQUIRE(back.rows.size() == 1u);
    CHECK(back.rows[0][0] == cell);
  }
  CHECK_THROWS_WITH(parse_csv("a\n\"open\n", "q.csv"),
                    Contains("q.csv: line 2: a quoted cell is never closed"));
  CHECK_THROWS_WITH(parse_csv("\n\n", "e.csv"), Contains("e.csv: empty CSV file"));
}

TEST_CASE("FT4 CSV with one row per test maps columns and converts units", "[unit][import]") {
  const std::string csv = "Test No,Tip Speed (m/s),Total Energy (J),CV (%),CBD (g/ml),Operator\n"
                          "1,0.1,1.5,2.5,0.7,anna\n"
                          "2,0.1,1.6,,0.72,anna\n"
                          "3,0.04,1.9,,,anna\n";
  const Ft4CsvImport imp = ft4(csv);
  CHECK(!imp.curves);
  CHECK(imp.rows == 3);
  CHECK(imp.ignored_columns == std::vector<std::string>{"Operator"});
  const auto& t = imp.measurements.ft4_bfe;
  REQUIRE(t.size() == 3);
  CHECK(*t[0].test == 1);
  CHECK(t[0].tip_speed_mm_s == Approx(100.0));
  CHECK(t[2].tip_speed_mm_s == Approx(40.0));
  CHECK(t[0].E_T_mJ == Approx(1500.0));
  CHECK(t[1].E_T_mJ == Approx(1600.0));
  CHECK(t[0].repeat == 1);
  CHECK(t[1].repeat == 2);
  CHECK(t[2].repeat == 1);
  CHECK(*t[0].cv_percent == 2.5);
  CHECK(!t[1].cv_percent);
  CHECK(t[1].source == "f.csv, line 3 (demcal import ft4)");
  // Two tests' conditioned bulk densities: the dataset's one split-bed value is their mean.
  REQUIRE(imp.measurements.bulk_density_kg_m3);
  CHECK(imp.measurements.bulk_density_kg_m3->value == Approx(710.0));
  CHECK_THAT(imp.measurements.bulk_density_kg_m3->source,
             Contains("mean of 2 values (f.csv, lines 2, 3)"));

  CsvImportOptions o;
  o.columns = parse_column_map("E_T=Energie, tip_speed=Geschwindigkeit [mm/s]", ft4_csv_fields());
  o.source = "lab X, 2026-05-04";
  const Ft4CsvImport mapped = ft4("Geschwindigkeit,Energie (mJ),E_T (mJ)\n100,1234,1\n", o);
  CHECK(mapped.measurements.ft4_bfe[0].E_T_mJ == 1234.0);
  CHECK(mapped.measurements.ft4_bfe[0].tip_speed_mm_s == 100.0);
  CHECK(mapped.measurements.ft4_bfe[0].source == "lab X, 2026-05-04");
  CHECK(mapped.ignored_columns == std::vector<std::string>{"E_T (mJ)"});
  CHECK_THROWS_WITH(parse_column_map("energy=E", ft4_csv_fields()),
                    Contains("unknown field \"energy\" (fields: test, tip_speed"));
  CHECK_THROWS_WITH(parse_column_map("E_T", ft4_csv_fields()), Contains("not FIELD=HEADER"));
  CHECK_THAT(ft4_error("speed,E_T\n100,1\n", o),
             Contains("f.csv: line 1: no column \"Geschwindigkeit [mm/s]\" (--columns "
                      "tip_speed=Geschwindigkeit [mm/s]); the header has: \"speed\", \"E_T\""));
}

TEST_CASE("FT4 depth-resolved curves of E_c or of force and torque", "[unit][import]") {
  const Ft4CsvImport ec = ft4("test,tip_speed (mm/s),depth (mm),Ec (mJ)\n"
                              "1,100,10,50\n1,100,20,150\n1,100,70,900\n"
                              "2,100,10,60\n2,100,70,950\n");
  CHECK(ec.curves);
  REQUIRE(ec.measurements.ft4_bfe.size() == 2);
  CHECK(ec.measurements.ft4_bfe[0].Ec_curve.size() == 3);
  CHECK(ec.measurements.ft4_bfe[0].E_T_mJ == 900.0);
  CHECK(ec.measurements.ft4_bfe[1].E_T_mJ == 950.0);
  CHECK(ec.measurements.ft4_bfe[1].repeat == 2);
  CHECK(ec.measurements.ft4_bfe[0].source == "f.csv, lines 2-4 (demcal import ft4)");

  // Seed Eq. 2 per sample, R = 24 mm, alpha = 5 deg: E_f = (F + T / (R tan alpha)) dz.
  const double r_tan = 0.024 * std::tan(5.0 * M_PI / 180.0);
  const double e1 = 1e3 * (2.0 + 0.030 / r_tan) * 0.010, e2 = 1e3 * (4.0 + 0.060 / r_tan) * 0.010;
  for (const char* torque : {"T (mN m)", "Torque (mN.m)", "T (N m)"}) {
    INFO(torque);
    const bool nm = std::string(torque) == "T (N m)";
    const Ft4CsvImport ft =
        ft4(std::string("repeat,tip_speed (mm/s),depth (mm),F (N),") + torque + "\n1,100,10,2," +
            (nm ? "0.03" : "30") + "\n1,100,20,4," + (nm ? "0.06" : "60") + "\n");
    const auto& c = ft.measurements.ft4_bfe.at(0).Ec_curve;
    REQUIRE(c.size() == 2);
    CHECK(c[0].second == Approx(e1));
    CHECK(c[1].second == Approx(e1 + e2));
    CHECK(ft.measurements.ft4_bfe[0].E_T_mJ == Approx(e1 + e2));
  }
  const Ft4CsvImport mn = ft4("repeat,tip_speed,depth (cm),F (mN),T (mN m)\n1,100,1,2000,30\n");
  CHECK(mn.measurements.ft4_bfe[0].Ec_curve[0].first == Approx(10.0));
  CHECK(mn.measurements.ft4_bfe[0].E_T_mJ == Approx(e1));
}

TEST_CASE("FT4 CSV malformed rows are reported with their line numbers", "[unit][import]") {
  const std::string head = "test,tip_speed (mm/s),repeat,E_T (mJ)\n";
  CHECK(ft4_error(head + "1,100,1,1000\n") == "accepted");
  // Missing column: in the header, or a row short of cells.
  CHECK_THAT(ft4_error("tip_speed (mm/s),repeat\n100,1\n"),
             Contains("f.csv: line 1: no E_T column"));
  CHECK_THAT(ft4_error("E_T (mJ)\n1000\n"), Contains("f.csv: line 1: no tip speed column"));
  CHECK_THAT(ft4_error(head + "1,100,1,1000\n2,100,2\n"),
             Contains("f.csv: line 3: missing column \"E_T (mJ)\": the row has 3 cells, the "
                      "header 4"));
  CHECK_THAT(ft4_error(head + "1,100,1,1000,7\n"),
             Contains("line 2: 5 cells, but the header has 4"));
  CHECK_THAT(ft4_error(head + "1,100,1,\n"),
             Contains("line 2: column \"E_T (mJ)\": empty cell; a test needs its E_T"));
  // Wrong unit.
  CHECK_THAT(ft4_error("test,tip_speed (mm/s),E_T (kg)\n1,100,1000\n"),
             Contains("f.csv: line 1: column \"E_T (kg)\": unit \"kg\" is not a unit of E_T, an "
                      "energy (allowed: mJ, J)"));
  CHECK_THAT(ft4_error("tip_speed (mm),E_T (mJ)\n100,1000\n"),
             Contains("unit \"mm\" is not a unit of tip_speed"));
  CHECK_THAT(ft4_error("tip_speed,depth (mm/s),Ec,test\n100,1,2,1\n"),
             Contains("column \"depth (mm/s)\""));
  CHECK_THAT(ft4_error("test (mm),tip_speed,E_T\n1,100,1000\n"), Contains("test takes no unit"));
  CHECK_THAT(ft4_error("repeat,tip_speed,depth,F (N),T (N)\n1,100,10,1,1\n"),
             Contains("unit \"N\" is not a unit of T, a torque (allowed: mN m, N m)"));
  // Non-numeric.
  CHECK_THAT(ft4_error(head + "1,100,1,1000\n2,100,2,abc\n"),
             Contains("f.csv: line 3: column \"E_T (mJ)\": \"abc\" is not a number"));
  CHECK_THAT(ft4_error(head + "1,100,1,\"1,000\"\n"), Contains("\"1,000\" is not a number"));
  CHECK_THAT(ft4_error(head + "x,100,1,1000\n"),
             Contains("line 2: column \"test\": \"x\" is not an integer"));
  CHECK_THAT(ft4_error(head + "1,100,1.5,1000\n"), Contains("\"1.5\" is not an integer"));
  CHECK_THAT(ft4_error(head + "1,-100,1,1000\n"),
             Contains("line 2: column \"tip_speed (mm/s)\": value -100 mm/s out of range"));
  CHECK_THAT(ft4_error(head + "1,100,1,nan\n"), Contains("\"nan\" is not a number"));
  // Duplicated test.
  CHECK_THAT(ft4_error(head + "1,100,1,1000\n2,100,2,1100\n1,100,3,1200\n"),
             Contains("f.csv: line 4: duplicated test: test 1 is also on line 2"));
  CHECK_THAT(ft4_error("tip_speed,repeat,E_T\n100,1,1000\n40,1,900\n100,1,1100\n"),
             Contains("line 4: duplicated test: repeat 1 at 100 mm/s is also on line 2"));
  const std::string curve = "test,tip_speed,depth,Ec\n";
  CHECK_THAT(ft4_error(curve + "1,100,10,5\n2,100,10,6\n1,100,20,9\n"),
             Contains("line 4: duplicated test: test 1 is also on line 2"));
  CHECK_THAT(ft4_error(curve + "1,100,10,5\n1,100,10,6\n"),
             Contains("line 3: duplicated sample at depth 10 mm (also line 2)"));
  CHECK_THAT(ft4_error(curve + "1,100,20,5\n1,100,10,6\n"),
             Contains("line 3: depth 10 mm is above"));
  CHECK_THAT(ft4_error("tip_speed,depth,Ec\n100,10,5\n"),
             Contains("needs a test or repeat column"));
  CHECK_THAT(ft4_error("test,tip_speed,depth,E_T,Ec\n1,100,10,50,5\n1,100,20,60,9\n"),
             Contains("line 3: column \"E_T\": differs from line 2's"));
  CHECK_THAT(ft4_error("repeat,tip_speed,depth,F\n1,100,10,5\n"), Contains("needs both; no T"));
  CHECK_THAT(ft4_error(head), Contains("f.csv: no data rows"));
}

TEST_CASE("Export then import reproduces every bundled material file", "[unit][import]") {
  for (const std::string& name : material_names()) {
    INFO(name);
    const MaterialFile m = load_material(name);
    const std::string csv = export_ft4_csv(m.data.measurements, m.file);
    const Ft4CsvImport imp = import_ft4_csv(parse_csv(csv, name + ".csv"), {});
    CHECK(imp.measurements == m.data.measurements);
    CHECK(json::parse(ft4_material_document(m, imp.measurements)) == m.json);
  }
}

TEST_CASE("Export then import reproduces tests curves CVs and sources", "[unit][import]") {
  MaterialMeasurements m;
  Ft4BfeResult a;
  a.test = 4;
  a.tip_speed_mm_s = 100;
  a.repeat = 2;
  a.E_T_mJ = 1234.5678901234567;
  a.cv_percent = 1.25;
  a.Ec_curve = {{0.05, 0.1}, {35.2, 600.25}, {70, 1234.5}};
  a.source = "lab \"A\", run 7\nsecond line";
  Ft4BfeResult b = a;
  b.test.reset();
  b.tip_speed_mm_s = 10;
  b.repeat = 1;
  b.E_T_mJ = 2e3 / 3.0;
  b.cv_percent.reset();
  b.Ec_curve.clear();
  b.source = "lab B";
  m.ft4_bfe = {a, b};
  m.bulk_density_kg_m3 = SourcedNumber{1e4 / 7.0, "weighed, split bed"};
  for (bool curves : {true, false}) {
    INFO(curves);
    MaterialMeasurements want = m;
    if (!curves) want.ft4_bfe[0].Ec_curve.clear();
    const std::string csv = export_ft4_csv(want, "m.json");
    const Ft4CsvImport imp = import_ft4_csv(parse_csv(csv, "m.csv"), {});
    CHECK(imp.curves == curves);
    CHECK(imp.measurements == want);
  }
  CHECK_THROWS_WITH(export_ft4_csv(MaterialMeasurements{}, "m.json"),
                    Contains("m.json: /measurements: no FT4 BFE results to export"));
}

TEST_CASE("Export then import reproduces every bundled mixing file", "[unit][import]") {
  for (const std::string& name : mixing_names()) {
    INFO(name);
    const MixingExperiment x = find_mixing_experiment(name);
    const std::string csv = export_mixing_csv(x);
    const MixingCsvImport imp = import_mixing_csv(parse_csv(csv, name + ".csv"), x, {});
    CHECK(imp.stops == x.stops);
    CHECK(json::parse(mixing_document(x, imp.stops)) == x.json);
  }
  CHECK(mixing_names().size() == 2);
}

TEST_CASE("Colorimeter CSV malformed rows are reported with their line numbers", "[unit][import]") {
  const MixingExperiment x = find_mixing_experiment("wet_P_32_B_30");
  const std::vector<std::string> good = split_lines(export_mixing_csv(x));
  REQUIRE(x.stops.size() >= 2);
  REQUIRE(good.size() == 1 + x.stops.size() * x.sampling_points.size());
  auto error = [&](std::vector<std::string> lines, const CsvImportOptions& o = {}) {
    try {
      import_mixing_csv(parse_csv(join_lines(lines), "c.csv"), x, o);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  CHECK(error(good) == "accepted");
  // Line `line` of the good file with some cells replaced and its first `keep` cells kept.
  auto edited = [&](std::size_t line, const std::map<std::size_t, std::string>& cells,
                    std::size_t keep = 9) {
    std::vector<std::string> row = parse_csv(good[0] + "\n" + good[line - 1], "x").rows.at(0);
    for (const auto& [i, v] : cells)
      row.at(i) = v;
    row.resize(keep);
    std::string text;
    for (std::size_t i = 0; i < row.size(); ++i) {
      if (i) text += ',';
      text += csv_field(row[i]);
    }
    std::vector<std::string> l = good;
    l[line - 1] = text;
    return l;
  };
  std::vector<std::string> missing = good;
  missing.erase(missing.begin() + 3); // line 4: point 3 of the first stop
  CHECK_THAT(error(missing),
             Contains("c.csv: line 2: the stop at 0 s (lines 2-8) has no reading at point(s) 3"));
  std::vector<std::string> twice = good;
  twice[3] = twice[2]; // line 4 repeats point 2
  CHECK_THAT(error(twice),
             Contains("line 4: duplicated reading at point 2 of the stop at 0 s (also line 3)"));
  CHECK_THAT(error(edited(5, {{5, "abc"}})),
             Contains("c.csv: line 5: column \"L*\": \"abc\" is not a number"));
  CHECK_THAT(error(edited(5, {{2, "150"}})),
             Contains("line 5: position (150, 0, -72.3) mm differs from point 4's"));
  CHECK_THAT(error(edited(5, {{1, "9"}})),
             Contains("line 5: column \"point\": 9 is not a sampling point of wet_P_32_B_30"));
  CHECK_THAT(error(edited(5, {{5, "160"}})),
             Contains("line 5: column \"L*\": value 160 out of range"));
  CHECK_THAT(error(edited(5, {}, 7)), Contains("line 5: missing column \"b*\""));
  CHECK_THAT(error(edited(5, {{8, "another source"}})),
             Contains("line 5: column \"source\": differs from line 2's"));
  // A stop that comes back after others.
  std::vector<std::string> again = good;
  again.push_back(good[1]);
  CHECK_THAT(error(again), Contains("line " + std::to_string(good.size() + 1) +
                                    ": duplicated stop: the stop at 0 s began on line 2"));
  std::vector<std::string> reversed = good;
  std::rotate(reversed.begin() + 1, reversed.begin() + 9, reversed.begin() + 17);
  CHECK_THAT(error(reversed),
             Contains("line 10: column \"time (s)\": the stop at 0 s comes after"));
  CHECK_THAT(error({"time (s),point,L*,a*", "0,1,60,30"}), Contains("c.csv: line 1: no b column"));
  CHECK_THAT(error({"time (h),point,L*,a*,b*", "0,1,60,30,-3"}),
             Contains("unit \"h\" is not a unit of time"));
  CHECK_THAT(error({"time,point,x,L*,a*,b*", "0,1,2,60,30,-3"}), Contains("need all three"));
  // Minutes convert; the source defaults to the file and lines of the stop.
  std::vector<std::string> minutes = {"time (min),point,L,a,b"};
  for (int p = 1; p <= 8; ++p)
    minutes.push_back("0.5," + std::to_string(p) + ",60,30,-3");
  const MixingCsvImport imp = import_mixing_csv(parse_csv(join_lines(minutes), "c.csv"), x, {});
  REQUIRE(imp.stops.size() == 1);
  CHECK(imp.stops[0].time_s == 30.0);
  CHECK(imp.stops[0].source == "c.csv, lines 2-9 (demcal import mixing)");
}
