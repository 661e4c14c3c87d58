// Factor coding, factor files and derived quantities.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "demcal/doe/design.hpp"
#include "demcal/doe/factor.hpp"
#include "demcal/util/error.hpp"

using demcal::InputError;
using namespace demcal::doe;

namespace {

// Writes `text` to a fresh file under the system temp directory and returns its path.
std::string write_temp(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "demcal_test_doe";
  std::filesystem::create_directories(dir);
  const auto path = dir / name;
  std::ofstream(path) << text;
  return path.string();
}

// Runs `f` and returns the InputError message; fails the test when nothing is thrown.
template <class F> std::string input_error(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  FAIL("expected an InputError");
  return {};
}

} // namespace

TEST_CASE("linear coding maps [low, high] onto [-1, 1] and back", "[factor]") {
  const Factor f{"mu_pp", 0.2, 0.8, Scale::linear};
  CHECK(f.encode(0.2) == -1.0);
  CHECK(f.encode(0.8) == 1.0);
  CHECK(f.encode(0.5) == Approx(0.0).margin(1e-15));
  CHECK(f.encode(0.35) == Approx(-0.5));
  CHECK(f.encode(1.1) == Approx(2.0)); // outside the box maps outside [-1, 1]
  // The bounds decode exactly, so a two-level design prints the user's numbers.
  CHECK(f.decode(-1.0) == 0.2);
  CHECK(f.decode(1.0) == 0.8);
  CHECK(f.decode(0.0) == Approx(0.5));
  for (double v : {0.2, 0.23, 0.5, 0.61, 0.8, -3.0, 7.5})
    CHECK(f.decode(f.encode(v)) == Approx(v).epsilon(1e-14));
  for (double x : {-1.682, -1.0, -0.3, 0.0, 0.7, 1.0, 1.682})
    CHECK(f.encode(f.decode(x)) == Approx(x).margin(1e-14));
}

TEST_CASE("log coding codes log10 of the value", "[factor]") {
  const Factor f{"dgamma", 1e-3, 1e-1, Scale::log};
  CHECK(f.encode(1e-3) == Approx(-1.0));
  CHECK(f.encode(1e-1) == Approx(1.0));
  CHECK(f.encode(1e-2) == Approx(0.0).margin(1e-14)); // geometric mean is the centre
  CHECK(f.encode(std::sqrt(10.0) * 1e-3) == Approx(-0.5));
  CHECK(f.decode(-1.0) == 1e-3);
  CHECK(f.decode(1.0) == 1e-1);
  CHECK(f.decode(0.0) == Approx(1e-2).epsilon(1e-14));
  CHECK(f.decode(0.5) == Approx(std::pow(10.0, -1.5)).epsilon(1e-14));
  for (double v : {1e-3, 2.5e-3, 1e-2, 0.05, 0.1, 3.0})
    CHECK(f.decode(f.encode(v)) == Approx(v).epsilon(1e-13));
  CHECK_THROWS_AS(f.encode(0.0), InputError);
  CHECK_THROWS_AS(f.encode(-1.0), InputError);
}

TEST_CASE("FactorSpace encodes and decodes points and matrices", "[factor]") {
  const FactorSpace s({{"e", 0.2, 0.6, Scale::linear}, {"f0", 1e-6, 1e-4, Scale::log}});
  Eigen::VectorXd x(2);
  x << 0.5, -0.5;
  const Eigen::VectorXd v = s.decode(x);
  CHECK(v(0) == Approx(0.5));
  CHECK(v(1) == Approx(std::pow(10.0, -5.5)));
  CHECK((s.encode(v) - x).cwiseAbs().maxCoeff() < 1e-14);
  const Design d = full_factorial(2);
  const Eigen::MatrixXd nat = s.decode_rows(d.coded);
  CHECK(nat(0, 0) == 0.2);
  CHECK(nat(0, 1) == 1e-6);
  CHECK(nat(3, 0) == 0.6);
  CHECK(nat(3, 1) == 1e-4);
  CHECK((s.encode_rows(nat) - d.coded).cwiseAbs().maxCoeff() < 1e-14);
  CHECK(s.index("f0") == 1);
  CHECK_FALSE(s.find("rho_s"));
  CHECK_THROWS_WITH(s.index("rho_s"), Catch::Contains("e, f0"));
}

TEST_CASE("factor file is read and round-trips through JSON", "[factor][file]") {
  const std::string file = write_temp("factors_ok.json", R"({"factors": [
      {"name": "e", "low": 0.2, "high": 0.6, "scale": "linear"},
      {"name": "mu_pp", "low": 0.3, "high": 0.9},
      {"name": "Δγ", "low": 0.001, "high": 0.1, "scale": "log"}]})");
  const FactorSpace s = FactorSpace::load(file);
  REQUIRE(s.size() == 3);
  CHECK(s.names() == std::vector<std::string>{"e", "mu_pp", "Δγ"});
  CHECK(s[1].scale == Scale::linear); // default scale
  CHECK(s[2].scale == Scale::log);
  CHECK(s[2].low == 0.001);
  const FactorSpace back = FactorSpace::from_json(s.to_json(), "round trip");
  CHECK(back == s);
}

