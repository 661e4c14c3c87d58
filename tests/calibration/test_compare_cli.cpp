// `demcal compare` in a child process: after `demcal campaigns run` on the seed example, the
// printed R^2 is the stored surrogate's, --validate N stores N runs and a rerun reuses them,
// --json and --out, and bad input (an empty or missing store, an unknown campaign, N < 1) exits 2.
#include <catch2/catch.hpp>

#include <filesystem>
#include <regex>

#include "calibration/process.hpp"
#include "demcal/db/store.hpp"

using demcal::testing::counts;
using demcal::testing::read_text;
using demcal::testing::run_demcal;
using demcal::testing::TempDir;
namespace db = demcal::db;
using json = nlohmann::json;

namespace {

const std::string kSeedExample =
    std::string(DEMCAL_SOURCE_DIR) + "/examples/calibration/analytic_seed.json";

/// The surrogate id, R^2 and Q^2 printed for `response`.
struct Printed {
  std::int64_t surrogate = 0;
  double r2 = 0, q2 = 0;
};

Printed printed(const std::string& out, const std::string& response) {
  const std::regex re(response + R"(: linear surrogate #([0-9]+) fitted to [0-9]+ runs: )" +
                      R"(R\^2 ([0-9.]+), Q\^2 ([0-9.]+))");
  std::smatch m;
  REQUIRE(std::regex_search(out, m, re));
  return {std::stoll(m[1].str()), std::stod(m[2].str()), std::stod(m[3].str())};
}

} // namespace

TEST_CASE("compare prints the surrogate against the campaign's runs and validates",
          "[calibration][cli][compare]") {
  TempDir dir;
  const std::string store = dir.file("s.sqlite");
  const auto run = run_demcal({"campaigns", "run", "--config", kSeedExample, "--db", store});
  INFO(run.out << run.err);
  REQUIRE((run.rc == 0 || run.rc == 1)); // converged or not, the campaign is stored

  const auto p = run_demcal({"compare", "--db", store, "--validate", "3"});
  INFO(p.out << p.err);
  REQUIRE(p.rc == 0);
  CHECK_THAT(p.out, Catch::Contains("campaign analytic-seed-workflow (id 1)"));
  CHECK_THAT(p.out, Catch::Contains("design") && Catch::Contains("verification") &&
                        Catch::Contains("validation"));
  CHECK_THAT(p.out, Catch::Contains("validation: 3 random points (seed 1): 3 computed, 0 reused"));
  // Where the targets came from: the campaign file's "data", stored with its calibrations.
  CHECK_THAT(p.out, Catch::Contains("targets: E_T = 131 bulk_density = 700"));
  CHECK_THAT(p.out, Catch::Contains("data: dataset 1 \"synthetic analytic targets\" "
                                    "(examples/calibration/analytic_seed.json)"));
  CHECK_THAT(p.out,
             Catch::Contains("  E_T = 131 mJ: an invented target for the analytic stand-in"));
  // The printed statistics are the stored surrogate's (4 decimals).
  {
    const db::Store s(store, db::OpenMode::read_only);
    for (const char* response : {"E_T", "bulk_density"}) {
      INFO(response);
      const Printed x = printed(p.out, response);
      const auto sur = s.surrogate(db::SurrogateId{x.surrogate});
      REQUIRE(sur);
      CHECK(x.r2 == Approx(sur->diagnostics.at("r2").get<double>()).margin(6e-5));
      CHECK(x.q2 == Approx(sur->diagnostics.at("q2").get<double>()).margin(6e-5));
    }
    CHECK(s.run_roles(s.campaigns().back().id).size() == 3);
  }

  // The rerun reuses the three validation runs: no new rows.
  const auto before = counts(store);
  const auto again = run_demcal({"compare", "--db", store, "--validate", "3"});
  INFO(again.out << again.err);
  REQUIRE(again.rc == 0);
  CHECK_THAT(again.out, Catch::Contains("3 random points (seed 1): 0 computed, 3 reused"));
  CHECK(counts(store) == before);

  // --json: exactly one document; --out: the parity plots.
  const std::string out_dir = dir.file("plots");
  const auto j = run_demcal({"compare", "--db", store, "--campaign", "analytic-seed-workflow",
                             "--json", "--out", out_dir});
  INFO(j.err);
  REQUIRE(j.rc == 0);
  const json doc = json::parse(j.out);
  CHECK(doc.at("name") == "analytic-seed-workflow");
  REQUIRE(doc.at("responses").size() == 2);
  CHECK(doc.at("responses")[0].at("response") == "E_T");
  CHECK(doc.at("responses")[0].at("points").size() >= 13);
  CHECK(doc.at("data").at("name") == "synthetic analytic targets");
  CHECK(doc.at("data").at("provenance").size() == 2);
  CHECK(doc.at("targets")[1].at("measured") == 700.0);
  for (const char* f : {"parity_E_T.svg", "parity_bulk_density.svg"})
    CHECK_THAT(read_text(out_dir + "/" + f), Catch::StartsWith("<?xml"));
}

TEST_CASE("compare exits 2 for an empty store, an unknown campaign or N < 1",
          "[calibration][cli][compare]") {
  TempDir dir;
  // No store at all: not created, with or without --validate.
  const std::string missing = dir.file("missing.sqlite");
  for (const auto& args :
       {std::vector<std::string>{"compare", "--db", missing},
        std::vector<std::string>{"compare", "--db", missing, "--validate", "2"}}) {
    const auto p = run_demcal(args);
    CHECK(p.rc == 2);
    CHECK_THAT(p.err, Catch::Contains("does not exist"));
    CHECK_FALSE(std::filesystem::exists(missing));
  }
  // A store without campaigns.
  const std::string empty = dir.file("empty.sqlite");
  { db::Store s(empty); }
  const auto e = run_demcal({"compare", "--db", empty});
  CHECK(e.rc == 2);
  CHECK_THAT(e.err,
             Catch::Contains("demcal compare: error: ") && Catch::Contains("holds no campaign"));

  const std::string store = dir.file("s.sqlite");
  REQUIRE(run_demcal({"campaigns", "run", "--config", kSeedExample, "--db", store}).rc <= 1);
  const auto before = counts(store);
  const auto unknown = run_demcal({"compare", "--db", store, "--campaign", "nope"});
  CHECK(unknown.rc == 2);
  CHECK_THAT(unknown.err, Catch::Contains("no campaign named or numbered \"nope\""));
  const auto zero = run_demcal({"compare", "--db", store, "--validate", "0"});
  CHECK(zero.rc == 2);
  CHECK_THAT(zero.err, Catch::Contains("--validate"));
  const auto round = run_demcal({"compare", "--db", store, "--round", "17"});
  CHECK(round.rc == 2);
  CHECK_THAT(round.err, Catch::Contains("no round 17"));
  const auto stray = run_demcal({"compare", "--db", store, "extra"});
  CHECK(stray.rc == 2);
  CHECK(counts(store) == before);
}
