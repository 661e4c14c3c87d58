// `demcal runs` and `demcal campaigns`, run as a user runs them: the demcal executable in a child
// process, stdout and stderr captured apart (so "--json prints one JSON document and nothing else"
// is checked literally), on stores prepared through the library.
#include <catch2/catch.hpp>

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "db_support.hpp"
#include "demcal/db/store.hpp"
#include "demcal_process.hpp"

using namespace demcal::db;
using demcal::testing::campaign_spec;
using demcal::testing::read_bytes;
using demcal::testing::spec_for;
using demcal::testing::TempDir;
using json = nlohmann::json;

namespace {

using Result = demcal::testing::Process;

/// Runs demcal with `args` in directory `cwd`.
Result demcal_in(const std::string& cwd, const std::vector<std::string>& args) {
  return demcal::testing::run_demcal(args, cwd);
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);)
    out.push_back(l);
  return out;
}

/// RFC 4180 records (quoted fields may hold commas, quotes and line breaks).
std::vector<std::vector<std::string>> parse_csv(const std::string& s) {
  std::vector<std::vector<std::string>> rows(1);
  std::string field;
  bool quoted = false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (quoted) {
      if (c == '"' && i + 1 < s.size() && s[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      rows.back().push_back(field);
      field.clear();
    } else if (c == '\n') {
      rows.back().push_back(field);
      field.clear();
      rows.emplace_back();
    } else {
      field += c;
    }
  }
  if (rows.back().empty()) rows.pop_back();
  return rows;
}

std::size_t column(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  FAIL("no column " << name);
  return 0;
}

/// Two campaigns over two materials: 4 done runs (one with a curve), 1 failed, 1 planned.
struct Fixture {
  TempDir dir;
  std::string db = dir.file("demcal.sqlite");
  RunId first_done, failed;
  Fixture() {
    Store s(db);
    const CampaignId repose = s.open_campaign(campaign_spec("repose-lhs"));
    const CampaignId shear = s.open_campaign(campaign_spec("shear-ff"));
    for (double f : {0.3, 0.5, 0.7}) {
      const RunId id = s.begin_run(spec_for(f), repose).id;
      if (f == 0.3) first_done = id;
      s.finish_run(id, {Response::scalar("repose_angle", 25.0 + 20.0 * f),
                        Response::scalar("mass_kg", 0.125)});
    }
    failed = s.begin_run(spec_for(0.9), repose).id;
    s.fail_run(failed, "time step too large, particles overlapped");
    const RunId mcc = s.begin_run(spec_for(0.4, 1, "mcc"), shear).id;
    s.finish_run(mcc, {Response::scalar("yield_stress", 1520.5),
                       Response::curve_of("flow", json::array({{0.0, 0.0}, {1.0, 2.5}}))});
    s.plan_run(spec_for(0.6, 1, "mcc"), shear);
    s.set_campaign_status(repose, CampaignStatus::done);
    const SurrogateId sur = s.add_surrogate({repose, "quadratic", {{"b0", 1.0}}, {{"r2", 0.99}}});
    CalibrationSpec cal;
    cal.campaign = repose;
    cal.surrogate = sur;
    cal.optimiser = "ipopt";
    cal.optimum = {{"friction", 0.62}};
    s.add_calibration(cal);
  }
  Result run(std::vector<std::string> args) const {
    args.insert(args.begin() + 1, {"--db", db});
    return demcal_in(dir.path().string(), args);
  }
};

} // namespace

TEST_CASE("runs list prints an aligned table of every run", "[cli][runs]") {
  Fixture fx;
  const Result r = fx.run({"runs", "list"});
  REQUIRE(r.rc == 0);
  const auto ls = lines(r.out);
  REQUIRE(ls.size() == 7); // header + 6 runs
  const std::string& header = ls[0];
  for (const char* col : {"id", "campaign", "status", "material", "experiment", "fidelity", "seed",
                          "wall_s", "responses"})
    CHECK(header.find(col) != std::string::npos);
  // Every status cell starts under the header's "status".
  const auto at = header.find("status");
  for (std::size_t i = 1; i < ls.size(); ++i) {
    INFO(ls[i]);
    const std::string cell = ls[i].substr(at, ls[i].find(' ', at) - at);
    CHECK((cell == "done" || cell == "failed" || cell == "pending"));
  }
  CHECK(r.out.find("repose_angle=31") != std::string::npos);
  CHECK(r.out.find("time step too large") != std::string::npos); // a failure shows its reason
  CHECK(r.out.find("shear-ff") != std::string::npos);
}

