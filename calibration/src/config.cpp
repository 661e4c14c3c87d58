#include "demcal/calibration/config.hpp"

#include <algorithm>
#include <set>
#include <utility>

#include "demcal/doe/design.hpp"
#include "demcal/optimizer/solver.hpp"
#include "demcal/surrogate/basis.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::calibration {

namespace {

using json = nlohmann::json;

// Seeds are stored as JSON numbers and SQLite integers; 2^53 keeps them exact in both.
constexpr long long kMaxSeed = 9007199254740992LL;

DesignSpec read_design(const JsonNode& node) {
  DesignSpec d;
  auto check_name = [](const JsonNode& n, const std::string& name) {
    try {
      doe::parse_design_request(name);
    } catch (const InputError& e) {
      n.fail(e.what());
    }
  };
  if (node.raw().is_string()) {
    d.name = node.raw().get<std::string>();
    check_name(node, d.name);
    return d;
  }
  if (!node.raw().is_object())
    node.fail("expected a design name (pb12, pb20, pb24, bbd, ccd, ff, lhs:N) or an object "
              "{\"name\", \"ccd\", \"center_points\"}");
  node.allow_keys({"name", "ccd", "center_points"});
  d.name = node.string("name");
  check_name(node.child("name"), d.name);
  if (node.has("ccd")) {
    if (doe::parse_design_request(d.name).type != doe::DesignRequest::Type::central_composite)
      node.child("ccd").fail("applies only to the ccd design");
    const std::string t = node.choice("ccd", {"rotatable", "face", "inscribed"}, "rotatable");
    d.ccd = t == "face"        ? doe::CcdType::face
            : t == "inscribed" ? doe::CcdType::inscribed
                               : doe::CcdType::rotatable;
  }
  if (node.has("center_points"))
    d.center_points = static_cast<std::size_t>(node.integer("center_points", 0, 1000));
  return d;
}

void read_optimizer(const JsonNode& node, Options& o, double tolerance_percent) {
  auto check_algorithm = [](const JsonNode& n, const std::string& a) {
    const auto& names = optimizer::algorithm_names();
    if (std::find(names.begin(), names.end(), a) != names.end()) return;
    std::string list;
    for (const std::string& x : names)
      list += (list.empty() ? "" : ", ") + x;
    n.fail("\"" + a + "\" is not one of: " + list);
  };
  if (node.raw().is_string()) {
    o.algorithm = node.raw().get<std::string>();
    check_algorithm(node, o.algorithm);
    return;
  }
  if (!node.raw().is_object())
    node.fail("expected an algorithm name or an object {\"algorithm\", \"objective\", "
              "\"multistart\", \"aim\"}");
  node.allow_keys({"algorithm", "objective", "multistart", "aim"});
  o.algorithm = node.string("algorithm", o.algorithm);
  if (node.has("algorithm")) check_algorithm(node.child("algorithm"), o.algorithm);
  o.objective = optimizer::objective_kind_from_string(
      node.choice("objective", {"squared", "absolute"}, optimizer::to_string(o.objective)));
  o.multistart = static_cast<int>(node.integer("multistart", 1, 1000, o.multistart));
  if (node.has("aim"))
    o.aim = node.number("aim", Range{0.0, tolerance_percent, true, false}) / 100.0;
}

RefineOptions read_refine(const JsonNode& node) {
  RefineOptions r;
  if (node.raw().is_number()) {
    if (!node.raw().is_number_integer()) node.fail("expected an integer number of rounds");
    r.rounds = static_cast<int>(node.as_number(Range::closed(0, 50)));
    return r;
  }
  if (!node.raw().is_object())
    node.fail("expected a number of rounds (0 to 50) or an object {\"rounds\", \"design\", "
              "\"scale\", \"shrink\", \"fit\"}");
  node.allow_keys({"rounds", "design", "scale", "shrink", "fit"});
  r.rounds = static_cast<int>(node.integer("rounds", 0, 50, r.rounds));
  if (node.has("design")) r.design = read_design(node.child("design"));
  r.scale = node.number("scale", Range{0.0, 1.0, true, false}, r.scale);
  r.shrink = node.number("shrink", Range{0.0, 1.0, true, false}, r.shrink);
  r.fit =
      node.choice("fit", {"local", "all"}, "local") == "all" ? RefineFit::all : RefineFit::local;
  return r;
}

} // namespace

CampaignFile read_campaign_file(const std::string& file, const SimulatorRegistry& registry) {
  const json j = JsonNode::load_file(file);
  return parse_campaign(j, file, registry);
}

