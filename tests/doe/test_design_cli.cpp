// `demcal design` end to end: output formats, defaults and exit status.
#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <vector>

namespace {

struct Result {
  int status = -1;
  std::string out;
};

// Runs `demcal design ARGS` with stderr discarded; returns the exit status and stdout.
Result design(const std::string& args) {
  const std::string cmd = std::string(DEMCAL_EXE) + " design " + args + " 2>/dev/null";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  char buf[4096];
  std::size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0)
    r.out.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);)
    out.push_back(l);
  return out;
}

std::string factor_file(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "demcal_test_design_cli";
  std::filesystem::create_directories(dir);
  const auto path = dir / name;
  std::ofstream(path) << text;
  return path.string();
}

const char* kThree = R"({"factors": [
  {"name": "e", "low": 0.2, "high": 0.6, "scale": "linear"},
  {"name": "mu_pp", "low": 0.3, "high": 0.9},
  {"name": "dgamma", "low": 0.001, "high": 0.1, "scale": "log"}]})";

} // namespace

TEST_CASE("design --csv: header then one row per run, natural units", "[cli]") {
  const std::string f = factor_file("three.json", kThree);
  const Result r = design("--design pb12 --factors " + f + " --csv");
  REQUIRE(r.status == 0);
  const auto l = lines(r.out);
  REQUIRE(l.size() == 13);
  CHECK(l[0] == "run,e,mu_pp,dgamma");
  // PB-12 generator row + + - on the first three columns.
  CHECK(l[1] == "1,0.6,0.9,0.001");
  CHECK(l[12] == "12,0.2,0.3,0.001");
  const Result c = design("--design pb12 --factors " + f + " --csv --coded");
  CHECK(lines(c.out)[1] == "1,1,1,-1");
}

TEST_CASE("design: Box-Behnken has centre points only when asked", "[cli]") {
  const std::string f = factor_file("three.json", kThree);
  CHECK(lines(design("--design bbd --factors " + f + " --csv").out).size() == 1 + 12);
  const Result r = design("--design bbd --factors " + f + " --csv --center 3");
  const auto l = lines(r.out);
  REQUIRE(l.size() == 1 + 15);
  CHECK(l[15] == "15,0.4,0.6,0.01");
}

TEST_CASE("design --json prints one JSON document", "[cli]") {
  const std::string f = factor_file("three.json", kThree);
  const Result r = design("--design ccd --ccd face --center 2 --factors " + f + " --json");
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out); // throws on anything but one document
  CHECK(j["design"] == "ccd");
  CHECK(j["kind"] == "ccd-face");
  CHECK(j["factors"].size() == 3);
  REQUIRE(j["runs"].size() == 16);
  CHECK(j["runs"][0]["run"] == 1);
  CHECK(j["runs"][0]["values"]["e"] == 0.2);
  CHECK(j["runs"][15]["values"]["mu_pp"].get<double>() == Approx(0.6));
}

TEST_CASE("design table is aligned; lhs is seeded", "[cli]") {
  const std::string f = factor_file("three.json", kThree);
  const Result r = design("--design lhs:8 --seed 4 --factors " + f);
  REQUIRE(r.status == 0);
  const auto l = lines(r.out);
  REQUIRE(l.size() == 3 + 8);
  CHECK(l[0].rfind("lhs: 8 runs, 3 factors", 0) == 0);
  for (std::size_t i = 3; i < l.size(); ++i)
    CHECK(l[i].size() == l[2].size());
  CHECK(design("--design lhs:8 --seed 4 --factors " + f + " --csv").out ==
        design("--design lhs:8 --seed 4 --factors " + f + " --csv").out);
  CHECK(design("--design lhs:8 --seed 4 --factors " + f + " --csv").out !=
        design("--design lhs:8 --seed 5 --factors " + f + " --csv").out);
}

TEST_CASE("design: bad input exits with status 2", "[cli]") {
  const std::string f = factor_file("three.json", kThree);
  const std::string bad = factor_file("bad.json", R"({"factors": [{"name": "e", "low": 1,
      "high": 0.5}]})");
  CHECK(design("--design pb12 --factors " + bad).status == 2);
  CHECK(design("--design pb16 --factors " + f).status == 2);
  CHECK(design("--design bbd --factors " + f + " --ccd face").status == 2);
  CHECK(design("--design pb12 --factors " + f + " --csv --json").status == 2);
  CHECK(design("--design pb12 --factors " + f + " --typo").status == 2);
  CHECK(design("--factors " + f).status == 2);
  CHECK(design("--design ff --factors /nonexistent.json").status == 2);
}
