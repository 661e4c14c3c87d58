// `demcal export` and `demcal import` as a user runs them: the bundled P_32 data exported to CSV
// and imported back is read by calibrate's data reader exactly like the bundled file, a bad row
// exits 2 with its line number and nothing written, and calibrate refuses bad imported data with
// exit status 2 before anything runs. No calibration is run here (that takes minutes): what
// calibrate matches is compared where it is made, in its targets and its campaign document.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "demcal/experiments/dataset.hpp"
#include "demcal/experiments/ft4_calibration.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"
#include "demcal_process.hpp"

using namespace demcal;
using namespace demcal::experiments;
using demcal::testing::run_demcal;
using demcal::testing::TempDir;
namespace fs = std::filesystem;

namespace {

void write(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string l;
  while (std::getline(ss, l))
    out.push_back(l);
  return out;
}

void check_same_targets(const Ft4Measurements& a, const Ft4Measurements& b) {
  CHECK(a.name == b.name);
  CHECK(a.tip_speed == b.tip_speed);
  CHECK(a.E_T_mJ == b.E_T_mJ);
  CHECK(a.repeats == b.repeats);
  CHECK(a.tests == b.tests);
  CHECK(a.E_T_cv == b.E_T_cv);
  CHECK(a.E_T_source == b.E_T_source);
  CHECK(a.has_bulk_density == b.has_bulk_density);
  CHECK(a.bulk_density == b.bulk_density);
  CHECK(a.bulk_density_source == b.bulk_density_source);
  CHECK(a.Ec == b.Ec);
}

} // namespace

TEST_CASE("An imported FT4 CSV is read by calibrate exactly like the bundled file",
          "[integration][import]") {
  TempDir dir;
  const std::string csv = dir.file("P_32.csv"), out = dir.file("imported/P_32.json");
  const auto exp = run_demcal({"export", "ft4", "--material", "P_32", "--out", csv});
  INFO(exp.err);
  REQUIRE(exp.rc == 0);
  const auto imp = run_demcal({"import", "ft4", "--csv", csv, "--material", "P_32", "--out", out});
  INFO(imp.out << imp.err);
  REQUIRE(imp.rc == 0);
  const MaterialFile m = load_material("P_32");
  const std::size_t tests = m.data.measurements.ft4_bfe.size();
  CHECK(imp.out.find("imported " + std::to_string(tests) + " FT4 test(s) of P_32 from ") == 0);
  CHECK(imp.out.find("E_T = " + fmt_g(m.data.measurements.ft4_bfe.front().E_T_mJ, 10) + " mJ") !=
        std::string::npos);
  CHECK(imp.out.find("synthetic twin, not a measurement") != std::string::npos);

  CHECK(JsonNode::load_file(out) == m.json);
  const Ft4Measurements bundled = calibration_targets(m, std::nullopt);
  const Ft4Measurements imported = calibration_targets(m, out);
  check_same_targets(bundled, imported);
  CHECK(imported.file == out);
  CHECK(imported.E_T_mJ == ft4_targets(m.data).E_T_mJ);
  CHECK(imported.bulk_density == m.data.measurements.bulk_density_kg_m3->value);
  // The campaign calibrate runs is made from these: the same document, so the same campaign hash,
  // but for its "data" object, the provenance stored outside the hash, which names each file.
  const CalibrateSettings s;
  nlohmann::json from_bundled = ft4_campaign_document(m, bundled, s);
  nlohmann::json from_imported = ft4_campaign_document(m, imported, s);
  CHECK(from_bundled.at("data").at("source") == bundled.file);
  CHECK(from_imported.at("data").at("source") == out);
  CHECK(from_bundled.at("data").at("content").at("targets") ==
        from_imported.at("data").at("content").at("targets"));
  from_bundled.erase("data");
  from_imported.erase("data");
  CHECK(from_bundled == from_imported);
  // A directory holding the imported file (and the bundled mixing files) reads the same.
  fs::copy(data_directory() + "/mixing", dir.path() / "imported" / "mixing",
           fs::copy_options::recursive);
  check_same_targets(bundled, calibration_targets(m, dir.file("imported")));

  // Without --out the document goes to stdout alone.
  const auto to_stdout = run_demcal({"import", "ft4", "--csv", csv, "--material", "P_32"});
  REQUIRE(to_stdout.rc == 0);
  CHECK(nlohmann::json::parse(to_stdout.out) == m.json);

  // calibrate prints the same provenance for both; a surrogate the design cannot support stops it
  // after the targets are read and before anything is simulated or stored.
  const std::string db = dir.file("never.sqlite");
  auto provenance_of = [&](const std::vector<std::string>& data) {
    std::vector<std::string> args = {"calibrate", "--material", "P_32", "--fidelity",
                                     "micro",     "--design",   "pb12", "--surrogate",
                                     "quadratic", "--db",       db};
    args.insert(args.end(), data.begin(), data.end());
    const auto p = run_demcal(args);
    INFO(p.out << p.err);
    CHECK(p.rc == 2);
    std::vector<std::string> out_lines;
    for (const std::string& l : lines(p.out))
      if (l.rfind("  data for P_32: ", 0) != 0) out_lines.push_back(l);
    return out_lines;
  };
  const std::vector<std::string> a = provenance_of({}), b = provenance_of({"--data", out});
  CHECK(a.size() >= 5);
  CHECK(a == b);
  CHECK(!fs::exists(db));
}

