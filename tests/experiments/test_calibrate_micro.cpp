// `demcal calibrate` end to end on the DEM FT4 at the micro preset (a 15 mm stroke, against a
// target measured over the same stroke), as a user runs it: the whole
// chain (targets, plan, DEM runs, fit, optimum, verification, store, parameter file), a rerun that
// adds no row, and bad input refused before anything runs.
#include <catch2/catch.hpp>
#include <string>

#include "../calibration/support.hpp"
#include "demcal/experiments/ft4_parameters.hpp"
#include "demcal_process.hpp"

using namespace demcal;
using demcal::testing::counts;
using demcal::testing::lines_of;
using demcal::testing::run_demcal;

namespace {
const std::string kTarget =
    std::string(DEMCAL_SOURCE_DIR) + "/tests/experiments/data/P_32_micro_stroke15_target.json";
} // namespace

TEST_CASE("calibrate P_32 at the micro preset reaches its target", "[integration][calibrate]") {
  demcal::testing::TempDir dir;
  const std::string db = (dir.path() / "cal.sqlite").string();
  const std::string out = (dir.path() / "out").string();
  const std::vector<std::string> args = {
      "calibrate", "--material",  "P_32", "--fidelity", "micro", "--stroke", "15", "--data",
      kTarget,     "--tolerance", "10",   "--refine",   "2",     "--jobs",   "2",  "--db",
      db,          "--out",       out};
  const auto p = run_demcal(args);
  INFO(p.out << p.err);
  REQUIRE(p.rc == 0);
  const auto lines = lines_of(p.out);
  REQUIRE(!lines.empty());
  CHECK(lines.back().rfind("verified error: ", 0) == 0);
  CHECK(lines.back().size() > std::string("verified error: ").size());
  CHECK(p.out.find("simulated: demcal simulate ft4") != std::string::npos); // provenance
  const double err = std::stod(lines.back().substr(16));
  CHECK(err <= 10.0);
  // The calibrated set is a parameter file of the preset that simulate ft4 reads.
  const experiments::Ft4Parameters cal = experiments::load_parameters(out + "/parameters.json");
  CHECK(cal.preset == "micro");
  CHECK(cal.material == "P_32");
  // The report with the parity plot of both targets.
  CHECK(std::filesystem::exists(out + "/report.md"));
  CHECK(std::filesystem::exists(out + "/parity_E_T.svg"));
  CHECK(std::filesystem::exists(out + "/parity_bulk_density.svg"));
  const auto before = counts(db);
  CHECK(before.runs >= 13);
  CHECK(before.campaigns == 1);
  // A rerun of a completed calibration computes nothing and adds no row.
  const auto again = run_demcal(args);
  CHECK(again.rc == 0);
  CHECK(counts(db) == before);
  CHECK(lines_of(again.out).back() == lines.back());
  // compare says where the targets came from: the --data file, as calibrate printed it.
  const auto cmp = run_demcal({"compare", "--db", db});
  INFO(cmp.out << cmp.err);
  REQUIRE(cmp.rc == 0);
  CHECK(cmp.out.find("data: dataset 1 \"P_32 FT4 targets ") != std::string::npos);
  CHECK(cmp.out.find("(" + kTarget + ")") != std::string::npos);
  CHECK(cmp.out.find("  data for P_32: " + kTarget) != std::string::npos);
  CHECK(counts(db) == before);
}

TEST_CASE("calibrate refuses bad input before simulating", "[integration][calibrate]") {
  demcal::testing::TempDir dir;
  const std::string db = (dir.path() / "bad.sqlite").string();
  auto rc = [&](std::vector<std::string> args) {
    args.insert(args.end(), {"--db", db});
    const auto p = run_demcal(args);
    INFO(p.err);
    CHECK(!p.err.empty());
    return p.rc;
  };
  CHECK(rc({"calibrate", "--material", "P_99", "--fidelity", "micro"}) == 2);
  // A data file without a 100 mm/s measurement:
  const std::string no_target = (dir.path() / "empty.json").string();
  demcal::testing::write_text(no_target, R"({"name": "P_32", "measurements": {"ft4_bfe": [
      {"tip_speed_mm_s": 40, "E_T_mJ": 500, "source": "test"}]}})");
  CHECK(rc({"calibrate", "--material", "P_32", "--data", no_target, "--fidelity", "micro"}) == 2);
  CHECK(rc({"calibrate", "--material", "P_32", "--data", kTarget, "--design", "pb12", "--surrogate",
            "quadratic"}) == 2);
  CHECK(rc({"calibrate", "--material", "P_32", "--data", kTarget, "--fidelity", "huge"}) == 2);
  CHECK(rc({"calibrate", "--material", "P_32", "--data", kTarget, "--stroke", "0"}) == 2);
  CHECK(rc({"calibrate", "--material", "P_32", "--data", kTarget, "--stroke", "95"}) == 2);
  CHECK(!std::filesystem::exists(db));
}
