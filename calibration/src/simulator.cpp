#include "demcal/calibration/simulator.hpp"

#include "demcal/calibration/analytic_simulator.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::calibration {

Simulator::~Simulator() = default;

std::optional<SimulationResult> Simulator::remeasure(const Parameters&,
                                                     const std::map<std::string, double>&,
                                                     const std::map<std::string, Curve>&) const {
  return std::nullopt;
}

SimulationResult SimulationResult::failure(std::string reason, double wall_time_s) {
  SimulationResult r;
  r.status = Status::failed;
  r.reason = std::move(reason);
  r.wall_time_s = wall_time_s;
  return r;
}

namespace {

// The registration table of the simulators this library implements. experiments/ keeps its own
// table of the DEM lab tests; a program concatenates them in a SimulatorRegistry.
const SimulatorKind kBuiltin[] = {
    {"analytic",
     "closed-form polynomial responses with seeded noise and failure regions (testing the loop)",
     &AnalyticSimulator::from_json},
};

} // namespace

std::span<const SimulatorKind> builtin_simulator_kinds() {
  return kBuiltin;
}

SimulatorRegistry::SimulatorRegistry() : SimulatorRegistry({builtin_simulator_kinds()}) {}

SimulatorRegistry::SimulatorRegistry(std::vector<std::span<const SimulatorKind>> tables) {
  for (const auto& table : tables)
    for (const SimulatorKind& k : table) {
      DEMCAL_ASSERT(k.name != nullptr && k.make != nullptr, "incomplete simulator table row");
      DEMCAL_ASSERT(find(k.name) == nullptr,
                    std::string("simulator kind \"") + k.name + "\" registered twice");
      kinds_.push_back(k);
    }
}

const SimulatorKind* SimulatorRegistry::find(std::string_view name) const {
  for (const SimulatorKind& k : kinds_)
    if (name == k.name) return &k;
  return nullptr;
}

std::vector<std::string> SimulatorRegistry::names() const {
  std::vector<std::string> out;
  for (const SimulatorKind& k : kinds_)
    out.emplace_back(k.name);
  return out;
}

std::unique_ptr<Simulator> SimulatorRegistry::make(const JsonNode& node) const {
  node.require_object();
  const std::string kind = node.string("kind");
  const SimulatorKind* k = find(kind);
  if (k == nullptr) {
    std::string list;
    for (const std::string& n : names())
      list += (list.empty() ? "" : ", ") + n;
    node.child("kind").fail("unknown simulator kind \"" + kind + "\" (registered: " + list + ")");
  }
  std::unique_ptr<Simulator> s = k->make(node);
  DEMCAL_ASSERT(s != nullptr, std::string("simulator factory \"") + k->name + "\" returned null");
  return s;
}

} // namespace demcal::calibration
