// The --holdout grammar, its globs, the split of the observations and part 2's folds.
#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "demcal/diagnosis/holdout.hpp"
#include "helpers.hpp"

using namespace demcal::diagnosis;
using demcal::diagnosis::testing::input_error;
using demcal::diagnosis::testing::observation;

namespace {

std::vector<Observation> campaign() {
  std::vector<Observation> obs;
  for (const std::string id :
       {"ft4/P_32/E_T@100", "ft4/P_32/E_T@40", "ft4/P_32/Ef@40/0-10mm", "ft4/P_32/Ef@40/10-20mm",
        "ft4/P_32/bulk_density", "ft4/P_14/E_T@100", "ft4/P_14/bulk_density",
        "mix/dry/chroma@60s/p1", "mix/dry/chroma@60s/p3", "mix/dry/rsd@60s", "mix/dry/fill_level"})
    obs.push_back(observation(id, 1, 1, 0.1));
  return obs;
}

} // namespace

TEST_CASE("globs match within and across segments", "[glob]") {
  CHECK(glob_match("ft4/*/E_T@100", "ft4/P_32/E_T@100"));
  CHECK_FALSE(glob_match("ft4/*/E_T@100", "ft4/P_32/E_T@1000"));
  CHECK_FALSE(glob_match("ft4/*", "ft4/P_32/E_T@100")); // '*' stays in one segment
  CHECK(glob_match("ft4/**", "ft4/P_32/E_T@100"));
  CHECK(glob_match("ft4/P_32/Ef@40/*", "ft4/P_32/Ef@40/10-20mm"));
  CHECK(glob_match("mix/**/p?", "mix/dry/chroma@60s/p3"));
  CHECK_FALSE(glob_match("mix/**/p?", "mix/dry/chroma@60s/p12"));
  CHECK(glob_match("**", "anything/at/all"));
  CHECK(glob_match("ft4/P_3?/E_T@*", "ft4/P_32/E_T@7.5"));
  CHECK_FALSE(glob_match("ft4/P_3?/E_T@100", "ft4/P_3/E_T@100"));
  CHECK_FALSE(glob_match("a?b", "a/b")); // '?' is not '/'
  CHECK(glob_match("*E_T*", "E_T@100"));
  CHECK(glob_match("ft4/P_32/E_T@100", "ft4/P_32/E_T@100"));
  CHECK_FALSE(glob_match("", "x"));
}

TEST_CASE("the default holdout calibrates E_T at 100 mm/s and the bulk density", "[holdout]") {
  const std::vector<Observation> obs = campaign();
  const HoldoutSplit s = split_observations(obs, default_holdout_spec());
  CHECK(s.calibrate == std::vector<std::size_t>{0, 4, 5, 6});
  CHECK(s.holdout == std::vector<std::size_t>{1, 2, 3, 7, 8, 9, 10});
  CHECK(s.ignored.empty());
  CHECK(s.unmatched_patterns.empty());
  CHECK(role_of(default_holdout_spec(), "mix/dry/rsd@60s") == Role::holdout);
}

TEST_CASE("later holdout clauses override earlier ones", "[holdout]") {
  const std::vector<Observation> obs = campaign();
  const HoldoutSpec spec = parse_holdout(
      " calibrate = ft4/*/E_T@* ; holdout=ft4/P_14/**,mix/dry/fill_level;ignore=mix/**/p1;"
      "calibrate=ft4/P_14/bulk_density");
  const HoldoutSplit s = split_observations(obs, spec);
  CHECK(s.calibrate == std::vector<std::size_t>{0, 1, 4, 6});
  CHECK(s.holdout == std::vector<std::size_t>{2, 3, 5, 8, 9, 10});
  CHECK(s.ignored == std::vector<std::size_t>{7});
  REQUIRE(spec.rules.size() == 7);
  CHECK_FALSE(spec.rules[0].from_user);
  CHECK(spec.rules[2].pattern == "ft4/*/E_T@*");
  CHECK(spec.rules[2].role == Role::calibrate);
  CHECK(spec.rules[5].role == Role::ignore);
  CHECK(std::string(to_string(spec.rules[3].role)) == "holdout");

  const HoldoutSplit typo = split_observations(obs, parse_holdout("holdout=ft4/P_99/**"));
  CHECK(typo.unmatched_patterns == std::vector<std::string>{"ft4/P_99/**"});
}

