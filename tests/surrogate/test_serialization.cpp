// JSON round trip of a fitted response surface.
#include <catch2/catch.hpp>
#include <cmath>

#include "demcal/doe/design.hpp"
#include "demcal/surrogate/response_surface.hpp"
#include "demcal/util/error.hpp"

using namespace demcal::surrogate;
namespace doe = demcal::doe;

namespace {

ResponseSurface fitted(ModelKind kind, const doe::Design& d) {
  const doe::FactorSpace space({{"e", 0.2, 0.6, doe::Scale::linear},
                                {"mu_pp", 0.3, 0.9, doe::Scale::linear},
                                {"dgamma", 1e-3, 1e-1, doe::Scale::log}},
                               {});
  Eigen::VectorXd y(static_cast<Eigen::Index>(d.runs()));
  for (Eigen::Index i = 0; i < y.size(); ++i)
    y(i) = std::exp(0.4 * d.coded(i, 0)) * (1.0 + d.coded(i, 1)) + std::cos(3.0 * d.coded(i, 2)) +
           0.05 * std::sin(17.0 * static_cast<double>(i));
  return ResponseSurface::fit(kind, space, d.coded, y, "E_t");
}

void check_identical(const ResponseSurface& a, const ResponseSurface& b) {
  CHECK(b.kind() == a.kind());
  CHECK(b.response() == a.response());
  CHECK(b.space() == a.space());
  CHECK(b.term_names() == a.term_names());
  CHECK((b.coefficients().array() == a.coefficients().array()).all());
  for (const Eigen::Vector3d& x : {Eigen::Vector3d(0.1, -0.3, 0.77), Eigen::Vector3d(-1, 1, 0),
                                   Eigen::Vector3d(1.3, 0.2, -1.6)}) {
    CHECK(b.predict(x) == a.predict(x)); // bit-identical
    const Prediction pa = a.predict_with_error(x), pb = b.predict_with_error(x);
    CHECK(pb.value == pa.value);
    CHECK(pb.std_error == pa.std_error);
    CHECK((b.gradient(x).array() == a.gradient(x).array()).all());
    const Eigen::VectorXd v = a.space().decode(x);
    CHECK(b.predict_natural(v) == a.predict_natural(v));
  }
  const Diagnostics &da = a.diagnostics(), &db = b.diagnostics();
  CHECK(db.runs == da.runs);
  CHECK(db.df_residual == da.df_residual);
  CHECK(db.r2 == da.r2);
  CHECK(db.press == da.press);
  CHECK((db.residuals.array() == da.residuals.array()).all());
  CHECK((db.leverage.array() == da.leverage.array()).all());
  REQUIRE(db.coefficients.size() == da.coefficients.size());
  for (std::size_t i = 0; i < da.coefficients.size(); ++i) {
    CHECK(db.coefficients[i].term == da.coefficients[i].term);
    CHECK(db.coefficients[i].t_value == da.coefficients[i].t_value);
  }
  CHECK(db.lack_of_fit.has_value() == da.lack_of_fit.has_value());
}

} // namespace

TEST_CASE("JSON round trip predicts bit-identically", "[json]") {
  for (ModelKind kind : {ModelKind::linear, ModelKind::interaction, ModelKind::quadratic}) {
    CAPTURE(to_string(kind));
    const ResponseSurface a = fitted(kind, doe::box_behnken(3));
    // Through text, as it is stored in a file or the database.
    const std::string text = a.to_json().dump();
    const ResponseSurface b = ResponseSurface::from_json(nlohmann::json::parse(text), "model.json");
    check_identical(a, b);
    CHECK(b.to_json() == a.to_json());
    REQUIRE(b.diagnostics().lack_of_fit); // centre-point replicates
    CHECK(b.diagnostics().lack_of_fit->p_value == a.diagnostics().lack_of_fit->p_value);
  }
}

TEST_CASE("JSON round trip keeps NaN diagnostics and derived quantities", "[json]") {
  const doe::FactorSpace space(
      {{"mu_pp", 0.3, 0.9, doe::Scale::linear}, {"chi", 0.2, 1.0, doe::Scale::linear}},
      {{"mu_pg", doe::DerivedKind::product, {"chi", "mu_pp"}, 1.0}});
  const doe::Design d = doe::full_factorial(2);
  const auto a = ResponseSurface::fit(ModelKind::interaction, space, d.coded,
                                      Eigen::Vector4d(1.0, 2.5, 0.5, 4.0));
  CHECK(std::isnan(a.diagnostics().press)); // saturated
  const nlohmann::json j = a.to_json();
  CHECK(j["diagnostics"]["press"] == "nan");
  const auto b = ResponseSurface::from_json(nlohmann::json::parse(j.dump()), "saturated.json");
  CHECK(std::isnan(b.diagnostics().press));
  CHECK(std::isnan(b.sigma2()));
  CHECK(b.space().derived().size() == 1);
  CHECK(b.predict(Eigen::Vector2d(0.5, -0.5)) == a.predict(Eigen::Vector2d(0.5, -0.5)));
}

TEST_CASE("malformed surrogate JSON is an InputError naming the path", "[json]") {
  const ResponseSurface a = fitted(ModelKind::quadratic, doe::box_behnken(3));
  nlohmann::json j = a.to_json();
  SECTION("wrong term list") {
    j["terms"][4] = "e*dgamma";
    CHECK_THROWS_WITH(ResponseSurface::from_json(j, "m.json"),
                      Catch::Contains("m.json") && Catch::Contains("/terms/4"));
  }
  SECTION("wrong coefficient count") {
    j["coefficients"].erase(0);
    CHECK_THROWS_WITH(ResponseSurface::from_json(j, "m.json"), Catch::Contains("/coefficients"));
  }
  SECTION("unknown model") {
    j["model"] = "cubic";
    CHECK_THROWS_WITH(ResponseSurface::from_json(j, "m.json"), Catch::Contains("/model"));
  }
  SECTION("bad factor space") {
    j["space"]["factors"][0]["high"] = 0.1;
    CHECK_THROWS_WITH(ResponseSurface::from_json(j, "m.json"),
                      Catch::Contains("/space/factors/0/high"));
  }
  SECTION("unknown key") {
    j["extra"] = 1;
    CHECK_THROWS_WITH(ResponseSurface::from_json(j, "m.json"), Catch::Contains("/extra"));
  }
  SECTION("wrong format tag") {
    j["format"] = "other";
    CHECK_THROWS_AS(ResponseSurface::from_json(j, "m.json"), demcal::InputError);
  }
}
