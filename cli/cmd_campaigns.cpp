// demcal campaigns list|show ID: read the campaigns of the run store (parsing, wiring, printing
// only; the store is db/). Read-only: the store is never created or changed by these commands.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "demcal/db/hash.hpp"
#include "demcal/db/store.hpp"
#include "demcal/util/error.hpp"
#include "table.hpp"

namespace demcal::cli {

namespace {

// The command table's usage (commands.cpp), the one `demcal campaigns --help` prints.
const std::string kUsage = usage_line("campaigns");

std::string seeds_text(const std::vector<std::int64_t>& seeds) {
  std::string s;
  for (auto v : seeds) {
    if (!s.empty()) s += ' ';
    s += std::to_string(v);
  }
  return s.empty() ? "-" : s;
}

/// "12/16 done" with the other statuses that occur, e.g. "12/16 done, 1 failed, 3 pending".
std::string progress(const db::RunCounts& n) {
  std::string s = std::to_string(n.done) + "/" + std::to_string(n.total()) + " done";
  auto add = [&](std::int64_t k, const char* word) {
    if (k > 0) s += ", " + std::to_string(k) + " " + word;
  };
  add(n.failed, "failed");
  add(n.interrupted, "interrupted");
  add(n.running, "running");
  add(n.pending, "pending");
  return s;
}

/// By name first (names may look like numbers), then by id.
db::CampaignRecord resolve(const db::Store& store, const std::string& key) {
  if (auto c = store.find_campaign(key)) return *c;
  const bool digits =
      !key.empty() && key.size() < 19 && key.find_first_not_of("0123456789") == std::string::npos;
  if (digits)
    if (auto c = store.campaign(db::CampaignId{std::stoll(key)})) return *c;
  throw InputError("no campaign named or numbered \"" + key + "\" in store " + store.path());
}

int list(const db::Store& store, bool json) {
  const auto campaigns = store.campaigns();
  if (json) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& c : campaigns) {
      nlohmann::json j = c;
      j["runs"] = store.run_counts(c.id);
      out.push_back(std::move(j));
    }
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  std::vector<Row> rows;
  for (const auto& c : campaigns)
    rows.push_back({std::to_string(c.id.value), c.name, db::to_string(c.status), c.design,
                    c.fidelity, seeds_text(c.seeds), c.created_at,
                    progress(store.run_counts(c.id))});
  print_table({"id", "name", "status", "design", "fidelity", "seeds", "created", "runs"}, rows);
  if (campaigns.empty())
    std::fprintf(stderr, "demcal campaigns: no campaigns in %s\n", store.path().c_str());
  return 0;
}

int show(const db::Store& store, const db::CampaignRecord& c, bool json) {
  const db::RunCounts counts = store.run_counts(c.id);
  const auto surrogates = store.surrogates(c.id);
  const auto calibrations = store.calibrations(c.id);
  if (json) {
    nlohmann::json j = c;
    j["runs"] = counts;
    j["surrogates"] = surrogates;
    j["calibrations"] = calibrations;
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  auto line = [](const std::string& k, const std::string& v) {
    std::printf("  %-14s%s\n", k.c_str(), v.c_str());
  };
  std::printf("campaign %lld: %s\n", static_cast<long long>(c.id.value), c.name.c_str());
  line("status", db::to_string(c.status));
  line("design", c.design);
  line("fidelity", c.fidelity);
  line("seeds", seeds_text(c.seeds));
  line("runs", progress(counts));
  line("created", c.created_at);
  line("updated", c.updated_at);
  line("config hash", c.config_hash);
  std::printf("factors\n%s\n", c.factors.dump(2).c_str());
  std::printf("surrogates\n");
  if (surrogates.empty()) line("-", "");
  for (const auto& s : surrogates)
    line(std::string(1, '#').append(std::to_string(s.id.value)),
         s.type + ", " + s.created_at + ", diagnostics " + s.diagnostics.dump());
  std::printf("calibrations\n");
  if (calibrations.empty()) line("-", "");
  for (const auto& k : calibrations) {
    std::string v = std::string(db::to_string(k.status)) + ", " + k.optimiser;
    if (k.error) v += ", error " + db::shortest_number(*k.error);
    if (!k.reason.empty()) v += ", " + k.reason;
    v += ", optimum " + k.optimum.dump();
    line(std::string(1, '#').append(std::to_string(k.id.value)), v);
  }
  std::printf("configuration\n%s\n", c.config.dump(2).c_str());
  return 0;
}

} // namespace

int cmd_campaigns(Args& args) {
  {
    // "run" has flags of its own (--config, --jobs): look at the action on a copy, with every flag
    // that takes a value consumed so its value is not mistaken for the action, then hand over.
    Args probe = args;
    probe.value("--db");
    probe.value("--config");
    probe.value("--jobs");
    if (probe.positional(0) == std::optional<std::string>("run")) return cmd_campaigns_run(args);
  }
  const std::string path = args.value("--db", db::kDefaultStorePath);
  const bool json = args.flag("--json");
  const auto action = args.positional(0);
  const auto key = args.positional(0); // positional() counts the tokens not yet taken
  args.finish();

  if (!action) throw InputError(std::string("campaigns needs an action; usage: ") + kUsage);
  if (*action == "list") {
    if (key) throw InputError("campaigns list: unexpected argument \"" + *key + "\"");
    const db::Store store(path, db::OpenMode::read_only);
    return list(store, json);
  }
  if (*action == "show") {
    if (!key)
      throw InputError("campaigns show needs a campaign name or id; usage: " + std::string(kUsage));
    const db::Store store(path, db::OpenMode::read_only);
    return show(store, resolve(store, *key), json);
  }
  throw InputError("campaigns: unknown action \"" + *action + "\"; usage: " + kUsage);
}

} // namespace demcal::cli