TEST_CASE("factor file errors name the file, the JSON path and the allowed range",
          "[factor][file]") {
  SECTION("inverted bounds") {
    const std::string f = write_temp("inverted.json", R"({"factors": [
        {"name": "e", "low": 0.2, "high": 0.6}, {"name": "mu", "low": 0.5, "high": 0.4}]})");
    const std::string m = input_error([&] { FactorSpace::load(f); });
    CHECK_THAT(m, Catch::Contains(f) && Catch::Contains("/factors/1/high") &&
                      Catch::Contains("allowed: > 0.5"));
  }
  SECTION("equal bounds") {
    const std::string f = write_temp("equal.json", R"({"factors": [{"name": "e", "low": 0.3,
        "high": 0.3}]})");
    CHECK_THAT(input_error([&] { FactorSpace::load(f); }),
               Catch::Contains("/factors/0/high") && Catch::Contains("> 0.3"));
  }
  SECTION("log scale with a non-positive low bound") {
    const std::string f = write_temp("log0.json", R"({"factors": [{"name": "g", "low": 0,
        "high": 1, "scale": "log"}]})");
    const std::string m = input_error([&] { FactorSpace::load(f); });
    CHECK_THAT(m, Catch::Contains(f) && Catch::Contains("/factors/0/low") &&
                      Catch::Contains("allowed: > 0"));
  }
  SECTION("duplicate names") {
    const std::string f = write_temp("dup.json", R"({"factors": [{"name": "e", "low": 0,
        "high": 1}, {"name": "e", "low": 1, "high": 2}]})");
    const std::string m = input_error([&] { FactorSpace::load(f); });
    CHECK_THAT(m, Catch::Contains("/factors/1/name") && Catch::Contains("duplicate") &&
                      Catch::Contains("/factors/0"));
  }
  SECTION("unknown key in a factor") {
    const std::string f = write_temp("unknown.json", R"({"factors": [{"name": "e", "low": 0,
        "high": 1, "hihg": 2}]})");
    const std::string m = input_error([&] { FactorSpace::load(f); });
    CHECK_THAT(m, Catch::Contains("/factors/0/hihg") && Catch::Contains("allowed: name, low"));
  }
  SECTION("unknown top-level key") {
    const std::string f = write_temp("unknown_top.json", R"({"factor": []})");
    CHECK_THAT(input_error([&] { FactorSpace::load(f); }), Catch::Contains("/factor"));
  }
  SECTION("unknown scale") {
    const std::string f = write_temp("scale.json", R"({"factors": [{"name": "e", "low": 0,
        "high": 1, "scale": "ln"}]})");
    CHECK_THAT(input_error([&] { FactorSpace::load(f); }),
               Catch::Contains("/factors/0/scale") && Catch::Contains("linear, log"));
  }
  SECTION("names that would break term names or CSV headers") {
    for (const char* bad : {"a*b", "x^2", "a b", "run", "1", ""}) {
      const std::string f = write_temp("badname.json", std::string(R"({"factors": [{"name": ")") +
                                                           bad + R"(", "low": 0, "high": 1}]})");
      CHECK_THAT(input_error([&] { FactorSpace::load(f); }), Catch::Contains("/factors/0/name"));
    }
  }
  SECTION("empty factor list and missing file") {
    const std::string f = write_temp("empty.json", R"({"factors": []})");
    CHECK_THAT(input_error([&] { FactorSpace::load(f); }), Catch::Contains("at least 1"));
    CHECK_THAT(input_error([] { FactorSpace::load("/nonexistent/factors.json"); }),
               Catch::Contains("/nonexistent/factors.json"));
  }
}

TEST_CASE("programmatic factor spaces are validated too", "[factor]") {
  CHECK_THROWS_AS(FactorSpace({{"e", 0.6, 0.2, Scale::linear}}), InputError);
  CHECK_THROWS_AS(FactorSpace({{"e", -1.0, 1.0, Scale::log}}), InputError);
  CHECK_THROWS_AS(FactorSpace({{"e", 0, 1, Scale::linear}, {"e", 0, 2, Scale::linear}}),
                  InputError);
  CHECK_THROWS_AS(FactorSpace({{"e", 0, NAN, Scale::linear}}), InputError);
}

