// demcal runs list|show ID|export: read the run store (parsing, wiring, printing only; the store
// is db/). Read-only: the store is never created or changed by these commands.
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "commands.hpp"
#include "demcal/db/hash.hpp"
#include "demcal/db/store.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "table.hpp"

namespace demcal::cli {

namespace {

// The command table's usage (commands.cpp), the one `demcal runs --help` prints.
const std::string kUsage = usage_line("runs");

/// RFC 4180: a field with a comma, quote or line break is quoted, quotes doubled.
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

void print_csv(const Row& header, const std::vector<Row>& rows) {
  auto print = [](const Row& r) {
    std::string line;
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (i > 0) line += ',';
      line += csv_field(r[i]);
    }
    std::printf("%s\n", line.c_str());
  };
  print(header);
  for (const auto& r : rows)
    print(r);
}

/// A parameter value as one cell: numbers exactly (shortest round-trip text), strings bare.
std::string cell(const nlohmann::json& v) {
  if (v.is_number_integer()) return std::to_string(v.get<std::int64_t>());
  if (v.is_number_unsigned()) return std::to_string(v.get<std::uint64_t>());
  if (v.is_number()) return db::shortest_number(v.get<double>());
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

std::string or_dash(const std::string& s) {
  return s.empty() ? "-" : s;
}

std::string wall(const std::optional<double>& s) {
  return s ? fmt_f(*s, 1) : "-";
}

std::string campaign_label(const db::RunRecord& r) {
  return r.campaign_name.empty() ? "-" : r.campaign_name;
}

/// The last column of `runs list`: the reason of a failed or interrupted run, otherwise the
/// first scalar responses by name (6 significant digits; `runs show` prints them exactly).
std::string key_responses(const db::RunRecord& r) {
  if (!r.reason.empty()) return r.reason;
  constexpr std::size_t kShown = 4;
  std::string out;
  std::size_t shown = 0, more = 0;
  for (const auto& resp : r.responses) {
    if (resp.is_curve()) continue;
    if (shown == kShown) {
      ++more;
      continue;
    }
    if (!out.empty()) out += ' ';
    out += resp.name + "=" + fmt_g(resp.value, 6);
    ++shown;
  }
  if (more > 0) out += " (+" + std::to_string(more) + ")";
  return out;
}

std::set<std::string> scalar_names(const std::vector<db::RunRecord>& runs) {
  std::set<std::string> names;
  for (const auto& r : runs)
    for (const auto& resp : r.responses)
      if (!resp.is_curve()) names.insert(resp.name);
  return names;
}

std::optional<double> scalar(const db::RunRecord& r, const std::string& name) {
  for (const auto& resp : r.responses)
    if (resp.name == name && !resp.is_curve()) return resp.value;
  return std::nullopt;
}

db::RunFilter make_filter(const db::Store& store, const std::optional<std::string>& material,
                          const std::optional<std::string>& campaign,
                          const std::optional<std::string>& status) {
  db::RunFilter f;
  f.material = material;
  if (status) {
    f.status = db::parse_run_status(*status);
    if (!f.status)
      throw InputError("--status: \"" + *status + "\" is not one of: " + db::run_status_words());
  }
  if (campaign) {
    // A name first (names may look like numbers), then an id.
    if (auto c = store.find_campaign(*campaign)) {
      f.campaign = c->id;
    } else {
      const bool digits = !campaign->empty() &&
                          campaign->find_first_not_of("0123456789") == std::string::npos &&
                          campaign->size() < 19;
      auto by_id = digits ? store.campaign(db::CampaignId{std::stoll(*campaign)}) : std::nullopt;
      if (!by_id)
        throw InputError("--campaign: no campaign named or numbered \"" + *campaign +
                         "\" in store " + store.path());
      f.campaign = by_id->id;
    }
  }
  return f;
}

db::RunId parse_run_id(const std::string& s) {
  if (s.empty() || s.size() > 18 || s.find_first_not_of("0123456789") != std::string::npos)
    throw InputError("runs show: \"" + s + "\" is not a run id (a positive integer)");
  return db::RunId{std::stoll(s)};
}

void print_json(const nlohmann::json& j) {
  std::printf("%s\n", j.dump(2).c_str());
}

// ---- list ---------------------------------------------------------------------------------------

int list(const std::vector<db::RunRecord>& runs, bool json, bool csv, const std::string& path) {
  if (json) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& r : runs)
      out.push_back(
          {{"id", r.id.value},
           {"campaign",
            r.campaign_name.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.campaign_name)},
           {"status", db::to_string(r.status)},
           {"reason", r.reason.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.reason)},
           {"material", r.material},
           {"experiment", r.experiment_kind},
           {"fidelity", r.fidelity},
           {"seed", r.seed},
           {"wall_time_s",
            r.wall_time_s ? nlohmann::json(*r.wall_time_s) : nlohmann::json(nullptr)},
           {"responses", db::responses_json(r.responses, false)}});
    print_json(out);
    return 0;
  }
  if (csv) {
    const auto names = scalar_names(runs);
    Row header = {"id",       "campaign", "status",      "material", "experiment",
                  "fidelity", "seed",     "wall_time_s", "reason"};
    for (const auto& n : names)
      header.push_back("response." + n);
    std::vector<Row> rows;
    for (const auto& r : runs) {
      Row row = {std::to_string(r.id.value),
                 r.campaign_name,
                 db::to_string(r.status),
                 r.material,
                 r.experiment_kind,
                 r.fidelity,
                 std::to_string(r.seed),
                 r.wall_time_s ? db::shortest_number(*r.wall_time_s) : "",
                 r.reason};
      for (const auto& n : names) {
        const auto v = scalar(r, n);
        row.push_back(v ? db::shortest_number(*v) : "");
      }
      rows.push_back(std::move(row));
    }
    print_csv(header, rows);
    return 0;
  }
  std::vector<Row> rows;
  for (const auto& r : runs)
    rows.push_back({std::to_string(r.id.value), campaign_label(r), db::to_string(r.status),
                    r.material, r.experiment_kind, r.fidelity, std::to_string(r.seed),
                    wall(r.wall_time_s), key_responses(r)});
  print_table({"id", "campaign", "status", "material", "experiment", "fidelity", "seed", "wall_s",
               "responses"},
              rows);
  if (runs.empty()) std::fprintf(stderr, "demcal runs: no runs match in %s\n", path.c_str());
  return 0;
}

