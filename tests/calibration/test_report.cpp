// The calibration report (report.hpp): the Markdown file and its SVG plots from a campaign on the
// analytic simulator, with provenance, a measured curve and failed runs.
#include <catch2/catch.hpp>

#include <filesystem>

#include "calibration/support.hpp"
#include "demcal/db/store.hpp"

using namespace demcal::calibration;
using demcal::testing::read_text;
using demcal::testing::seed_campaign;
using demcal::testing::TempDir;
namespace db = demcal::db;
using json = nlohmann::json;

TEST_CASE("The calibration report has every section and its plots", "[calibration][report]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const CampaignFile f = parse_campaign(seed_campaign(1.0, 3), "cfg.json", SimulatorRegistry());
  const Campaign campaign = make_campaign(f);
  db::Store store(path);
  const Summary s = campaign.run(store);
  REQUIRE(s.best_round());
  CampaignComparison c = compare_campaign(store, s.campaign);
  ValidationOptions v;
  v.points = 3;
  validate(*f.simulator, c.space, store, c, v);

  ReportInput in;
  in.title = "Synthetic lactose: FT4 calibration";
  in.summary = s;
  in.summary.failures.push_back(
      {db::RunId{99}, {}, 1, db::RunStatus::failed, "particles escaped | through the lid", false});
  describe_campaign(in, f.options, *f.simulator);
  in.comparisons = c.responses;
  in.provenance = {"E_T = 131 mJ: mean of 3 repeats, lab notebook p. 12",
                   "bulk density: split bed, FT4 report 2024-05-01"};
  ReportCurve curve;
  curve.x_label = "blade height z [mm]";
  curve.y_label = "E_c [mJ]";
  curve.measured = {{0, 0}, {20, 30}, {40, 70}, {60, 131}};
  curve.calibrated = {{0, 0}, {20, 29}, {40, 72}, {60, 129}};
  in.curve = curve;
  in.parameter_file = "out/lactose.calibrated.json";
  in.command_line = "demcal calibrate --material lactose";
  const std::string out = dir.file("report");
  write_calibration_report(out, in);

  const std::string md = read_text(out + "/report.md");
  INFO(md);
  CHECK_THAT(md, Catch::StartsWith("# Synthetic lactose: FT4 calibration\n"));
  for (const char* section :
       {"## Summary", "## Data and provenance", "## Targets", "## Optimum parameters",
        "## Surrogate diagnostics", "## Surrogate against simulations", "## E_c(z)", "## Rounds",
        "## Failed runs", "## Reproduce"})
    CHECK_THAT(md, Catch::Contains(section));
  CHECK_THAT(md, Catch::Contains("| material | synthetic-lactose |") &&
                     Catch::Contains("| design | pb12 |") &&
                     Catch::Contains("| surrogate | linear |"));
  CHECK_THAT(md, Catch::Contains("- E_T = 131 mJ: mean of 3 repeats, lab notebook p. 12"));
  CHECK_THAT(md, Catch::Contains(s.within_tolerance() ? "converged" : "NOT converged"));
  CHECK_THAT(md, Catch::Contains("against a tolerance of 1.00 %"));
  // The optimum with its intervals, the coefficients with p-values, the parity figures.
  CHECK_THAT(md, Catch::Contains("| `mu_pp` |") && Catch::Contains("| `mu_pg` |"));
  CHECK_THAT(md, Catch::Contains("| term | estimate (coded units) | std. error | t | p |"));
  CHECK_THAT(md, Catch::Contains("![E_T: surrogate against simulations](parity_E_T.svg)") &&
                     Catch::Contains("(parity_bulk_density.svg)") &&
                     Catch::Contains("(ec_curve.svg)"));
  CHECK_THAT(md, Catch::Contains("| validation | 3 |"));
  // A | in a reason does not break the table; the report says what was done about the failure.
  CHECK_THAT(md, Catch::Contains("particles escaped \\| through the lid"));
  CHECK_THAT(md, Catch::Contains("The fits proceed with the remaining runs (on_failure continue)"));
  CHECK_THAT(md, Catch::Contains("demcal calibrate --material lactose"));
  CHECK_THAT(md, Catch::Contains("out/lactose.calibrated.json"));
  // One row per round in the rounds table.
  for (const Round& r : s.rounds)
    CHECK_THAT(md, Catch::Contains("| " + std::to_string(r.round) + " | " + r.design + " |"));

  for (const char* file : {"parity_E_T.svg", "parity_bulk_density.svg", "ec_curve.svg"}) {
    INFO(file);
    const std::string svg = read_text(out + "/" + file);
    CHECK_THAT(svg, Catch::StartsWith("<?xml") && Catch::EndsWith("</svg>\n"));
  }
  const std::string parity = read_text(out + "/parity_E_T.svg");
  CHECK_THAT(parity, Catch::Contains(">design (12)<") && Catch::Contains(">validation (3)<") &&
                         Catch::Contains("class=\"tolerance\""));
  CHECK_THAT(read_text(out + "/ec_curve.svg"),
             Catch::Contains(">measured<") && Catch::Contains(">blade height z [mm]<"));
}

TEST_CASE("With on_failure replace the report lists each failed run's replacement",
          "[calibration][report]") {
  TempDir dir;
  const std::string path = dir.file("s.sqlite");
  const CampaignFile f = parse_campaign(seed_campaign(1.0, 3), "cfg.json", SimulatorRegistry());
  const Campaign campaign = make_campaign(f);
  db::Store store(path);
  ReportInput in;
  in.title = "replaced";
  in.summary = campaign.run(store);
  in.summary.failures.push_back(
      {db::RunId{9}, {}, 1, db::RunStatus::failed, "blow-up: particles escaped", false});
  in.summary.replacements.push_back({db::RunId{9}, db::RunId{14}, 0, 1, true});
  describe_campaign(in, f.options, *f.simulator);
  const std::string out = dir.file("report");
  write_calibration_report(out, in);
  const std::string md = read_text(out + "/report.md");
  INFO(md);
  CHECK_THAT(md, Catch::Contains("The design is completed (on_failure replace)"));
  CHECK_THAT(md, Catch::Contains("| round | failed run | replacement | attempt | outcome |"));
  CHECK_THAT(md, Catch::Contains("| 0 | 9 | 14 | 1 | done |"));
  CHECK_THAT(in.summary.report(f.options.targets),
             Catch::Contains("  round 0: run 9 -> run 14 (attempt 1, done)"));
}

TEST_CASE("Without a measured curve there is no E_c(z) plot", "[calibration][report]") {
  TempDir dir;
  ReportInput in;
  in.title = "empty";
  write_calibration_report(dir.file("r"), in);
  CHECK(std::filesystem::exists(dir.file("r/report.md")));
  CHECK_FALSE(std::filesystem::exists(dir.file("r/ec_curve.svg")));
  const std::string md = read_text(dir.file("r/report.md"));
  CHECK_THAT(md, Catch::Contains("No provenance was recorded") &&
                     Catch::Contains("No verified optimum") && !Catch::Contains("## E_c(z)"));
}

TEST_CASE("Parity file names are safe", "[calibration][report]") {
  CHECK(parity_file_name("E_T") == "parity_E_T.svg");
  CHECK(parity_file_name("E_c(z)/x y") == "parity_E_c_z__x_y.svg");
}
