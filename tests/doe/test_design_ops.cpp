// Centre points, replicates, run-order randomisation and the named-design entry point.
#include <algorithm>
#include <catch2/catch.hpp>

#include "demcal/doe/design.hpp"
#include "demcal/util/error.hpp"

using namespace demcal::doe;

TEST_CASE("centre points and replicates", "[design]") {
  const Design d = replicate(add_center_points(full_factorial(2), 2), 3);
  CHECK(d.runs() == 18);
  CHECK(d.center_points == 6);
  CHECK(d.replicates == 3);
  for (int c = 0; c < 3; ++c) {
    CHECK((d.coded.middleRows(6 * c, 6) - d.coded.topRows(6)).cwiseAbs().maxCoeff() == 0.0);
    CHECK(d.coded.middleRows(6 * c + 4, 2).cwiseAbs().maxCoeff() == 0.0);
  }
  std::vector<std::size_t> identity(18);
  for (std::size_t i = 0; i < 18; ++i)
    identity[i] = i;
  CHECK(d.run_order == identity);
  CHECK_THROWS_AS(replicate(full_factorial(2), 0), demcal::InputError);
}

TEST_CASE("seeded run-order randomisation", "[design]") {
  const Design base = box_behnken(4);
  const Design a = randomize_run_order(base, 9);
  const Design b = randomize_run_order(base, 9);
  const Design c = randomize_run_order(base, 10);
  CHECK(a.run_order == b.run_order);
  CHECK(a.run_order != c.run_order);
  std::vector<std::size_t> sorted = a.run_order;
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t i = 0; i < sorted.size(); ++i)
    CHECK(sorted[i] == i);
  // Standard-order rows are untouched; the run-order view permutes them.
  CHECK((a.coded.array() == base.coded.array()).all());
  const Eigen::MatrixXd ro = a.coded_in_run_order();
  for (std::size_t i = 0; i < a.runs(); ++i)
    CHECK(ro.row(static_cast<Eigen::Index>(i)) ==
          base.coded.row(static_cast<Eigen::Index>(a.run_order[i])));
  // Replicating a randomised design offsets each copy's order.
  const Design r = replicate(a, 2);
  CHECK(r.run_order[a.runs()] == a.run_order[0] + a.runs());
}

TEST_CASE("design names", "[design]") {
  CHECK(parse_design_request("pb12").type == DesignRequest::Type::plackett_burman);
  CHECK(parse_design_request("pb20").pb_runs == 20);
  CHECK(parse_design_request("pb24").pb_runs == 24);
  CHECK(parse_design_request("bbd").type == DesignRequest::Type::box_behnken);
  CHECK(parse_design_request("ccd").type == DesignRequest::Type::central_composite);
  CHECK(parse_design_request("ff").type == DesignRequest::Type::full_factorial);
  const DesignRequest l = parse_design_request("lhs:30");
  CHECK(l.type == DesignRequest::Type::latin_hypercube);
  CHECK(l.lhs_runs == 30);
  for (const char* bad : {"pb16", "lhs", "lhs:", "lhs:1", "lhs:-4", "lhs:3x", "bb", "", "PB12"})
    CHECK_THROWS_WITH(parse_design_request(bad), Catch::Contains("design"));
}

TEST_CASE("generate applies centre points, replicates and randomisation", "[design]") {
  DesignRequest r = parse_design_request("bbd");
  CHECK(generate(r, 3).runs() == 15); // BB 1960 default centre points
  r.center_points = 0;
  CHECK(generate(r, 3).runs() == 12);
  r.center_points = 2;
  r.replicates = 2;
  r.randomize_seed = 5;
  const Design d = generate(r, 3);
  CHECK(d.runs() == 28);
  CHECK(d.center_points == 4);
  CHECK(d.run_order == randomize_run_order(replicate(box_behnken(3, 2), 2), 5).run_order);

  DesignRequest p = parse_design_request("pb12");
  CHECK(generate(p, 7).runs() == 12);
  CHECK(generate(p, 7).center_points == 0);
  CHECK_THROWS_WITH(generate(p, 12), Catch::Contains("pb20"));
  DesignRequest c = parse_design_request("ccd");
  c.ccd = CcdType::face;
  CHECK(generate(c, 3).kind == "ccd-face");
  CHECK(generate(c, 3).runs() == 14); // no centre points unless asked
  DesignRequest lh = parse_design_request("lhs:12");
  lh.lhs.seed = 3;
  CHECK((generate(lh, 2).coded.array() == latin_hypercube(12, 2, lh.lhs).coded.array()).all());
}

TEST_CASE("a hand-built design without dummy columns works with the modifiers", "[design]") {
  Design d;
  d.kind = "custom";
  d.coded = Eigen::MatrixXd::Ones(3, 2);
  d.run_order = {2, 0, 1};
  CHECK(d.dummy_in_run_order().rows() == 3);
  CHECK(d.dummy_in_run_order().cols() == 0);
  const Design e = replicate(add_center_points(d, 1), 2);
  CHECK(e.runs() == 8);
  CHECK(e.dummy.rows() == 8);
  CHECK(e.run_order == std::vector<std::size_t>{2, 0, 1, 3, 6, 4, 5, 7});
  CHECK(e.coded_in_run_order().row(3).isZero());
}
