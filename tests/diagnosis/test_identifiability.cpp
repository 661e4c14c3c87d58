// Identifiability (identifiability.hpp, Eq. 10) on hand-computed cases: which measurement
// separates parameter sets that fit the calibration data equally well, and the pairwise reading
// of the separation.
#include <catch2/catch.hpp>
#include <map>
#include <string>
#include <vector>

#include "demcal/diagnosis/distributions.hpp"
#include "demcal/diagnosis/identifiability.hpp"
#include "helpers.hpp"

using namespace demcal::diagnosis;
using demcal::diagnosis::testing::input_error;

namespace {

Observation observation(const std::string& id, double u_meas, double u_seed = 0.0) {
  Observation o;
  o.id = id;
  o.measured = 100.0;
  o.predicted = 100.0;
  o.u_meas = u_meas;
  o.u_seed = u_seed;
  o.u_input = 5.0; // the sets' own spread: not part of the u of Eq. 10
  return o;
}

} // namespace

TEST_CASE("the held-out measurement the sets predict differently separates them", "[unit]") {
  const std::vector<Observation> obs = {
      observation(ft4_energy_id("P", 100), 1.0),         // 0: calibration
      observation(bulk_density_id("P"), 3.0, 4.0),       // 1: calibration, u = 5
      observation(ft4_energy_id("P", 10), 0.6, 0.8),     // 2: u = 1
      observation(ft4_segment_id("P", 40, 0, 10), 1.0),  // 3
      observation(ft4_segment_id("P", 40, 10, 20), 1.0), // 4
      observation(chroma_id("dry", 6, 1), 1.0),          // 5
      observation(rsd_id("dry", 6), 1.0),                // 6
      observation(fill_level_id("dry"), 1.0)};           // 7: no spread
  const std::map<std::string, std::vector<double>> sets = {
      {obs[0].id, {100.0, 100.1}}, // sd 0.0707: the sets fit the calibration alike
      {obs[1].id, {900.0, 901.0}}, // sd 0.707 over u 5
      {obs[2].id, {100.0, 110.0}}, // sd 7.07 over u 1: X = 50
      {obs[3].id, {20.0, 20.5}},   // sd 0.354 each: X = 0.25 for the shape
      {obs[4].id, {30.0, 30.5}},   {obs[5].id, {10.0, 12.0}}, // sd 1.414: X = 2 + 0.5 at the stop
      {obs[6].id, {0.2, 1.2}},     {obs[7].id, {15.0}}};      // one set: no spread
  const Identifiability r = identifiability(obs, sets, {0, 1});
  CHECK(r.sets == 2);
  CHECK_FALSE(r.unique);
  CHECK(r.best == "ft4/P/E_T@10");
  REQUIRE(r.measurements.size() == 5);
  CHECK(r.measurements[0].measurement == "ft4/P/E_T@10");
  CHECK(r.measurements[0].kind == "tip_speed");
  CHECK(r.measurements[0].separation == Approx(50.0));
  CHECK(r.measurements[0].threshold == Approx(chi2_upper_quantile(0.05, 1.0)));
  CHECK(r.measurements[0].separates);
  CHECK_FALSE(r.measurements[0].in_calibration);
  auto find = [&](const std::string& name) {
    for (const MeasurementSeparation& m : r.measurements)
      if (m.measurement == name) return m;
    FAIL("no measurement " << name);
    return MeasurementSeparation{};
  };
  const MeasurementSeparation shape = find("ft4/P/Ef@40");
  CHECK(shape.kind == "ec_shape");
  CHECK(shape.observations == 2);
  CHECK(shape.separation == Approx(0.25));
  CHECK_FALSE(shape.separates);
  const MeasurementSeparation stop = find("mix/dry/stop@6s");
  CHECK(stop.kind == "mixing_stop");
  CHECK(stop.separation == Approx(2.5));
  CHECK(stop.max_observation == chroma_id("dry", 6, 1));
  CHECK(stop.max_ratio == Approx(std::sqrt(2.0)));
  const MeasurementSeparation rho = find("ft4/P/bulk_density");
  CHECK(rho.in_calibration);
  CHECK(rho.separation == Approx(0.02)); // (0.707 / 5)^2
  CHECK(find("ft4/P/E_T@100").in_calibration);

  // The same sets predicting the held-out data alike: unique, and the best is still named.
  std::map<std::string, std::vector<double>> alike = sets;
  alike[obs[2].id] = {100.0, 100.5};
  const Identifiability same = identifiability(obs, alike, {0, 1});
  CHECK(same.unique);
  CHECK_FALSE(same.best.empty());
  const nlohmann::json j = to_json(r);
  for (const char* key : {"sets", "unique", "best", "measurements"})
    CHECK(j.contains(key));
  CHECK_THAT(input_error([&] { identifiability(obs, sets, {}, 1.5); }), Catch::Contains("alpha"));
}

TEST_CASE("the separation is half the mean squared distance between pairs of sets", "[unit]") {
  // Three sets at 0, 1 and 3 with u = 1: pairs 1, 9 and 4; sum / (K (K - 1)) = 14 / 6.
  const std::vector<Observation> obs = {observation(ft4_energy_id("P", 40), 1.0)};
  const Identifiability r = identifiability(obs, {{obs[0].id, {0.0, 1.0, 3.0}}}, {});
  REQUIRE(r.measurements.size() == 1);
  CHECK(r.sets == 3);
  CHECK(r.measurements[0].separation == Approx(14.0 / 6.0));
}
