// Every input the fuzzers found (tests/fuzz/findings/, docs/reliability.md "Malformed input")
// replayed through the reader that failed on it: each must now be refused with an InputError
// that names the file, as the readers document for bad input. A finding added to the folder is
// picked up by its target's name prefix.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include "demcal/engine/scenario.hpp"
#include "demcal/experiments/ft4_parameters.hpp"
#include "demcal/experiments/import.hpp"
#include "demcal/util/error.hpp"

namespace fs = std::filesystem;
namespace ex = demcal::experiments;

namespace {

const fs::path kFindings = fs::path(DEMCAL_SOURCE_DIR) / "tests/fuzz/findings";

/// Reads `file` with the reader of the fuzz target that found it (the part of the name before
/// the first '-').
void read_as_its_target(const std::string& target, const std::string& file) {
  if (target == "scenario") {
    (void)demcal::engine::load_scenario(file);
  } else if (target == "parameters") {
    (void)ex::load_parameters(file);
  } else if (target == "csv") {
    (void)ex::read_csv(file);
  } else {
    FAIL("no reader for the fuzz target '" << target << "' of " << file);
  }
}

} // namespace

TEST_CASE("Every saved fuzzing finding is refused with an input error naming its file",
          "[fuzz][findings]") {
  int replayed = 0;
  for (const auto& entry : fs::directory_iterator(kFindings)) {
    const std::string name = entry.path().filename().string();
    const auto dash = name.find('-');
    if (dash == std::string::npos) continue; // README.md
    const std::string file = entry.path().string();
    INFO(name);
    bool refused = false;
    try {
      read_as_its_target(name.substr(0, dash), file);
    } catch (const demcal::InputError& e) {
      refused = true;
      CHECK(std::string(e.what()).find(file) != std::string::npos);
    }
    CHECK(refused);
    ++replayed;
  }
  CHECK(replayed >= 3);
}

TEST_CASE("A JSON number no double holds is an input error", "[fuzz][findings]") {
  const fs::path file = fs::temp_directory_path() / "demcal_findings_overflow.json";
  { std::ofstream(file) << R"({"format": "demcal-parameters", "radius": 1E400})"; }
  try {
    (void)ex::load_parameters(file.string());
    FAIL("accepted a number beyond the range of a double");
  } catch (const demcal::InputError& e) {
    const std::string what = e.what();
    CHECK(what.find(file.string()) != std::string::npos);
    CHECK(what.find("invalid JSON") != std::string::npos);
  }
  fs::remove(file);
}

TEST_CASE("The CSV reader accepts UTF-8 and refuses other text with its line", "[fuzz][findings]") {
  // "µ" (U+00B5) and "°" (U+00B0) in UTF-8, as a unit column might carry them.
  const auto table = ex::parse_csv("test,unit\n1,\xC2\xB5m\n2,\xC2\xB0"
                                   "C\n",
                                   "ok.csv");
  CHECK(table.rows.size() == 2);
  CHECK(table.rows[0][1] == "\xC2\xB5m");
  // The same signs in Windows-1252, an overlong '/', a UTF-16 surrogate, a code point above
  // U+10FFFF and a sequence cut short at the end of the text.
  const std::string bad[] = {"a,b\n1,\xB5m\n", "a,b\n1,\xC0\xAF\n", "a,b\n1,\xED\xA0\x80\n",
                             "a,b\n1,\xF4\x90\x80\x80\n", "a,b\n1,\xE2\x82"};
  for (const auto& text : bad) {
    INFO(text);
    try {
      (void)ex::parse_csv(text, "bad.csv");
      FAIL("accepted text that is not UTF-8");
    } catch (const demcal::InputError& e) {
      const std::string what = e.what();
      CHECK(what.find("bad.csv: line 2") != std::string::npos);
      CHECK(what.find("not UTF-8") != std::string::npos);
    }
  }
}