TEST_CASE("holdout syntax errors name the position and the keywords", "[holdout]") {
  const auto error = [](const std::string& spec) {
    const std::string msg = input_error([&] { parse_holdout(spec); });
    CHECK(msg.find("calibrate, holdout, ignore") != std::string::npos);
    return msg;
  };
  std::string m = error("calbrate=ft4/**");
  CHECK(m.find("character 1 (\"calbrate\")") != std::string::npos);
  CHECK(m.find("unknown keyword") != std::string::npos);
  m = error("calibrate=ft4/**;holdout");
  CHECK(m.find("character 18 (\"holdout\")") != std::string::npos);
  CHECK(m.find("KEYWORD=PATTERN") != std::string::npos);
  m = error("holdout=ft4/**,");
  CHECK(m.find("character 16") != std::string::npos);
  CHECK(m.find("empty pattern") != std::string::npos);
  m = error("holdout=ft4/P 32/**");
  CHECK(m.find("character 14") != std::string::npos);
  CHECK(m.find("' '") != std::string::npos);
  m = error("holdout=ft4/***");
  CHECK(m.find("'***'") != std::string::npos);
  m = error("holdout=ft4//x");
  CHECK(m.find("empty segment") != std::string::npos);
  m = error("holdout=ft4/**;");
  CHECK(m.find("character 15 (\";\")") != std::string::npos);
  CHECK(m.find("empty clause") != std::string::npos);
  m = error("=ft4/**");
  CHECK(m.find("missing keyword") != std::string::npos);
  m = error("   ");
  CHECK(m.find("empty specification") != std::string::npos);
  error("holdout=ft4/$");
}

TEST_CASE("part 2 leaves one held-out group out in turn", "[part2]") {
  const std::vector<Observation> obs = campaign();
  const HoldoutSplit s = split_observations(obs, default_holdout_spec());
  const std::vector<Fold> folds = split_for_part2(obs, s);
  std::vector<std::string> names;
  for (const Fold& f : folds)
    names.push_back(f.test_group);
  CHECK(names == std::vector<std::string>{"ft4/P_32/E_T@40", "ft4/P_32/Ef@40", "mix/dry/chroma@60s",
                                          "mix/dry/chroma/end", "mix/dry/chroma/central",
                                          "mix/dry/rsd", "mix/dry/fill_level"});
  CHECK(folds[1].test == std::vector<std::size_t>{2, 3});
  CHECK(folds[1].fit == std::vector<std::size_t>{1, 7, 8, 9, 10});
  CHECK(folds[2].test == std::vector<std::size_t>{7, 8});
  CHECK(folds[3].test == std::vector<std::size_t>{7});
  CHECK(folds[3].fit == std::vector<std::size_t>{1, 2, 3, 8, 9, 10});

  const Part2Split by_pattern = parse_part2_split("test=mix/**");
  const std::vector<Fold> one = split_for_part2(obs, s, by_pattern);
  REQUIRE(one.size() == 1);
  CHECK(one[0].test == std::vector<std::size_t>{7, 8, 9, 10});
  CHECK(one[0].fit == std::vector<std::size_t>{1, 2, 3});
  CHECK(parse_part2_split(" leave-one-group-out ").kind == Part2Split::Kind::leave_one_group_out);
}

TEST_CASE("part 2 refuses splits without held-out data or without a test part", "[part2]") {
  const std::vector<Observation> obs = campaign();
  const HoldoutSplit none = split_observations(obs, parse_holdout("calibrate=**"));
  CHECK(input_error([&] { split_for_part2(obs, none); }).find("no held-out data") !=
        std::string::npos);
  const HoldoutSplit s = split_observations(obs, default_holdout_spec());
  CHECK(input_error([&] {
          split_for_part2(obs, s, parse_part2_split("test=ft4/P_99/**"));
        }).find("no test part") != std::string::npos);
  CHECK(input_error([&] {
          split_for_part2(obs, s, parse_part2_split("test=**"));
        }).find("no fitting part") != std::string::npos);
  // One held-out group: leaving it out leaves nothing to fit on.
  const HoldoutSplit single =
      split_observations(obs, parse_holdout("calibrate=**;holdout=mix/dry/rsd@60s"));
  CHECK(input_error([&] { split_for_part2(obs, single); }).find("single group") !=
        std::string::npos);
  CHECK(input_error([] { parse_part2_split("tset=mix/**"); }).find("character 1") !=
        std::string::npos);
  input_error([] { parse_part2_split("test="); });
}
