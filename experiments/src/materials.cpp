#include "demcal/experiments/materials.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "demcal/util/error.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::experiments {

namespace fs = std::filesystem;

std::string data_directory() {
  if (const char* env = std::getenv("DEMCAL_DATA_DIR"); env && *env) return env;
  if (fs::is_directory(DEMCAL_DATA_DIR)) return DEMCAL_DATA_DIR;
  return DEMCAL_INSTALLED_DATA_DIR;
}

std::vector<std::string> material_names() {
  std::vector<std::string> out;
  const fs::path dir = fs::path(data_directory()) / "materials";
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (entry.path().extension() == ".json") out.push_back(entry.path().stem().string());
  std::sort(out.begin(), out.end());
  return out;
}

MaterialFile read_material_file(const std::string& path) {
  return material_from_json(JsonNode::load_file(path), path);
}

MaterialFile material_from_json(const nlohmann::json& doc, const std::string& path) {
  MaterialFile m;
  m.file = path;
  m.data = parse_material_data(doc, path);
  m.json = doc;
  m.name = m.data.name;
  const JsonNode root(m.json, path);
  m.defaults = parameters_from_json(root.child("dem_parameters"));
  if (m.defaults.material.empty()) m.defaults.material = m.name;
  if (m.defaults.source.empty())
    root.child("dem_parameters").fail("the default parameter set needs a \"source\"");
  if (root.has("calibration_ranges")) {
    const JsonNode r = root.child("calibration_ranges");
    r.require_object();
    m.ranges_preset = r.string("preset", m.defaults.preset);
    m.ranges_source = r.string("source", "");
    for (const auto& item : r.raw().items()) {
      if (item.key() == "preset" || item.key() == "source") continue;
      const JsonNode pair = r.child(item.key());
      if (std::find(ft4_factor_names().begin(), ft4_factor_names().end(), item.key()) ==
          ft4_factor_names().end())
        pair.fail("unknown calibration factor (allowed: e, mu_pp, chi, psi, f0, surface_energy, "
                  "rho_s)");
      if (!pair.raw().is_array() || pair.size() != 2) pair.fail("expected [low, high]");
      const double lo = pair.at(0).as_number(Range::any());
      const double hi = pair.at(1).as_number({lo, 1e300, true, false});
      Ft4Parameters probe;
      try {
        set_parameter(probe, item.key(), lo);
        set_parameter(probe, item.key(), hi);
      } catch (const InputError& e) {
        pair.fail(e.what());
      }
      m.ranges[item.key()] = {lo, hi};
    }
  }
  return m;
}

MaterialFile load_material(const std::string& name) {
  const std::vector<std::string> names = material_names();
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    std::string list;
    for (const std::string& n : names)
      list += (list.empty() ? "" : ", ") + n;
    throw InputError("unknown material \"" + name + "\" (known: " + list + "; files in " +
                     data_directory() + "/materials)");
  }
  MaterialFile m = read_material_file(data_directory() + "/materials/" + name + ".json");
  if (m.name != name)
    throw InputError(m.file + ": /name is \"" + m.name + "\", expected \"" + name + "\"");
  return m;
}

} // namespace demcal::experiments
