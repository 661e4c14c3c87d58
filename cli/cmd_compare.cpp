// demcal compare: a stored campaign's surrogates against its simulations, and optionally against
// fresh validation simulations (parsing, wiring, printing only; the comparison is calibration/,
// docs/calibration.md, "Comparing the surrogate with simulations").
//
// Without --validate the store is only read (never created, changed or migrated). --validate N
// adds N runs to the campaign, so it opens the store for writing, which must exist.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "demcal/calibration/compare.hpp"
#include "demcal/calibration/report.hpp"
#include "demcal/db/store.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "registry.hpp"
#include "table.hpp"

namespace demcal::cli {

namespace {

// The command table's usage (commands.cpp), the one `demcal compare --help` prints.
const std::string kUsage = usage_line("compare");

// Seeds are stored as JSON numbers and SQLite integers; 2^53 keeps them exact in both.
constexpr long long kMaxSeed = 9007199254740992LL;

/// By name first (names may look like numbers), then by id; no key: the newest campaign.
db::CampaignRecord resolve(const db::Store& store, const std::optional<std::string>& key) {
  const std::vector<db::CampaignRecord> all = store.campaigns();
  if (all.empty())
    throw InputError("store " + store.path() +
                     " holds no campaign; run one first with `demcal campaigns run --config FILE`");
  if (!key) return all.back(); // campaigns() is by id: the last one was created last
  if (auto c = store.find_campaign(*key)) return *c;
  const bool digits = !key->empty() && key->size() < 19 &&
                      key->find_first_not_of("0123456789") == std::string::npos;
  if (digits)
    if (auto c = store.campaign(db::CampaignId{std::stoll(*key)})) return *c;
  throw InputError("no campaign named or numbered \"" + *key + "\" in store " + store.path() +
                   " (see `demcal campaigns list`)");
}

std::string num(double v) {
  return std::isfinite(v) ? fmt_g(v, 6) : std::string("-");
}

std::string stat(double v) {
  return std::isfinite(v) ? fmt_f(v, 4) : std::string("n/a");
}

std::string score_text(const calibration::PredictionScore& s) {
  if (s.n == 0) return "0 runs";
  return std::to_string(s.n) + (s.n == 1 ? " run" : " runs") + ", RMSE " + num(s.rmse) + ", R^2 " +
         stat(s.r2) + ", max abs. error " + num(s.max_abs_error) + ", mean rel. error " +
         fmt_f(100.0 * s.mean_relative_error, 2) + " %";
}

void print_text(const calibration::CampaignComparison& c,
                const std::optional<calibration::ValidationReport>& v, std::uint64_t seed) {
  std::string rounds;
  for (int r : c.rounds)
    rounds += (rounds.empty() ? "" : ", ") + std::to_string(r);
  std::printf("campaign %s (id %lld): surrogates of round %d (%s; rounds with surrogates: %s)\n",
              c.name.c_str(), static_cast<long long>(c.campaign.value), c.round,
              c.best ? "the best verified round" : "not the best verified round", rounds.c_str());
  std::printf("targets:");
  for (const calibration::TargetSpec& t : c.targets)
    std::printf(" %s = %s", t.response.c_str(), num(t.measured).c_str());
  std::printf("\n");
  if (c.data) {
    std::printf("data: dataset %lld \"%s\" (%s)\n", static_cast<long long>(c.data->id.value),
                c.data->name.c_str(), c.data->source.c_str());
    for (const std::string& line : c.provenance)
      std::printf("  %s\n", line.c_str());
  } else {
    std::printf("data: no dataset stored with this campaign (a campaign file without \"data\"); "
                "the targets' sources are unknown\n");
  }
  for (const calibration::ResponseComparison& r : c.responses) {
    std::printf("\n%s: %s surrogate #%lld fitted to %zu runs: R^2 %s, Q^2 %s\n", r.response.c_str(),
                r.model.c_str(), static_cast<long long>(r.surrogate.value), r.fitted,
                stat(r.r2).c_str(), stat(r.q2).c_str());
    std::vector<Row> rows;
    for (const calibration::ParityPoint& p : r.points) {
      const double rel = (p.predicted - p.simulated) / std::abs(p.simulated);
      rows.push_back({std::to_string(p.run.value), p.role, std::to_string(p.round),
                      std::to_string(p.seed), p.fitted() ? "yes" : "no", num(p.simulated),
                      num(p.predicted), num(p.loo),
                      std::isfinite(rel) ? fmt_f(100.0 * rel, 2) + " %" : std::string("-")});
    }
    print_table(
        {"run", "role", "round", "seed", "fitted", "simulated", "predicted", "loo", "rel. error"},
        rows);
    std::printf("held out (done runs not fitted): %s\n", score_text(r.held_out).c_str());
    if (v) std::printf("validation: %s\n", score_text(r.validation).c_str());
  }
  if (v) {
    std::printf("\nvalidation: %zu random points (seed %llu): %zu computed, %zu reused from the "
                "store, %zu failed\n",
                v->points.size(), static_cast<unsigned long long>(seed), v->computed, v->reused,
                v->failures.size());
    for (const calibration::RunOutcome& f : v->failures)
      std::printf("  run %lld failed: %s\n", static_cast<long long>(f.id.value), f.reason.c_str());
  }
  if (!c.failed.empty()) {
    std::printf("\nfailed runs of the campaign (not compared):\n");
    for (const calibration::RunOutcome& f : c.failed)
      std::printf("  run %lld (seed %lld): %s\n", static_cast<long long>(f.id.value),
                  static_cast<long long>(f.seed), f.reason.c_str());
  }
}

} // namespace

int cmd_compare(Args& args) {
  const std::string path = args.value("--db", db::kDefaultStorePath);
  const auto key = args.value("--campaign");
  const long long round = args.integer("--round", -1, 0, 1000000);
  const long long points = args.integer("--validate", 0, 1, 100000);
  const bool validating = points > 0;
  const long long seed_arg = args.integer("--seed", -1, 0, kMaxSeed);
  const long long jobs = args.integer("--jobs", 1, 1, 256);
  const bool json = args.flag("--json");
  const auto out_dir = args.value("--out");
  const auto extra = args.positional(0);
  args.finish();
  if (extra) throw InputError("compare: unexpected argument \"" + *extra + "\"; usage: " + kUsage);
  if (!validating && (seed_arg >= 0 || jobs != 1))
    throw InputError("compare: --seed and --jobs apply to --validate N only; usage: " +
                     std::string(kUsage));

  // Validation writes runs: the store must exist (a typo must not create an empty one).
  if (validating && !std::filesystem::exists(path))
    throw InputError("store " + path + " does not exist");
  db::Store store(path, validating ? db::OpenMode::read_write : db::OpenMode::read_only);
  const db::CampaignRecord campaign = resolve(store, key);
  calibration::CampaignComparison c = calibration::compare_campaign(
      store, campaign.id, round >= 0 ? std::optional<int>(static_cast<int>(round)) : std::nullopt);

  std::optional<calibration::ValidationReport> report;
  const auto seed = static_cast<std::uint64_t>(seed_arg >= 0 ? seed_arg : c.seed);
  if (validating) {
    const std::unique_ptr<calibration::Simulator> simulator =
        calibration::rebuild_simulator(campaign, simulator_registry());
    calibration::ValidationOptions o;
    o.points = static_cast<std::size_t>(points);
    o.seed = seed;
    o.jobs = static_cast<int>(jobs);
    o.progress = [](const calibration::Progress& p) {
      std::string line = "demcal compare: validation: " + p.message;
      if (p.total > 0 && p.done > 0)
        line += " [" + std::to_string(p.done) + "/" + std::to_string(p.total) + "]";
      std::fprintf(stderr, "%s\n", line.c_str());
      std::fflush(stderr);
    };
    report = calibration::validate(*simulator, c.space, store, c, o);
  }

  if (out_dir) {
    std::error_code ec;
    std::filesystem::create_directories(*out_dir, ec);
    if (ec) throw InputError("cannot create directory " + *out_dir + ": " + ec.message());
    for (const calibration::ResponseComparison& r : c.responses) {
      const std::filesystem::path file =
          std::filesystem::path(*out_dir) / calibration::parity_file_name(r.response);
      std::ofstream f(file, std::ios::binary | std::ios::trunc);
      f << calibration::parity_svg(r, c.tolerance);
      f.close();
      if (!f) throw InputError("cannot write " + file.string());
      std::fprintf(stderr, "demcal compare: wrote %s\n", file.string().c_str());
    }
  }

  if (json) {
    nlohmann::json j = calibration::to_json(c);
    j["store"] = store.path();
    if (report) {
      nlohmann::json failures = nlohmann::json::array();
      for (const calibration::RunOutcome& f : report->failures)
        failures.push_back({{"run", f.id.value}, {"reason", f.reason}});
      nlohmann::json runs = nlohmann::json::array();
      for (db::RunId id : report->runs)
        runs.push_back(id.value);
      j["validation"] = {{"points", report->points.size()},
                         {"seed", seed},
                         {"runs", runs},
                         {"computed", report->computed},
                         {"reused", report->reused},
                         {"failures", failures}};
    }
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    print_text(c, report, seed);
  }
  return 0;
}

} // namespace demcal::cli