TEST_CASE("demcal import refuses a bad row and calibrate refuses bad imported data",
          "[integration][import]") {
  TempDir dir;
  const std::string db = dir.file("never.sqlite");
  // A bad row: exit 2 naming the line, nothing written.
  const std::string bad = dir.file("bad.csv"), out = dir.file("bad.json");
  write(bad, "test,tip_speed (mm/s),E_T (mJ)\n1,100,1839.3\n2,100,lots\n");
  const auto p = run_demcal({"import", "ft4", "--csv", bad, "--material", "P_32", "--out", out});
  CHECK(p.rc == 2);
  CHECK(p.err.find(bad + ": line 3: column \"E_T (mJ)\": \"lots\" is not a number") !=
        std::string::npos);
  CHECK(!fs::exists(out));
  CHECK(run_demcal({"import", "ft4", "--csv", bad, "--material", "P_99"}).rc == 2);
  CHECK(run_demcal({"import", "ft4", "--csv", bad, "--material", "P_32", "--columns", "x=y"}).rc ==
        2);

  auto calibrate_rc = [&](const std::string& data, const std::string& expect) {
    const auto c = run_demcal(
        {"calibrate", "--material", "P_32", "--fidelity", "micro", "--data", data, "--db", db});
    INFO(c.out << c.err);
    CHECK(c.err.find(expect) != std::string::npos);
    return c.rc;
  };
  // Imported data without a 100 mm/s test: calibrate has no target.
  const std::string slow_csv = dir.file("slow.csv"), slow = dir.file("slow.json");
  write(slow_csv, "tip_speed (mm/s),repeat,E_T (mJ),bulk_density (kg/m^3),source\n"
                  "40,1,900,700,lab\n");
  REQUIRE(
      run_demcal({"import", "ft4", "--csv", slow_csv, "--material", "P_32", "--out", slow}).rc ==
      0);
  CHECK(calibrate_rc(slow, "no E_T measured at 100 mm/s") == 2);
  // Imported for another material.
  const std::string b30_csv = dir.file("b30.csv"), b30 = dir.file("b30.json");
  write(b30_csv, "tip_speed (mm/s),E_T (mJ),bulk_density (kg/m^3)\n100,1700,950\n");
  REQUIRE(run_demcal({"import", "ft4", "--csv", b30_csv, "--material", "B_30", "--out", b30}).rc ==
          0);
  CHECK(calibrate_rc(b30, "/name is \"B_30\", but the data is wanted for P_32") == 2);
  // An imported file edited by hand into an invalid one, inside a data directory.
  nlohmann::json broken = JsonNode::load_file(slow);
  broken["measurements"]["ft4_bfe"][0]["tip_speed_mm_s"] = 100;
  broken["measurements"]["ft4_bfe"][0]["E_T_mJ"] = -1;
  fs::create_directories(dir.path() / "data");
  write(dir.file("data/P_32.json"), broken.dump(2));
  CHECK(calibrate_rc(dir.file("data"), "/measurements/ft4_bfe/0/E_T_mJ: value -1 out of range") ==
        2);
  CHECK(!fs::exists(db));
}

TEST_CASE("demcal export and import mixing round trip a bundled experiment",
          "[integration][import]") {
  TempDir dir;
  const std::string csv = dir.file("wet.csv"), out = dir.file("wet.json");
  REQUIRE(run_demcal({"export", "mixing", "--experiment", "wet_P_32_B_30", "--out", csv}).rc == 0);
  const auto imp =
      run_demcal({"import", "mixing", "--csv", csv, "--experiment", "wet_P_32_B_30", "--out", out});
  INFO(imp.out << imp.err);
  REQUIRE(imp.rc == 0);
  const MixingExperiment wet = find_mixing_experiment("wet_P_32_B_30");
  CHECK(imp.out.find(
            "imported " + std::to_string(wet.stops.size()) + " stop(s) of wet_P_32_B_30 from " +
            std::to_string(wet.stops.size() * wet.sampling_points.size()) + " row(s)") == 0);
  CHECK(JsonNode::load_file(out) == wet.json);
  // The imported file is a dataset file of its own.
  CHECK(load_dataset(out).mixing_experiment("wet_P_32_B_30").stops.size() == wet.stops.size());
  CHECK(run_demcal({"import", "mixing", "--csv", csv, "--experiment", "nowhere"}).rc == 2);
  CHECK(run_demcal({"import", "widgets", "--csv", csv}).rc == 2);
}