TEST_CASE("derived quantity: wall friction as a bounded ratio times particle friction",
          "[factor][derived]") {
  // The seed's chi = mu_pg / mu_pp <= 1: the design varies chi and mu_pp, the simulation gets
  // mu_pg = chi * mu_pp, which can then never exceed mu_pp.
  const FactorSpace s({{"mu_pp", 0.3, 0.9, Scale::linear}, {"chi", 0.2, 1.0, Scale::linear}},
                      {{"mu_pg", DerivedKind::product, {"chi", "mu_pp"}, 1.0}});
  CHECK(s.physical_names() == std::vector<std::string>{"mu_pp", "chi", "mu_pg"});
  const Design d = full_factorial(2, 1);
  const Eigen::MatrixXd nat = s.decode_rows(d.coded);
  for (Eigen::Index r = 0; r < nat.rows(); ++r) {
    const std::vector<double> p = s.physical(nat.row(r).transpose());
    REQUIRE(p.size() == 3);
    CHECK(p[2] == Approx(nat(r, 0) * nat(r, 1)));
    CHECK(p[2] <= p[0]);
  }
  // Corner (mu_pp high, chi low) gives 0.9 * 0.2.
  CHECK(s.physical(nat.row(1).transpose())[2] == Approx(0.18));
  CHECK_NOTHROW(s.check_points(nat, "ff"));

  // A ratio factor whose range exceeds its bound is refused when the space is built ...
  CHECK_THROWS_WITH(
      FactorSpace({{"mu_pp", 0.3, 0.9, Scale::linear}, {"chi", 0.2, 1.2, Scale::linear}},
                  {{"mu_pg", DerivedKind::product, {"chi", "mu_pp"}, 1.0}}),
      Catch::Contains("chi") && Catch::Contains("[0, 1]"));
  // ... and rotatable CCD star points that push chi above 1 are refused per run.
  const Eigen::MatrixXd star = s.decode_rows(central_composite(2, CcdType::rotatable).coded);
  CHECK_THROWS_WITH(s.check_points(star, "ccd rotatable"),
                    Catch::Contains("ccd rotatable run") && Catch::Contains("\"chi\""));
  CHECK_NOTHROW(s.check_points(s.decode_rows(central_composite(2, CcdType::face).coded), "ccd"));
  // Operands must be factors; names must not clash.
  CHECK_THROWS_AS(FactorSpace({{"mu_pp", 0.3, 0.9, Scale::linear}},
                              {{"mu_pg", DerivedKind::product, {"chi", "mu_pp"}, 1.0}}),
                  InputError);
  CHECK_THROWS_AS(FactorSpace({{"mu_pp", 0.3, 0.9, Scale::linear}},
                              {{"mu_pp", DerivedKind::product, {"mu_pp", "mu_pp"}, {}}}),
                  InputError);
}

TEST_CASE("derived quantities in a factor file", "[factor][derived][file]") {
  const std::string ok = write_temp("derived_ok.json", R"({"factors": [
      {"name": "mu_pp", "low": 0.3, "high": 0.9},
      {"name": "chi", "low": 0.2, "high": 1.0},
      {"name": "psi", "low": 0.2, "high": 1.0}],
    "derived": [
      {"name": "mu_pg", "kind": "product", "operands": ["chi", "mu_pp"], "ratio_max": 1},
      {"name": "mu_pb", "operands": ["psi", "mu_pp"], "ratio_max": 1}]})");
  const FactorSpace s = FactorSpace::load(ok);
  REQUIRE(s.derived().size() == 2);
  CHECK(s.derived()[1].name == "mu_pb");
  CHECK(s.derived()[1].ratio_max == 1.0);
  CHECK(FactorSpace::from_json(s.to_json(), "rt") == s);

  const std::string high = write_temp("derived_high.json", R"({"factors": [
      {"name": "mu_pp", "low": 0.3, "high": 0.9}, {"name": "chi", "low": 0.2, "high": 1.5}],
    "derived": [{"name": "mu_pg", "operands": ["chi", "mu_pp"], "ratio_max": 1}]})");
  CHECK_THAT(input_error([&] { FactorSpace::load(high); }),
             Catch::Contains(high) && Catch::Contains("/factors/1/high") &&
                 Catch::Contains("<= 1") && Catch::Contains("/derived/0/ratio_max"));

  const std::string op = write_temp("derived_op.json", R"({"factors": [
      {"name": "mu_pp", "low": 0.3, "high": 0.9}],
    "derived": [{"name": "mu_pg", "operands": ["chi", "mu_pp"]}]})");
  CHECK_THAT(input_error([&] { FactorSpace::load(op); }),
             Catch::Contains("/derived/0/operands/0") && Catch::Contains("not a factor"));

  const std::string kind = write_temp("derived_kind.json", R"({"factors": [
      {"name": "a", "low": 0.3, "high": 0.9}, {"name": "b", "low": 1, "high": 2}],
    "derived": [{"name": "c", "kind": "sum", "operands": ["a", "b"]}]})");
  CHECK_THAT(input_error([&] { FactorSpace::load(kind); }),
             Catch::Contains("/derived/0/kind") && Catch::Contains("product"));
}