TEST_CASE("runs list --json prints one JSON document, filtered", "[cli][runs]") {
  Fixture fx;
  Result r = fx.run({"runs", "list", "--json"});
  REQUIRE(r.rc == 0);
  const json all = json::parse(r.out); // throws on anything besides one JSON document
  REQUIRE(all.is_array());
  CHECK(all.size() == 6);
  CHECK(all[0]["id"] == fx.first_done.value);
  CHECK(all[0]["campaign"] == "repose-lhs");
  CHECK(all[0]["status"] == "done");
  CHECK(all[0]["responses"]["repose_angle"] == 31.0);

  r = fx.run({"runs", "list", "--json", "--status", "done", "--material", "lactose"});
  REQUIRE(r.rc == 0);
  CHECK(json::parse(r.out).size() == 3);
  r = fx.run({"runs", "list", "--json", "--campaign", "repose-lhs"});
  CHECK(json::parse(r.out).size() == 4);
  r = fx.run({"runs", "list", "--json", "--campaign", "2"}); // by id
  CHECK(json::parse(r.out).size() == 2);
  r = fx.run({"runs", "list", "--json", "--status=failed"});
  REQUIRE(json::parse(r.out).size() == 1);
  CHECK(json::parse(r.out)[0]["reason"] == "time step too large, particles overlapped");

  // Nothing matches: still exactly one document on stdout, the note on stderr.
  r = fx.run({"runs", "list", "--json", "--material", "none"});
  REQUIRE(r.rc == 0);
  CHECK(json::parse(r.out) == json::array());
  r = fx.run({"runs", "list", "--material", "none"});
  CHECK(r.err.find("no runs") != std::string::npos);
  CHECK(lines(r.out).size() == 1);
}

TEST_CASE("runs list --csv prints one row per run", "[cli][runs]") {
  Fixture fx;
  const Result r = fx.run({"runs", "list", "--csv", "--material", "lactose"});
  REQUIRE(r.rc == 0);
  const auto rows = parse_csv(r.out);
  REQUIRE(rows.size() == 5);
  const auto& h = rows[0];
  CHECK(rows[4][column(h, "reason")] == "time step too large, particles overlapped");
  CHECK(rows[1][column(h, "response.repose_angle")] == "31");
  for (const auto& row : rows)
    CHECK(row.size() == h.size());
}

TEST_CASE("runs show prints every field of a run", "[cli][runs]") {
  Fixture fx;
  Result r = fx.run({"runs", "show", std::to_string(fx.first_done.value)});
  REQUIRE(r.rc == 0);
  for (const char* s :
       {"campaign",    "repose-lhs",   "status",     "done",     "lactose", "angle_of_repose",
        "coarse",      "config hash",  "parameters", "friction", "0.3",     "rolling_friction",
        "responses",   "repose_angle", "31",         "mass_kg",  "0.125",   "configuration",
        "drum_radius", "started",      "ended",      "wall time"}) {
    INFO(s);
    CHECK(r.out.find(s) != std::string::npos);
  }

  r = fx.run({"runs", "show", "5", "--json"});
  REQUIRE(r.rc == 0);
  const json j = json::parse(r.out);
  CHECK(j["id"] == 5);
  CHECK(j["material"] == "mcc");
  CHECK(j["parameters"]["friction"] == 0.4);
  CHECK(j["responses"]["yield_stress"] == 1520.5);
  CHECK(j["responses"]["flow"] == json::array({{0.0, 0.0}, {1.0, 2.5}}));
  CHECK(j["config"]["seed"] == 1);
  CHECK(j["config_hash"] == spec_for(0.4, 1, "mcc").config_hash());

  r = fx.run({"runs", "show", "99"});
  CHECK(r.rc == 2);
  CHECK(r.err.find("no run 99") != std::string::npos);
  CHECK(r.err.find(fx.db) != std::string::npos);
  CHECK(fx.run({"runs", "show", "x1"}).rc == 2);
  CHECK(fx.run({"runs", "show"}).rc == 2);
  CHECK(fx.run({"runs", "show", "1", "--material", "mcc"}).rc == 2);
}

TEST_CASE("runs export writes parameters and scalar responses", "[cli][runs]") {
  Fixture fx;
  Result r = fx.run({"runs", "export"});
  REQUIRE(r.rc == 0);
  const auto rows = parse_csv(r.out);
  REQUIRE(rows.size() == 7); // header + 6 runs
  const auto& h = rows[0];
  for (const auto& row : rows)
    CHECK(row.size() == h.size());
  const auto& first = rows[1];
  CHECK(first[column(h, "id")] == std::to_string(fx.first_done.value));
  CHECK(first[column(h, "campaign")] == "repose-lhs");
  CHECK(first[column(h, "param.friction")] == "0.3");
  CHECK(first[column(h, "param.rolling_friction")] == "0.1");
  CHECK(first[column(h, "response.repose_angle")] == "31");
  CHECK(first[column(h, "response.mass_kg")] == "0.125");
  CHECK(first[column(h, "response.yield_stress")].empty());
  CHECK(first[column(h, "config_hash")] == spec_for(0.3).config_hash());
  CHECK(rows[5][column(h, "response.yield_stress")] == "1520.5");
  // Curves are not scalar responses.
  for (const auto& col : h)
    CHECK(col != "response.flow");

  r = fx.run({"runs", "export", "--material", "mcc", "--status", "done"});
  CHECK(parse_csv(r.out).size() == 2);

  r = fx.run({"runs", "export", "--json", "--campaign", "shear-ff"});
  REQUIRE(r.rc == 0);
  const json j = json::parse(r.out);
  REQUIRE(j.size() == 2);
  CHECK(j[0]["parameters"]["friction"] == 0.4);
  CHECK(j[0]["responses"]["yield_stress"] == 1520.5);
  CHECK_FALSE(j[0]["responses"].contains("flow"));
  CHECK(j[1]["status"] == "pending");
}

