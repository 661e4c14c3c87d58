// demcal design: print an experimental plan for a factor file (parsing, wiring, printing only; the
// designs live in doe/, the estimability check in surrogate/).
#include <algorithm>
#include <climits>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "demcal/doe/design.hpp"
#include "demcal/doe/factor.hpp"
#include "demcal/surrogate/response_surface.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::cli {

namespace {

// The command table's usage (commands.cpp), the one `demcal design --help` prints.
const std::string kUsage = usage_line("design");

std::string describe(const doe::Design& d) {
  std::string s = d.kind + ": " + std::to_string(d.runs()) + " runs, " +
                  std::to_string(d.factors()) + " factors, " + std::to_string(d.center_points) +
                  " centre point" + (d.center_points == 1 ? "" : "s");
  if (d.replicates > 1) s += ", " + std::to_string(d.replicates) + " replicates";
  if (d.alpha > 0.0) s += ", alpha " + fmt_g(d.alpha, 6);
  if (!d.dummy_names.empty())
    s += ", " + std::to_string(d.dummy_names.size()) + " dummy column" +
         (d.dummy_names.size() == 1 ? "" : "s");
  bool standard = true;
  for (std::size_t i = 0; i < d.run_order.size(); ++i)
    standard = standard && d.run_order[i] == i;
  if (!standard) s += ", randomised run order";
  return s;
}

} // namespace