// ---- show ---------------------------------------------------------------------------------------

int show(const db::RunRecord& r, bool json) {
  if (json) {
    print_json(nlohmann::json(r));
    return 0;
  }
  std::size_t key = 16;
  for (const auto& [name, v] : r.parameters.items())
    key = std::max(key, name.size() + 2);
  for (const auto& resp : r.responses)
    key = std::max(key, resp.name.size() + 2);
  auto line = [&](const std::string& k, const std::string& v) {
    std::printf("  %-*s%s\n", static_cast<int>(key), k.c_str(), v.c_str());
  };
  std::printf("run %lld\n", static_cast<long long>(r.id.value));
  line("campaign",
       r.campaign ? r.campaign_name + " (id " + std::to_string(r.campaign->value) + ")" : "-");
  line("status", db::to_string(r.status));
  line("reason", or_dash(r.reason));
  line("material", r.material);
  line("experiment", r.experiment_kind);
  line("fidelity", r.fidelity);
  line("seed", std::to_string(r.seed));
  line("attempts", std::to_string(r.attempts));
  line("config hash", r.config_hash);
  line("demcal", r.demcal_version + " (" + r.git_revision + ")");
  line("created", r.created_at);
  line("started", or_dash(r.started_at));
  line("ended", or_dash(r.ended_at));
  line("wall time", r.wall_time_s ? db::shortest_number(*r.wall_time_s) + " s" : "-");
  std::printf("parameters\n");
  for (const auto& [name, v] : r.parameters.items())
    line(name, cell(v));
  std::printf("responses\n");
  if (r.responses.empty()) line("-", "");
  for (const auto& resp : r.responses) {
    if (resp.is_curve())
      line(resp.name,
           "curve of " + std::to_string(resp.curve.size()) + " points: " + resp.curve.dump());
    else
      line(resp.name, db::shortest_number(resp.value));
  }
  std::printf("configuration\n%s\n", r.config.dump(2).c_str());
  return 0;
}

