// The observation id grammar and the standard groups.
#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "demcal/diagnosis/diagnose.hpp"
#include "demcal/diagnosis/observations.hpp"
#include "helpers.hpp"

using namespace demcal::diagnosis;
using demcal::diagnosis::testing::input_error;
using demcal::diagnosis::testing::observation;

TEST_CASE("observation ids parse and format back to the same text", "[ids]") {
  for (const std::string id :
       {"ft4/P_32/E_T@100", "ft4/P_32/E_T@7.5", "ft4/P_32/Ef@40/10-20mm", "ft4/P_32/Ef@40/0-2.5mm",
        "ft4/P_32/bulk_density", "mix/dry_P_5_W_6/chroma@60s/p3", "mix/dry_P_5_W_6/chroma@0s/p12",
        "mix/dry_P_5_W_6/rsd@60s", "mix/dry_P_5_W_6/rsd@0.5s", "mix/dry_P_5_W_6/fill_level"})
    CHECK(format_id(parse_id(id)) == id);

  const ObservationId seg = parse_id("ft4/P_32/Ef@40/10-20mm");
  CHECK(seg.kind == Observable::ft4_segment);
  CHECK(seg.subject == "P_32");
  CHECK(seg.tip_speed == 40.0);
  CHECK(seg.depth_from_mm == 10.0);
  CHECK(seg.depth_to_mm == 20.0);
  const ObservationId c = parse_id("mix/wet_P_32_B_30/chroma@120s/p7");
  CHECK(c.kind == Observable::chroma);
  CHECK(c.subject == "wet_P_32_B_30");
  CHECK(c.time_s == 120.0);
  CHECK(c.point == 7);

  // Builders give the canonical spelling; a non-canonical number reads the same value.
  CHECK(ft4_energy_id("P_32", 100) == "ft4/P_32/E_T@100");
  CHECK(ft4_segment_id("P_32", 40, 10, 20) == "ft4/P_32/Ef@40/10-20mm");
  CHECK(bulk_density_id("P_5") == "ft4/P_5/bulk_density");
  CHECK(chroma_id("dry", 60, 3) == "mix/dry/chroma@60s/p3");
  CHECK(rsd_id("dry", 0.25) == "mix/dry/rsd@0.25s");
  CHECK(fill_level_id("dry") == "mix/dry/fill_level");
  CHECK(format_id(parse_id("ft4/P_32/E_T@100.0")) == "ft4/P_32/E_T@100");
}

TEST_CASE("malformed observation ids are refused with the grammar", "[ids]") {
  for (const std::string id : {"",
                               "ft4",
                               "ft4/P_32",
                               "ft4/P_32/E_T",
                               "ft4/P_32/E_T@",
                               "ft4/P_32/E_T@-1",
                               "ft4/P_32/E_T@0",
                               "ft4/P_32/E_T@1e2",
                               "ft4/P_32/E_T@100/x",
                               "ft4/P 32/E_T@100",
                               "ft4//E_T@100",
                               "ft4/P_32/Ef@40",
                               "ft4/P_32/Ef@40/10-20",
                               "ft4/P_32/Ef@40/20-10mm",
                               "ft4/P_32/Ef@40/10mm",
                               "ft4/P_32/density",
                               "mix/dry/chroma@60/p3",
                               "mix/dry/chroma@60s/p0",
                               "mix/dry/chroma@60s/3",
                               "mix/dry/chroma@60s/p01",
                               "mix/dry/chroma@60s",
                               "mix/dry/rsd",
                               "mix/dry/fill_level/x",
                               "lab/dry/fill_level"}) {
    const std::string msg = input_error([&] { parse_id(id); });
    CHECK(msg.find("\"" + id + "\"") != std::string::npos);
    CHECK(msg.find("ft4/<material>/E_T@<v>") != std::string::npos);
  }
  CHECK(input_error([] { ft4_energy_id("P/32", 100); }).find("P/32") != std::string::npos);
  input_error([] { ft4_energy_id("P_32", 0); });
  input_error([] { ft4_segment_id("P_32", 40, 20, 10); });
  input_error([] { chroma_id("dry", 60, 0); });
  input_error([] { rsd_id("dry", -1); });
}