CampaignFile parse_campaign(const json& j, const std::string& file,
                            const SimulatorRegistry& registry) {
  const JsonNode root(j, file);
  root.allow_keys({"name", "simulator", "factors", "derived", "design", "surrogate", "optimizer",
                   "targets", "tolerance", "refine", "seed", "replicates", "verify_replicates",
                   "on_failure", "data"});
  CampaignFile out;
  out.file = file;
  Options& o = out.options;
  if (root.has("name")) {
    o.name = root.string("name");
    if (o.name.empty())
      root.child("name").fail("must not be empty (leave the key out for a name "
                              "derived from the configuration)");
  }
  out.simulator = registry.make(root.child("simulator"));
  o.simulator_source = root.child("simulator").raw();

  // The factors, in the format of a factor file, at the top level of the campaign file: the same
  // keys at the same JSON paths, so the factor reader's messages name the right place.
  json factors = {{"factors", root.child("factors").raw()}};
  if (root.has("derived")) factors["derived"] = root.child("derived").raw();
  o.space = doe::FactorSpace::from_json(JsonNode(factors, file));

  if (root.has("design")) o.design = read_design(root.child("design"));
  o.surrogate = surrogate::parse_model_kind(
      root.choice("surrogate", {"linear", "interaction", "quadratic"}, "linear"));
  const double tolerance_percent = root.number("tolerance", Range{0.0, 100.0, true, false}, 3.0);
  o.tolerance = tolerance_percent / 100.0;
  if (root.has("optimizer")) read_optimizer(root.child("optimizer"), o, tolerance_percent);

  const std::vector<std::string> produced = out.simulator->responses();
  std::string produced_list;
  for (const std::string& r : produced)
    produced_list += (produced_list.empty() ? "" : ", ") + r;
  std::set<std::string> seen;
  for (const JsonNode& t : root.array("targets", 1)) {
    t.allow_keys({"response", "measured", "weight"});
    TargetSpec ts;
    ts.response = t.string("response");
    if (std::find(produced.begin(), produced.end(), ts.response) == produced.end())
      t.child("response")
          .fail("\"" + ts.response + "\" is not a response of the " + out.simulator->kind() +
                " simulator (it gives: " + produced_list + ")");
    if (!seen.insert(ts.response).second)
      t.child("response").fail("\"" + ts.response + "\" is a target twice");
    ts.measured = t.number("measured", Range::any());
    // The error is relative to the measurement (Eq. 18), so zero cannot be a target.
    if (ts.measured == 0.0) t.child("measured").fail("must not be 0 (errors are relative to it)");
    ts.weight = t.number("weight", Range::positive(), 1.0);
    o.targets.push_back(ts);
  }
  if (root.has("data")) {
    const JsonNode d = root.child("data");
    d.allow_keys({"name", "material", "source", "content"});
    db::DatasetSpec ds;
    ds.name = d.string("name");
    if (ds.name.empty()) d.child("name").fail("must not be empty");
    ds.material = d.has("material") ? d.string("material") : std::string();
    ds.source = d.has("source") ? d.string("source") : std::string();
    if (d.has("content")) {
      if (!d.child("content").raw().is_object()) d.child("content").fail("must be an object");
      ds.content = d.child("content").raw();
    } else {
      ds.content = json::object();
    }
    o.dataset = std::move(ds);
  }
  if (root.has("refine")) o.refine = read_refine(root.child("refine"));
  o.seed = root.integer("seed", 0, kMaxSeed, 1);
  o.replicates = static_cast<int>(root.integer("replicates", 1, 100, 1));
  if (root.has("verify_replicates"))
    o.verify_replicates = static_cast<int>(root.integer("verify_replicates", 1, 100, 1));
  const std::string on_failure =
      root.choice("on_failure", {"continue", "stop", "replace"}, "continue");
  o.on_failure = on_failure == "stop"      ? OnFailure::stop
                 : on_failure == "replace" ? OnFailure::replace
                                           : OnFailure::continue_campaign;
  return out;
}

Campaign make_campaign(const CampaignFile& file, int jobs, ProgressCallback progress) {
  DEMCAL_ASSERT(file.simulator != nullptr, "a campaign file without a simulator");
  Options o = file.options;
  o.jobs = jobs;
  o.progress = std::move(progress);
  try {
    return Campaign(*file.simulator, std::move(o));
  } catch (const InputError& e) {
    throw InputError(file.file + ": " + e.what());
  }
}

} // namespace demcal::calibration