// ---- export -------------------------------------------------------------------------------------

int export_runs(const std::vector<db::RunRecord>& runs, bool json) {
  if (json) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& r : runs) {
      nlohmann::json j = r;
      j["responses"] = db::responses_json(r.responses, false); // scalars, as in the CSV
      out.push_back(std::move(j));
    }
    print_json(out);
    return 0;
  }
  std::set<std::string> params;
  for (const auto& r : runs)
    for (const auto& [name, v] : r.parameters.items())
      params.insert(name);
  const auto responses = scalar_names(runs);
  Row header = {"id",         "campaign",    "status",         "reason",
                "material",   "experiment",  "fidelity",       "seed",
                "attempts",   "config_hash", "demcal_version", "git_revision",
                "started_at", "ended_at",    "wall_time_s"};
  for (const auto& p : params)
    header.push_back("param." + p);
  for (const auto& n : responses)
    header.push_back("response." + n);
  std::vector<Row> rows;
  for (const auto& r : runs) {
    Row row = {std::to_string(r.id.value),
               r.campaign_name,
               db::to_string(r.status),
               r.reason,
               r.material,
               r.experiment_kind,
               r.fidelity,
               std::to_string(r.seed),
               std::to_string(r.attempts),
               r.config_hash,
               r.demcal_version,
               r.git_revision,
               r.started_at,
               r.ended_at,
               r.wall_time_s ? db::shortest_number(*r.wall_time_s) : ""};
    for (const auto& p : params)
      row.push_back(r.parameters.contains(p) ? cell(r.parameters[p]) : "");
    for (const auto& n : responses) {
      const auto v = scalar(r, n);
      row.push_back(v ? db::shortest_number(*v) : "");
    }
    rows.push_back(std::move(row));
  }
  print_csv(header, rows);
  return 0;
}

} // namespace

int cmd_runs(Args& args) {
  const std::string path = args.value("--db", db::kDefaultStorePath);
  const auto material = args.value("--material");
  const auto campaign = args.value("--campaign");
  const auto status = args.value("--status");
  const bool json = args.flag("--json");
  const bool csv = args.flag("--csv");
  const auto action = args.positional(0);
  const auto extra = args.positional(0); // positional() counts the tokens not yet taken
  args.finish();

  if (!action) throw InputError(std::string("runs needs an action; usage: ") + kUsage);
  if (json && csv) throw InputError("--json and --csv are exclusive");
  if (*action == "show") {
    if (!extra)
      throw InputError("runs show needs a run id; usage: runs show ID [--db FILE] [--json]");
    if (material || campaign || status || csv)
      throw InputError("runs show takes only ID, --db and --json");
    const db::RunId id = parse_run_id(*extra);
    const db::Store store(path, db::OpenMode::read_only);
    const auto run = store.run(id);
    if (!run) throw InputError("no run " + std::to_string(id.value) + " in store " + store.path());
    return show(*run, json);
  }
  if (*action != "list" && *action != "export")
    throw InputError("runs: unknown action \"" + *action + "\"; usage: " + kUsage);
  if (extra) throw InputError("runs " + *action + ": unexpected argument \"" + *extra + "\"");
  const db::Store store(path, db::OpenMode::read_only);
  const auto runs = store.runs(make_filter(store, material, campaign, status));
  return *action == "list" ? list(runs, json, csv, store.path()) : export_runs(runs, json);
}

} // namespace demcal::cli