TEST_CASE("campaigns list and show", "[cli][campaigns]") {
  Fixture fx;
  Result r = fx.run({"campaigns", "list"});
  REQUIRE(r.rc == 0);
  const auto ls = lines(r.out);
  REQUIRE(ls.size() == 3);
  CHECK(ls[1].find("repose-lhs") != std::string::npos);
  CHECK(ls[1].find("3/4 done, 1 failed") != std::string::npos);
  CHECK(ls[2].find("1/2 done, 1 pending") != std::string::npos);

  r = fx.run({"campaigns", "list", "--json"});
  REQUIRE(r.rc == 0);
  json j = json::parse(r.out);
  REQUIRE(j.size() == 2);
  CHECK(j[0]["name"] == "repose-lhs");
  CHECK(j[0]["status"] == "done");
  CHECK(j[0]["runs"]["done"] == 3);
  CHECK(j[0]["runs"]["total"] == 4);
  CHECK(j[1]["seeds"] == json::array({1, 2}));

  r = fx.run({"campaigns", "show", "repose-lhs"});
  REQUIRE(r.rc == 0);
  for (const char* s : {"repose-lhs", "lhs", "factors", "friction", "surrogates", "quadratic",
                        "calibrations", "ipopt", "configuration"}) {
    INFO(s);
    CHECK(r.out.find(s) != std::string::npos);
  }
  r = fx.run({"campaigns", "show", "2", "--json"});
  REQUIRE(r.rc == 0);
  j = json::parse(r.out);
  CHECK(j["name"] == "shear-ff");
  CHECK(j["runs"]["pending"] == 1);
  CHECK(j["surrogates"] == json::array());

  r = fx.run({"campaigns", "show", "nope"});
  CHECK(r.rc == 2);
  CHECK(r.err.find("nope") != std::string::npos);
  CHECK(fx.run({"campaigns", "frob"}).rc == 2);
  CHECK(fx.run({"campaigns", "list", "--csv"}).rc == 2);
}

TEST_CASE("the store defaults to ./demcal.sqlite", "[cli]") {
  Fixture fx; // its store is demcal.sqlite in the directory the commands run in
  const Result r = demcal_in(fx.dir.path().string(), {"runs", "list", "--json"});
  REQUIRE(r.rc == 0);
  CHECK(json::parse(r.out).size() == 6);
  CHECK(demcal_in(fx.dir.path().string(), {"campaigns", "list"}).rc == 0);
}

TEST_CASE("a missing or corrupt store is exit status 2 with the file named", "[cli]") {
  TempDir dir;
  const std::string missing = dir.file("missing.sqlite");
  for (const std::vector<std::string>& cmd : {std::vector<std::string>{"runs", "list"},
                                              {"runs", "export", "--json"},
                                              {"runs", "show", "1"},
                                              {"campaigns", "list"},
                                              {"campaigns", "show", "x"}}) {
    std::vector<std::string> args = cmd;
    args.insert(args.end(), {"--db", missing});
    const Result r = demcal_in(dir.path().string(), args);
    INFO(cmd[0] << " " << cmd[1]);
    CHECK(r.rc == 2);
    CHECK(r.err.find(missing) != std::string::npos);
    CHECK(r.err.find("does not exist") != std::string::npos);
    CHECK(r.out.empty());
    CHECK_FALSE(std::filesystem::exists(missing));
  }
  // Nor is the default store created by a read command.
  CHECK(demcal_in(dir.path().string(), {"runs", "list"}).rc == 2);
  CHECK_FALSE(std::filesystem::exists(dir.path() / "demcal.sqlite"));

  const std::string corrupt = dir.file("corrupt.sqlite");
  demcal::testing::write_bytes(corrupt, std::string(4096, '\x5a'));
  for (const char* cmd : {"runs", "campaigns"}) {
    const Result r = demcal_in(dir.path().string(), {cmd, "list", "--db", corrupt});
    CHECK(r.rc == 2);
    CHECK(r.err.find(corrupt) != std::string::npos);
  }
}

TEST_CASE("bad arguments are exit status 2", "[cli]") {
  Fixture fx;
  Result r = fx.run({"runs", "list", "--status", "finished"});
  CHECK(r.rc == 2);
  CHECK(r.err.find("pending, running, done, failed, interrupted") != std::string::npos);
  CHECK(fx.run({"runs", "list", "--json", "--csv"}).rc == 2);
  CHECK(fx.run({"runs", "list", "--campaign", "nope"}).rc == 2);
  CHECK(fx.run({"runs", "list", "extra"}).rc == 2);
  CHECK(fx.run({"runs", "list", "--bogus"}).rc == 2);
  CHECK(fx.run({"runs", "frobnicate"}).rc == 2);
  CHECK(demcal_in(fx.dir.path().string(), {"runs"}).rc == 2);
}
