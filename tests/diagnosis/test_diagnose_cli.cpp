// `demcal diagnose` part 1 end to end at the micro preset (docs/diagnosis.md): data synthesised
// by `demcal synth` from a truth with no effect (the calibrated set is the truth's) gives
// `no_significant_gap` with every output written; bad input is refused with exit status 2
// before any simulation.
#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "demcal/experiments/materials.hpp"
#include "demcal_process.hpp"
#include "experiment_support.hpp"
#include "temp_dir.hpp"

using demcal::testing::run_demcal;

namespace {

using demcal::testing::slurp;
using demcal::testing::write_text;

const char* kNullTruth = R"({
  "format": "demcal-truth", "schema_version": 1, "name": "null_micro", "fidelity": "micro",
  "seed": 77, "powders": {"P_5": {}},
  "ft4": {"tip_speeds_mm_s": [100, 50], "repeats": 3, "stroke_mm": 15}
})";

} // namespace

TEST_CASE("diagnose finds no significant gap on synthetic data from the calibrated model itself") {
  demcal::testing::TempDir dir;
  write_text(dir.file("truth.json"), kNullTruth);
  const auto s = run_demcal(
      {"synth", "--truth", dir.file("truth.json"), "--out", dir.file("d.json"), "--jobs", "2"});
  REQUIRE(s.rc == 0);
  // The calibrated set is the truth's own: the material's default parameter set.
  demcal::experiments::save_parameters(demcal::experiments::load_material("P_5").defaults,
                                       dir.file("p5.json"));
  const auto r =
      run_demcal({"diagnose", "--data", dir.file("d.json"), "--parameters",
                  "P_5=" + dir.file("p5.json"), "--fidelity", "micro", "--stroke", "15", "--db",
                  dir.file("s.sqlite"), "--out", dir.file("out"), "--jobs", "2"});
  INFO(r.out << r.err);
  REQUIRE(r.rc == 0);
  const nlohmann::json d = nlohmann::json::parse(slurp(dir.file("out/diagnosis.json")));
  CHECK(d["verdict"] == "no_significant_gap");
  CHECK(d["effects_named"].empty());
  CHECK(d["runs"].size() == 4); // two speeds, two seeds each
  // Given parameter files, there is no in-tolerance set to compare: not assessed, and said so.
  CHECK(d["identifiability"].is_null());
  bool has_ef = false;
  for (const auto& g : d["groups"]) {
    for (const char* key : {"group", "gap", "u_val", "z", "significant"})
      CHECK(g.contains(key));
    CHECK(g["significant"] == false);
    has_ef = has_ef || g["group"] == "ft4/P_5/Ef@50";
  }
  CHECK(has_ef);
  CHECK(std::filesystem::exists(dir.file("out/report.md")));
  CHECK(std::filesystem::exists(dir.file("out/ef_P_5_50.svg")));
  // A rerun serves every prediction from the store.
  const auto again = run_demcal({"diagnose", "--data", dir.file("d.json"), "--parameters",
                                 "P_5=" + dir.file("p5.json"), "--fidelity", "micro", "--stroke",
                                 "15", "--db", dir.file("s.sqlite"), "--out", dir.file("out2")});
  REQUIRE(again.rc == 0);
  CHECK(nlohmann::json::parse(slurp(dir.file("out2/diagnosis.json")))["groups"] == d["groups"]);
}