TEST_CASE("standard groups collect tip speeds segments stops regions and the RSD", "[groups]") {
  std::vector<Observation> obs;
  const auto add = [&](const std::string& id) { obs.push_back(observation(id, 1, 1, 0.1)); };
  add("ft4/P_32/E_T@100");       // 0
  add("ft4/P_32/E_T@40");        // 1
  add("ft4/P_32/Ef@40/0-10mm");  // 2
  add("ft4/P_32/Ef@40/10-20mm"); // 3
  add("ft4/P_32/bulk_density");  // 4
  for (int p = 1; p <= 8; ++p)   // 5..12
    add(chroma_id("dry", 60, p));
  for (int p = 1; p <= 8; ++p) // 13..20
    add(chroma_id("dry", 120, p));
  add("mix/dry/rsd@60s");    // 21
  add("mix/dry/rsd@120s");   // 22
  add("mix/dry/fill_level"); // 23
  add("ft4/P_14/E_T@100");   // 24

  const std::vector<Group> g = standard_groups(obs);
  std::vector<std::string> names;
  for (const Group& x : g)
    names.push_back(x.name);
  CHECK(names == std::vector<std::string>{"ft4/P_32/E_T@100", "ft4/P_32/E_T@40", "ft4/P_32/Ef@40",
                                          "ft4/P_32/bulk_density", "mix/dry/chroma@60s",
                                          "mix/dry/chroma/end", "mix/dry/chroma/central",
                                          "mix/dry/chroma@120s", "mix/dry/rsd",
                                          "mix/dry/fill_level", "ft4/P_14/E_T@100"});
  CHECK(g[0].members == std::vector<std::size_t>{0});
  CHECK(g[2].members == std::vector<std::size_t>{2, 3});
  CHECK(g[4].members == std::vector<std::size_t>{5, 6, 7, 8, 9, 10, 11, 12});
  CHECK(g[5].members == std::vector<std::size_t>{5, 6, 11, 12, 13, 14, 19, 20}); // points 1 2 7 8
  CHECK(g[6].members == std::vector<std::size_t>{7, 8, 9, 10, 15, 16, 17, 18});  // points 3-6
  CHECK(g[8].members == std::vector<std::size_t>{21, 22});
  CHECK(g[10].members == std::vector<std::size_t>{24});

  // Another central set moves points between the regions.
  const std::vector<Group> narrow = standard_groups(obs, {4, 5});
  CHECK(narrow[6].name == "mix/dry/chroma/central");
  CHECK(narrow[6].members == std::vector<std::size_t>{8, 9, 16, 17});
  CHECK(narrow[5].members.size() == 12);

  obs.push_back(observation("ft4/P_32/E_T@100.0", 1, 1, 0.1));
  CHECK(input_error([&] { standard_groups(obs); }).find("twice") != std::string::npos);
  obs.back().id = "ft4/P_32/flow";
  input_error([&] { standard_groups(obs); });
}

TEST_CASE("observations are validated before the statistics use them", "[groups]") {
  std::vector<Observation> ok = {observation("a", 1, 2, 0.1), observation("b", 0, 0, 0, 0, 0, 1)};
  validate_observations(ok);
  auto bad = ok;
  bad[1].id = ok[0].id;
  CHECK(input_error([&] { validate_observations(bad); }).find("twice") != std::string::npos);
  bad = ok;
  bad[0].u_seed = -1;
  CHECK(input_error([&] { validate_observations(bad); }).find("u_seed") != std::string::npos);
  bad = ok;
  bad[0].predicted = NAN;
  input_error([&] { validate_observations(bad); });
  bad = ok;
  bad[0].u_meas = 0;
  CHECK(input_error([&] { validate_observations(bad); }).find("every uncertainty") !=
        std::string::npos);
  bad = ok;
  bad[0].id.clear();
  input_error([&] { validate_observations(bad); });
}

TEST_CASE("the presets' u_num follow the convergence tables at micro", "[components]") {
  // docs/ft4.md (bulk density 3.4 % from micro to quick) and docs/mixer.md (the dry baseline:
  // chroma 24 %, RSD 14 %, fill level 23 %); E_T and E_f an estimate of 15 %.
  CHECK(preset_u_num("micro", Observable::ft4_energy) == 0.15);
  CHECK(preset_u_num("micro", Observable::ft4_segment) == 0.15);
  CHECK(preset_u_num("micro", Observable::bulk_density) == 0.034);
  CHECK(preset_u_num("micro", Observable::chroma) == 0.24);
  CHECK(preset_u_num("micro", Observable::rsd) == 0.14);
  CHECK(preset_u_num("micro", Observable::fill_level) == 0.23);
  for (Observable k : {Observable::ft4_energy, Observable::chroma, Observable::fill_level}) {
    CHECK(preset_u_num("quick", k) == 0.08);
    CHECK(preset_u_num("standard", k) == 0.04);
    CHECK(preset_u_num("paper", k) == 0.02);
  }
}
