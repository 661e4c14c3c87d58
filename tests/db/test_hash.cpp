// SHA-256 and the canonical JSON behind every configuration hash. The expected digests were
// produced by coreutils' sha256sum, independently of demcal.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>

#include "demcal/db/hash.hpp"
#include "demcal/db/records.hpp"
#include "demcal/util/error.hpp"

using demcal::db::canonical_hash;
using demcal::db::canonical_json;
using demcal::db::sha256_hex;
using demcal::db::shortest_number;
using json = nlohmann::json;

TEST_CASE("sha256 matches the FIPS 180-4 examples", "[db][hash]") {
  CHECK(sha256_hex("") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  CHECK(sha256_hex("abc") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  CHECK(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq") ==
        "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  CHECK(sha256_hex(std::string(1000000, 'a')) ==
        "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST_CASE("sha256 pads correctly around the block boundaries", "[db][hash]") {
  // 55 bytes is the longest message whose padding fits one block; 56..63 spill into a second;
  // 64 and 65 straddle a whole block.
  CHECK(sha256_hex(std::string(55, 'x')) ==
        "d5e285683cd4efc02d021a5c62014694958901005d6f71e89e0989fac77e4072");
  CHECK(sha256_hex(std::string(56, 'x')) ==
        "04c26261370ee7541549d16dee320c723e3fd14671e66a099afe0a377c16888e");
  CHECK(sha256_hex(std::string(63, 'x')) ==
        "75220b47218278e656f2013bb8f0c455a25eaf01e86c64924e9d48d89776d6f2");
  CHECK(sha256_hex(std::string(64, 'x')) ==
        "7ce100971f64e7001e8fe5a51973ecdfe1ced42befe7ee8d5fd6219506b5393c");
  CHECK(sha256_hex(std::string(65, 'x')) ==
        "9537c5fdf120482f7d58d25e9ed583f52c02b4e304ea814db1633ad565aed7e9");
  CHECK(sha256_hex(std::string(128, 'x')) ==
        "24da1b81d0b16df6428eee73c69fcb2a93c76bc6df706f0c6670fe6bfe800464");
  // Bytes above 0x7f must not be sign-extended.
  CHECK(sha256_hex("h\xc3\xa9llo") ==
        "3c48591d8d098a4538f5e013dfcf406e948eac4d3277b10bf614e295d6068179");
}

TEST_CASE("canonical JSON sorts keys and drops whitespace", "[db][hash]") {
  const json a = json::parse(R"({"b": [1, 2, {"z": null, "a": true}], "a": "x"})");
  CHECK(canonical_json(a) == R"({"a":"x","b":[1,2,{"a":true,"z":null}]})");
  // Key order of the source text is irrelevant; array order is not.
  const json b = json::parse(R"({"a": "x", "b": [1, 2, {"a": true, "z": null}]})");
  CHECK(canonical_json(a) == canonical_json(b));
  CHECK(canonical_json(json::parse("[2,1]")) != canonical_json(json::parse("[1,2]")));
}

TEST_CASE("canonical JSON writes numbers by value", "[db][hash]") {
  CHECK(canonical_json(json(3)) == "3");
  CHECK(canonical_json(json(3.0)) == "3");
  CHECK(canonical_json(json::parse("3.0e0")) == "3");
  CHECK(canonical_json(json(-0.0)) == "0");
  CHECK(canonical_json(json(0.1)) == "0.1");
  CHECK(canonical_json(json(1.0 / 3.0)) == "0.3333333333333333");
  CHECK(canonical_json(json(2.5e-8)) == "2.5e-08");
  CHECK(canonical_json(json(1e300)) == "1e+300");
  CHECK(canonical_json(json(9007199254740992.0)) == "9007199254740992");
  CHECK(canonical_json(json(std::uint64_t{18446744073709551615ULL})) == "18446744073709551615");
  CHECK(canonical_json(json(std::int64_t{-42})) == "-42");
  // Every text reads back to the same double.
  for (double v : {0.1, 1.0 / 3.0, 2.5e-8, 6.02214076e23, -1.5e-300, 0.30000000000000004})
    CHECK(json::parse(canonical_json(json(v))).get<double>() == v);
}

TEST_CASE("canonical JSON escapes strings as JSON requires", "[db][hash]") {
  CHECK(canonical_json(json("a\"b\\c\n\x01")) == R"("a\"b\\c\n\u0001")");
  CHECK(canonical_json(json("h\xc3\xa9llo")) == "\"h\xc3\xa9llo\"");
  CHECK(canonical_json(json{{"k\"ey", 1}}) == R"({"k\"ey":1})");
}

TEST_CASE("canonical JSON refuses non-finite numbers and names their path", "[db][hash]") {
  json j = {{"experiment", {{"walls", {1.0, std::numeric_limits<double>::quiet_NaN()}}}}};
  REQUIRE_THROWS_AS(canonical_json(j), demcal::InputError);
  REQUIRE_THROWS_WITH(canonical_json(j), Catch::Contains("/experiment/walls/1"));
  CHECK_THROWS_AS(canonical_json(json(std::numeric_limits<double>::infinity())),
                  demcal::InputError);
}

TEST_CASE("shortest_number is the shortest exact text", "[db][hash]") {
  CHECK(shortest_number(0.1) == "0.1");
  CHECK(shortest_number(100.0) == "100");
  CHECK(shortest_number(123456.0) == "123456");
  CHECK(shortest_number(1e16) == "10000000000000000");
  CHECK(shortest_number(1e20) == "1e+20");
  CHECK(shortest_number(1e-5) == "1e-05");
  CHECK(shortest_number(0.0001) == "0.0001");
  CHECK(shortest_number(0.0) == "0");
  CHECK(shortest_number(0.30000000000000004) == "0.30000000000000004");
  CHECK(shortest_number(-2.5) == "-2.5");
  CHECK(shortest_number(std::nan("")) == "nan");
  CHECK(shortest_number(-std::numeric_limits<double>::infinity()) == "-inf");
}

TEST_CASE("the run configuration hash is pinned", "[db][hash]") {
  // A change to RunSpec::config() or to the canonical form would orphan every stored run (their
  // hashes would no longer be found), so both the text and its digest are fixed here.
  demcal::db::RunSpec s;
  s.parameters = {{"rolling_friction", 0.1}, {"friction", 0.3}};
  s.experiment = {{"particles", 2000},
                  {"geometry", {{"drum_radius", 0.05}}},
                  {"material", {{"name", "lactose"}, {"density", 1540.0}}}};
  s.experiment_kind = "angle_of_repose";
  s.material = "lactose";
  s.fidelity = "coarse";
  s.seed = 1;
  CHECK(canonical_json(s.config()) ==
        R"({"experiment":{"geometry":{"drum_radius":0.05},"material":{"density":1540,)"
        R"("name":"lactose"},"particles":2000},"experiment_kind":"angle_of_repose",)"
        R"("fidelity":"coarse","material":"lactose","parameters":{"friction":0.3,)"
        R"("rolling_friction":0.1},"seed":1})");
  CHECK(s.config_hash() == "6bc093516b8915452a6b505d663d12e71a55762f4c43a5c2fd1088398e33932c");
  CHECK(s.config_hash() == canonical_hash(s.config()));

  SECTION("every part of the configuration changes the hash") {
    const std::string base = s.config_hash();
    auto changed = [&](auto mutate) {
      demcal::db::RunSpec t = s;
      mutate(t);
      return t.config_hash();
    };
    CHECK(changed([](auto& t) { t.seed = 2; }) != base);
    CHECK(changed([](auto& t) { t.parameters["friction"] = 0.30000000000000004; }) != base);
    CHECK(changed([](auto& t) { t.experiment["particles"] = 2001; }) != base);
    CHECK(changed([](auto& t) { t.fidelity = "fine"; }) != base);
    CHECK(changed([](auto& t) { t.material = "mcc"; }) != base);
    CHECK(changed([](auto& t) { t.experiment_kind = "shear_cell"; }) != base);
    // ...while an integral value written as a double is the same configuration.
    CHECK(changed([](auto& t) { t.experiment["particles"] = 2000.0; }) == base);
  }
}
