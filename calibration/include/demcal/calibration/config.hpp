#pragma once
// Campaign files (docs/calibration.md, "The campaign file"): one JSON document holding the
// simulator, the factors, the design, the surrogate, the optimiser, the targets and the loop's
// settings. Every key is validated with demcal::JsonNode (file, JSON path, allowed range; unknown
// keys rejected) before anything runs.
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "demcal/calibration/campaign.hpp"
#include "demcal/calibration/simulator.hpp"

namespace demcal::calibration {

struct CampaignFile {
  std::string file; ///< for messages
  std::unique_ptr<Simulator> simulator;
  /// Everything but Options::jobs and Options::progress, which are not the file's business.
  Options options;
};

/// Reads and validates a campaign file; InputError naming the file, the JSON path and the allowed
/// range. The simulator is built by `registry` from the "simulator" object.
CampaignFile read_campaign_file(const std::string& file, const SimulatorRegistry& registry);
/// The same from a parsed document; `file` is only used in messages.
CampaignFile parse_campaign(const nlohmann::json& j, const std::string& file,
                            const SimulatorRegistry& registry);

/// The Campaign of a file, run with `jobs` worker threads and `progress` (Campaign's own checks:
/// the design against the surrogate, the simulator against every planned point; their InputError
/// messages are prefixed with the file name). The CampaignFile must outlive the Campaign.
Campaign make_campaign(const CampaignFile& file, int jobs = 1, ProgressCallback progress = {});

} // namespace demcal::calibration