int cmd_design(Args& args) {
  const auto design_name = args.value("--design");
  const auto factors_file = args.value("--factors");
  const auto ccd_type = args.value("--ccd");
  const long long center = args.integer("--center", -1, 0, 1000);
  const long long replicates = args.integer("--replicates", 1, 1, 100);
  const long long seed = args.integer("--seed", -1, 0, LLONG_MAX);
  const bool randomize = args.flag("--randomize");
  const bool coded = args.flag("--coded");
  const bool csv = args.flag("--csv");
  const bool json = args.flag("--json");
  args.finish();

  if (!design_name) throw InputError(std::string("--design is required; usage: ") + kUsage);
  if (!factors_file) throw InputError(std::string("--factors is required; usage: ") + kUsage);
  if (csv && json) throw InputError("--csv and --json are exclusive");

  doe::DesignRequest req = doe::parse_design_request(*design_name);
  const bool is_lhs = req.type == doe::DesignRequest::Type::latin_hypercube;
  if (ccd_type) {
    if (req.type != doe::DesignRequest::Type::central_composite)
      throw InputError("--ccd applies only to --design ccd");
    if (*ccd_type == "rotatable")
      req.ccd = doe::CcdType::rotatable;
    else if (*ccd_type == "face")
      req.ccd = doe::CcdType::face;
    else if (*ccd_type == "inscribed")
      req.ccd = doe::CcdType::inscribed;
    else
      throw InputError("--ccd: \"" + *ccd_type + "\" is not one of: rotatable, face, inscribed");
  }
  if (seed >= 0 && !is_lhs && !randomize)
    throw InputError("--seed applies to lhs designs and to --randomize");
  // The CLI adds centre points only when asked, for every design (Box-Behnken included).
  req.center_points = center >= 0 ? static_cast<std::size_t>(center) : 0;
  req.replicates = static_cast<std::size_t>(replicates);
  const auto s = static_cast<std::uint64_t>(seed >= 0 ? seed : 1);
  req.lhs.seed = s;
  if (randomize) req.randomize_seed = s;

  const doe::FactorSpace space = doe::FactorSpace::load(*factors_file);
  const doe::Design d = doe::generate(req, space.size());
  const Eigen::MatrixXd x = d.coded_in_run_order();
  const Eigen::MatrixXd dummy = d.dummy_in_run_order();
  const Eigen::MatrixXd natural = space.decode_rows(x);
  space.check_points(natural, d.kind);

  // Response-surface designs whose quadratic model is not estimable (no centre point) deserve a
  // note; stderr keeps --csv and --json output clean.
  if (req.type == doe::DesignRequest::Type::box_behnken ||
      req.type == doe::DesignRequest::Type::central_composite) {
    const auto e =
        surrogate::check_estimable(surrogate::ModelKind::quadratic, d.coded, space.names());
    if (!e.estimable)
      std::fprintf(stderr,
                   "demcal design: note: the full quadratic model is not estimable from this plan "
                   "(model matrix rank %zu < %zu terms); add centre points with --center N\n",
                   e.rank, e.terms);
  }

  const std::vector<std::string> names = space.names();
  std::vector<std::string> columns = {"run"};
  columns.insert(columns.end(), names.begin(), names.end());
  std::vector<std::vector<double>> rows;
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    std::vector<double> row;
    if (coded) {
      for (Eigen::Index c = 0; c < x.cols(); ++c)
        row.push_back(x(r, c));
    } else {
      row = space.physical(natural.row(r).transpose());
    }
    rows.push_back(row);
  }
  if (!coded)
    for (const auto& q : space.derived())
      columns.push_back(q.name);

  if (json) {
    nlohmann::ordered_json j;
    j["design"] = *design_name;
    j["kind"] = d.kind;
    j["units"] = coded ? "coded" : "natural";
    j["center_points"] = d.center_points;
    j["replicates"] = d.replicates;
    if (d.alpha > 0.0) j["alpha"] = d.alpha;
    j["factors"] = nlohmann::ordered_json::array();
    for (const doe::Factor& f : space.factors())
      j["factors"].push_back(
          {{"name", f.name}, {"low", f.low}, {"high", f.high}, {"scale", doe::to_string(f.scale)}});
    if (!space.derived().empty()) {
      j["derived"] = nlohmann::ordered_json::array();
      for (const doe::DerivedQuantity& q : space.derived()) {
        nlohmann::ordered_json e = {
            {"name", q.name}, {"kind", "product"}, {"operands", q.operands}};
        if (q.ratio_max) e["ratio_max"] = *q.ratio_max;
        j["derived"].push_back(e);
      }
    }
    if (!d.dummy_names.empty()) j["dummy_columns"] = d.dummy_names;
    j["runs"] = nlohmann::ordered_json::array();
    for (std::size_t r = 0; r < rows.size(); ++r) {
      nlohmann::ordered_json run;
      run["run"] = r + 1;
      run["std_order"] = d.run_order[r] + 1;
      nlohmann::ordered_json values;
      for (std::size_t c = 0; c < names.size(); ++c)
        values[names[c]] = rows[r][c];
      run["values"] = values;
      if (!coded && !space.derived().empty()) {
        nlohmann::ordered_json derived;
        for (std::size_t c = 0; c < space.derived().size(); ++c)
          derived[space.derived()[c].name] = rows[r][names.size() + c];
        run["derived"] = derived;
      }
      if (!d.dummy_names.empty()) {
        nlohmann::ordered_json dj;
        for (std::size_t c = 0; c < d.dummy_names.size(); ++c)
          dj[d.dummy_names[c]] = dummy(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c));
        run["dummy"] = dj;
      }
      j["runs"].push_back(run);
    }
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }

  if (csv) {
    std::string line;
    for (std::size_t c = 0; c < columns.size(); ++c) {
      if (c) line += ',';
      line += columns[c];
    }
    std::printf("%s\n", line.c_str());
    for (std::size_t r = 0; r < rows.size(); ++r) {
      line = std::to_string(r + 1);
      for (double v : rows[r]) {
        line += ',';
        line += fmt_g(v);
      }
      std::printf("%s\n", line.c_str());
    }
    return 0;
  }

  // Readable table: the plan in run order, right-aligned columns, 6 significant digits.
  if (coded) {
    columns.insert(columns.end(), d.dummy_names.begin(), d.dummy_names.end());
    for (std::size_t r = 0; r < rows.size(); ++r)
      for (Eigen::Index c = 0; c < dummy.cols(); ++c)
        rows[r].push_back(dummy(static_cast<Eigen::Index>(r), c));
  }
  columns.push_back("std_order");
  std::vector<std::vector<std::string>> cells;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    std::vector<std::string> cell = {std::to_string(r + 1)};
    for (double v : rows[r])
      cell.push_back(fmt_g(v, 6));
    cell.push_back(std::to_string(d.run_order[r] + 1));
    cells.push_back(cell);
  }
  std::vector<std::size_t> width(columns.size());
  for (std::size_t c = 0; c < columns.size(); ++c) {
    width[c] = columns[c].size();
    for (const auto& cell : cells)
      width[c] = std::max(width[c], cell[c].size());
  }
  std::printf("%s (%s units)\n\n", describe(d).c_str(), coded ? "coded" : "natural");
  const auto print_row = [&](const std::vector<std::string>& cell) {
    std::string line;
    for (std::size_t c = 0; c < cell.size(); ++c)
      line.append(c ? 2 : 0, ' ').append(width[c] - cell[c].size(), ' ').append(cell[c]);
    std::printf("%s\n", line.c_str());
  };
  print_row(columns);
  for (const auto& cell : cells)
    print_row(cell);
  return 0;
}

} // namespace demcal::cli
