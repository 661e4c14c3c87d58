#include "demcal/db/records.hpp"

#include <array>
#include <utility>

#include "demcal/db/hash.hpp"

namespace demcal::db {

namespace {

// One table per enum, in enumerator order; the words are also the values of the CHECK
// constraints in schema.cpp, so renaming one is a schema migration.
constexpr std::array<const char*, 5> kRunWords = {"pending", "running", "done", "failed",
                                                  "interrupted"};
constexpr std::array<const char*, 3> kCampaignWords = {"running", "done", "failed"};
constexpr std::array<const char*, 4> kCalibrationWords = {"optimised", "verified", "rejected",
                                                          "failed"};

template <class E, std::size_t N>
std::optional<E> parse_word(const std::array<const char*, N>& words, std::string_view s) {
  for (std::size_t i = 0; i < N; ++i)
    if (s == words[i]) return static_cast<E>(i);
  return std::nullopt;
}

nlohmann::json text_or_null(const std::string& s) {
  return s.empty() ? nlohmann::json(nullptr) : nlohmann::json(s);
}

template <class T> nlohmann::json optional_or_null(const std::optional<T>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

} // namespace

const char* to_string(RunStatus s) {
  return kRunWords.at(static_cast<std::size_t>(s));
}
const char* to_string(CampaignStatus s) {
  return kCampaignWords.at(static_cast<std::size_t>(s));
}
const char* to_string(CalibrationStatus s) {
  return kCalibrationWords.at(static_cast<std::size_t>(s));
}

std::optional<RunStatus> parse_run_status(std::string_view s) {
  return parse_word<RunStatus>(kRunWords, s);
}
std::optional<CampaignStatus> parse_campaign_status(std::string_view s) {
  return parse_word<CampaignStatus>(kCampaignWords, s);
}
std::optional<CalibrationStatus> parse_calibration_status(std::string_view s) {
  return parse_word<CalibrationStatus>(kCalibrationWords, s);
}

std::string run_status_words() {
  std::string out;
  for (const char* w : kRunWords) {
    if (!out.empty()) out += ", ";
    out += w;
  }
  return out;
}

Response Response::scalar(std::string name, double value) {
  Response r;
  r.name = std::move(name);
  r.value = value;
  return r;
}

Response Response::curve_of(std::string name, nlohmann::json points) {
  Response r;
  r.name = std::move(name);
  r.curve = std::move(points);
  return r;
}

nlohmann::json RunSpec::config() const {
  return nlohmann::json{{"experiment", experiment}, {"experiment_kind", experiment_kind},
                        {"fidelity", fidelity},     {"material", material},
                        {"parameters", parameters}, {"seed", seed}};
}

std::string RunSpec::config_hash() const {
  return canonical_hash(config());
}

nlohmann::json responses_json(const std::vector<Response>& responses, bool with_curves) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& r : responses) {
    if (!r.is_curve())
      j[r.name] = r.value;
    else if (with_curves)
      j[r.name] = r.curve;
  }
  return j;
}

void to_json(nlohmann::json& j, const RunRecord& r) {
  j = {{"id", r.id},
       {"campaign_id", optional_or_null(r.campaign)},
       {"campaign", text_or_null(r.campaign_name)},
       {"status", to_string(r.status)},
       {"reason", text_or_null(r.reason)},
       {"material", r.material},
       {"experiment", r.experiment_kind},
       {"fidelity", r.fidelity},
       {"seed", r.seed},
       {"attempts", r.attempts},
       {"config_hash", r.config_hash},
       {"demcal_version", r.demcal_version},
       {"git_revision", r.git_revision},
       {"created_at", r.created_at},
       {"started_at", text_or_null(r.started_at)},
       {"ended_at", text_or_null(r.ended_at)},
       {"wall_time_s", optional_or_null(r.wall_time_s)},
       {"parameters", r.parameters},
       {"responses", responses_json(r.responses)},
       {"config", r.config}};
}

void to_json(nlohmann::json& j, const CampaignRecord& r) {
  j = {{"id", r.id},
       {"name", r.name},
       {"status", to_string(r.status)},
       {"design", r.design},
       {"factors", r.factors},
       {"fidelity", r.fidelity},
       {"seeds", r.seeds},
       {"config_hash", r.config_hash},
       {"created_at", r.created_at},
       {"updated_at", r.updated_at},
       {"config", r.config},
       {"simulator", r.simulator}};
}

void to_json(nlohmann::json& j, const RunCounts& n) {
  j = {{"pending", n.pending}, {"running", n.running},         {"done", n.done},
       {"failed", n.failed},   {"interrupted", n.interrupted}, {"total", n.total()}};
}

void to_json(nlohmann::json& j, const SurrogateRecord& r) {
  j = {{"id", r.id},
       {"campaign_id", r.campaign},
       {"type", r.type},
       {"coefficients", r.coefficients},
       {"diagnostics", r.diagnostics},
       {"created_at", r.created_at}};
}

void to_json(nlohmann::json& j, const DatasetRecord& r) {
  j = {{"id", r.id},         {"name", r.name},       {"material", r.material},
       {"source", r.source}, {"content", r.content}, {"created_at", r.created_at}};
}

void to_json(nlohmann::json& j, const CalibrationRecord& r) {
  j = {{"id", r.id},
       {"campaign_id", r.campaign},
       {"surrogate_id", optional_or_null(r.surrogate)},
       {"dataset_id", optional_or_null(r.dataset)},
       {"status", to_string(r.status)},
       {"reason", text_or_null(r.reason)},
       {"optimiser", r.optimiser},
       {"optimum", r.optimum},
       {"intervals", r.intervals},
       {"predicted", r.predicted},
       {"verified", r.verified},
       {"verification_run_id", optional_or_null(r.verification_run)},
       {"error", optional_or_null(r.error)},
       {"created_at", r.created_at},
       {"updated_at", r.updated_at}};
}

} // namespace demcal::db
