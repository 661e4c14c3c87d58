// The effect library's registration table and the reading, validation and application of effect
// sets (effects.hpp, docs/effects.md).
#include <algorithm>
#include <sstream>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"
#include "effect_list.hpp"

namespace demcal::experiments {

const char* to_string(EffectRole r) {
  return r == EffectRole::candidate ? "candidate" : "truth_only";
}

const std::vector<EffectDefinition>& effect_library() {
  // Application order: geometry and kinematics first, then particle size (it changes the preset
  // the cohesion is rescaled to), then the contact physics, then the measurement models.
  static const std::vector<EffectDefinition> library = {
      effects::paddle_angle_error(), effects::shaft_speed_error(), effects::blade_twist_error(),
      effects::particle_size(),      effects::wall_adhesion(),     effects::mixer_wall_friction(),
      effects::cross_material(),     effects::rate_dependence(),   effects::chroma_nonlinearity(),
      effects::sampling_depth()};
  return library;
}

std::vector<std::string> effect_names(EffectRole role) {
  std::vector<std::string> names;
  for (const EffectDefinition& d : effect_library())
    if (d.role == role) names.push_back(d.name);
  return names;
}

namespace {

/// Comma-separated (appended piecewise: GCC 12 warns falsely on `"" + std::string` chains).
void append_item(std::string& list, const std::string& item) {
  if (!list.empty()) list += ", ";
  list += item;
}

std::string all_names() {
  std::string s;
  for (const EffectDefinition& d : effect_library())
    append_item(s, d.name);
  return s;
}

std::string parameter_names(const EffectDefinition& d) {
  std::string s;
  for (const EffectParameter& p : d.params)
    append_item(s, p.name);
  return s;
}

std::size_t library_index(const std::string& name) {
  const auto& lib = effect_library();
  for (std::size_t k = 0; k < lib.size(); ++k)
    if (lib[k].name == name) return k;
  return lib.size();
}

std::string range_text(const EffectParameter& p) {
  std::string s = "[";
  s += fmt_g(p.lo, 6);
  s += ", ";
  s += fmt_g(p.hi, 6);
  s += "]";
  if (p.unit != "1") {
    s += " ";
    s += p.unit;
  }
  return s;
}

} // namespace

const EffectDefinition& find_effect(const std::string& name) {
  const std::size_t k = library_index(name);
  if (k == effect_library().size())
    throw InputError("unknown effect \"" + name + "\" (known effects: " + all_names() + ")");
  return effect_library()[k];
}

EffectValues effect_values(const EffectSpec& spec, const std::string& where) {
  const EffectDefinition& d = find_effect(spec.name);
  for (const auto& entry : spec.params) {
    // A named reference, not a structured binding: clang before 16 cannot capture a binding in
    // the lambda below.
    const std::string& name = entry.first;
    const bool known = std::any_of(d.params.begin(), d.params.end(),
                                   [&](const EffectParameter& p) { return p.name == name; });
    if (!known)
      throw InputError(where + ": effect " + spec.name + " has no parameter \"" + name +
                       "\" (its parameters: " + parameter_names(d) + ")");
  }
  EffectValues v;
  for (const EffectParameter& p : d.params) {
    const auto it = spec.params.find(p.name);
    const double x = it == spec.params.end() ? p.default_value : it->second;
    if (!(x >= p.lo && x <= p.hi))
      throw InputError(where + ": effect " + spec.name + " parameter " + p.name + " = " +
                       fmt_g(x, 6) + " is outside its range " + range_text(p));
    v[p.name] = x;
  }
  return v;
}

void validate(const EffectSet& set, const std::string& where) {
  for (std::size_t i = 0; i < set.size(); ++i) {
    effect_values(set[i], where);
    for (std::size_t j = 0; j < i; ++j)
      if (set[j].name == set[i].name)
        throw InputError(where + ": effect " + set[i].name + " is given twice");
  }
}

EffectSet canonical(const EffectSet& set) {
  validate(set, "effects");
  EffectSet out;
  for (const EffectSpec& s : set) {
    const EffectValues v = effect_values(s, "effects");
    out.push_back({s.name, {v.begin(), v.end()}});
  }
  std::sort(out.begin(), out.end(), [](const EffectSpec& a, const EffectSpec& b) {
    return library_index(a.name) < library_index(b.name);
  });
  return out;
}

EffectSet parse_effects(const JsonNode& node) {
  node.require_object();
  EffectSet set;
  for (const auto& item : node.raw().items()) {
    const JsonNode e = node.child(item.key());
    if (library_index(item.key()) == effect_library().size())
      e.fail("unknown effect \"" + item.key() + "\" (known effects: " + all_names() + ")");
    e.require_object();
    const EffectDefinition& d = find_effect(item.key());
    EffectSpec spec{item.key(), {}};
    for (const auto& param : e.raw().items()) {
      const auto it = std::find_if(d.params.begin(), d.params.end(),
                                   [&](const EffectParameter& p) { return p.name == param.key(); });
      if (it == d.params.end())
        e.child(param.key())
            .fail("effect " + d.name + " has no parameter \"" + param.key() +
                  "\" (its parameters: " + parameter_names(d) + ")");
      spec.params[param.key()] = e.number(param.key(), Range::closed(it->lo, it->hi));
    }
    set.push_back(std::move(spec));
  }
  return canonical(set);
}

nlohmann::json to_json(const EffectSet& set) {
  nlohmann::json j = nlohmann::json::object();
  for (const EffectSpec& s : canonical(set)) {
    nlohmann::json p = nlohmann::json::object();
    for (const auto& [name, value] : s.params)
      p[name] = value;
    j[s.name] = p;
  }
  return j;
}

void apply_effects(const EffectSet& set, Ft4Options& options, Ft4Parameters& params) {
  for (const EffectSpec& s : canonical(set)) {
    const EffectDefinition& d = find_effect(s.name);
    if (d.ft4) d.ft4(effect_values(s, "effects"), options, params);
  }
}

void apply_effects(const EffectSet& set, MixerOptions& options, Ft4Parameters& a,
                   Ft4Parameters& b) {
  for (const EffectSpec& s : canonical(set)) {
    const EffectDefinition& d = find_effect(s.name);
    if (d.mixer) d.mixer(effect_values(s, "effects"), options, a, b);
  }
}

void validate_knobs(const std::string& where, double radius_scale, double radius_spread,
                    const WallAdhesion& a) {
  auto bad = [&](const std::string& what) { throw InputError(where + ": " + what); };
  if (!(radius_scale >= 0.5 && radius_scale <= 1.5))
    bad("radius scale " + fmt_g(radius_scale, 6) + " is outside [0.5, 1.5]");
  if (!(radius_spread >= 0.0 && radius_spread <= 0.45))
    bad("radius spread " + fmt_g(radius_spread, 6) + " is outside [0, 0.45]");
  if (!(a.surface_energy_ratio >= 0.0 && a.surface_energy_ratio <= 10.0 &&
        a.pull_off_ratio >= 0.0 && a.pull_off_ratio <= 10.0))
    bad("steel adhesion ratios must be in [0, 10]");
}

std::string effect_table_markdown() {
  std::ostringstream out;
  out << "| effect | role | FT4 | mixer | measurement only | parameters (default, range) | "
         "refit with |\n"
      << "|---|---|---|---|---|---|---|\n";
  for (const EffectDefinition& d : effect_library()) {
    std::string params;
    for (const EffectParameter& p : d.params) {
      if (!params.empty()) params += "; ";
      params += p.name;
      params += " (" + fmt_g(p.default_value, 6) + ", " + range_text(p) + ")";
    }
    std::string refit;
    for (const std::string& f : d.interacts_with) {
      if (!refit.empty()) refit += ", ";
      refit += f;
    }
    out << "| `" << d.name << "` | " << to_string(d.role) << " | " << (d.ft4 ? "yes" : "no")
        << " | " << (d.mixer ? "yes" : "no") << " | " << (d.measurement_only ? "yes" : "no")
        << " | " << params << " | " << (refit.empty() ? "-" : refit) << " |\n";
  }
  return out.str();
}

} // namespace demcal::experiments