TEST_CASE("diagnose refuses data without held-out observations and foreign calibrations") {
  demcal::testing::TempDir dir;
  // Only what the calibration fits: E_T at 100 mm/s and the bulk density.
  write_text(dir.file("only_cal.json"), R"({"format": "demcal-material", "schema_version": 1,
    "name": "P_5", "source": "test",
    "measurements": {"ft4_bfe": [{"tip_speed_mm_s": 100, "repeat": 1, "E_T_mJ": 500,
                                  "source": "test"}],
                     "bulk_density_kg_m3": {"value": 900, "source": "test"}}})");
  const auto r = run_demcal({"diagnose", "--data", dir.file("only_cal.json"), "--fidelity", "micro",
                             "--db", dir.file("s.sqlite")});
  CHECK(r.rc == 2);
  CHECK(r.err.find("no held-out data") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dir.file("s.sqlite")));
  demcal::experiments::save_parameters(demcal::experiments::load_material("P_32").defaults,
                                       dir.file("p32.json"));
  const auto other = run_demcal({"diagnose", "--data", dir.file("only_cal.json"), "--parameters",
                                 "P_32=" + dir.file("p32.json"), "--db", dir.file("s.sqlite")});
  CHECK(other.rc == 2);
  CHECK(other.err.find("P_32 is not a material being diagnosed") != std::string::npos);
  // Part 2's candidates and split, checked before anything runs.
  auto refused = [&](const std::vector<std::string>& more, const std::string& message) {
    std::vector<std::string> a = {"diagnose", "--data", dir.file("only_cal.json"), "--fidelity",
                                  "micro",    "--db",   dir.file("s.sqlite")};
    a.insert(a.end(), more.begin(), more.end());
    const auto p = run_demcal(a);
    INFO(p.err);
    CHECK(p.rc == 2);
    CHECK(p.err.find(message) != std::string::npos);
  };
  refused({"--candidates", "rate_dependence,wall_adhesoin"}, "wall_adhesoin");
  refused({"--candidates", "paddle_angle_error"}, "truth-only perturbation");
  refused({"--candidates", "rate_dependence,"}, "an empty effect name");
  refused({"--test-split", "test="}, "part 2 split");
  refused({"--search-replicas", "3"}, "--search-replicas 3 is outside [1, 2]");
  refused({"--replicas", "4", "--search-replicas", "0"}, "--search-replicas");
  // The model's effects (--effects): the file, the JSON path and the allowed names or range.
  write_text(dir.file("bad_effects.json"), R"({"rate_dependance": {}})");
  refused({"--effects", dir.file("bad_effects.json")}, "bad_effects.json");
  refused({"--effects", dir.file("bad_effects.json")}, "rate_dependance");
  write_text(dir.file("out_of_range.json"), R"({"rate_dependence": {"exponent": 3}})");
  refused({"--effects", dir.file("out_of_range.json")}, "/rate_dependence/exponent");
  write_text(dir.file("effects.json"), R"({"rate_dependence": {"exponent": 0.5}})");
  refused({"--effects", dir.file("effects.json"), "--candidates", "rate_dependence"},
          "rate_dependence is already in the model");
  refused({"--effects", dir.file("missing.json")}, "missing.json");
  CHECK_FALSE(std::filesystem::exists(dir.file("s.sqlite")));

  // Stored calibrations (the micro reachability store: calibration 6 is P_32's, 13 P_5's): one of
  // another material, an id twice, a bad id, and a list on data of one material.
  const std::string store = dir.file("reach.sqlite");
  std::filesystem::copy_file(
      std::string(DEMCAL_SOURCE_DIR) + "/bench/campaign/stores/reach_micro.sqlite", store);
  const std::string p5 = std::string(DEMCAL_SOURCE_DIR) + "/experiments/data/materials/P_5.json";
  auto stored = [&](const std::string& ids, const std::string& message,
                    const std::string& fidelity = "micro") {
    const auto p = run_demcal({"diagnose", "--data", p5, "--calibration", ids, "--fidelity",
                               fidelity, "--db", store, "--out", dir.file("cal_out")});
    INFO(p.err);
    CHECK(p.rc == 2);
    CHECK(p.err.find(message) != std::string::npos);
  };
  stored("6", "calibrates P_32, not P_5");
  stored("13,13", "is given twice");
  stored("13,x", "\"x\" is not a calibration id");
  stored("13,6", "calibrates P_32, not P_5");
  stored("999", "no such calibration");
  const auto runs = run_demcal({"runs", "list", "--db", store, "--csv"});
  REQUIRE(runs.rc == 0);
  const auto before = std::count(runs.out.begin(), runs.out.end(), '\n');
  stored("13", "was made at the micro preset, not quick", "quick");
  const auto after = run_demcal({"runs", "list", "--db", store, "--csv"});
  CHECK(std::count(after.out.begin(), after.out.end(), '\n') == before); // nothing simulated
}
