#include "demcal/experiments/ft4_parameters.hpp"

#include <cmath>
#include <fstream>
#include <limits>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::experiments {

const std::vector<Ft4Preset>& ft4_presets() {
  // Radii and counts follow from the bed: 80 mm of a 50 mm vessel (157 cm^3) at a solid fraction
  // of about 0.5 holds 0.5 * 157 cm^3 / (5.728 r^3) pairs (a pair of aspect ratio 1.25 has the
  // volume of two spheres less their lens, 5.728 r^3); the fill is sized to overfill the vessel
  // whatever the packing (ft4.cpp), and the split removes the excess. Shear moduli are the softest
  // that keep overlaps below about 1 % of the radius under the blade's loads at each size
  // (docs/ft4.md).
  static const std::vector<Ft4Preset> presets = {
      {"micro", 4.0e-3, 250, 0.2e6, 0.07, false, "tests: a few hundred pairs, seconds"},
      {"quick", 2.6e-3, 860, 0.5e6, 0.07, false,
       "the README main job: about 800 pairs after the split, about a minute on 2 cores"},
      {"standard", 0.77e-3, 33000, 5.0e6, 0.07, true,
       "about 30000 pairs after the split, like public LIGGGHTS FT4 models"},
      {"paper", 0.30e-3, 560000, 10.0e6, 0.07, true,
       "the seed's scale (particles about 100x the real size), for clusters"},
  };
  return presets;
}

const Ft4Preset& ft4_preset(const std::string& name) {
  std::string list;
  for (const Ft4Preset& p : ft4_presets()) {
    if (p.name == name) return p;
    list += (list.empty() ? "" : ", ") + p.name;
  }
  throw InputError("unknown fidelity preset \"" + name + "\" (allowed: " + list + ")");
}

namespace {

struct Spec {
  const char* name;
  Range range;
  double Ft4Parameters::*field;
};

const std::vector<Spec>& specs() {
  static const std::vector<Spec> s = {
      {"e", {0.0, 1.0, true, false}, &Ft4Parameters::e},
      {"mu_pp", {0.0, 10.0, false, false}, &Ft4Parameters::mu_pp},
      {"chi", {0.0, 1.0, false, false}, &Ft4Parameters::chi},
      {"psi", {0.0, 1.0, false, false}, &Ft4Parameters::psi},
      {"f0", {-std::numeric_limits<double>::infinity(), 0.0, false, false}, &Ft4Parameters::f0},
      {"surface_energy", Range::non_negative(), &Ft4Parameters::surface_energy},
      {"rho_s", {1.0, 30000.0, false, false}, &Ft4Parameters::rho_s},
      {"lambda_p", {0.0, 1.0, false, true}, &Ft4Parameters::lambda_p},
      {"K_tm", {0.0, 10.0, true, false}, &Ft4Parameters::K_tm},
      {"n", {1.5, 1.5, false, false}, &Ft4Parameters::n},
      {"x", {1.0, 20.0, false, false}, &Ft4Parameters::x},
      {"mu_r", {0.0, 1.0, false, false}, &Ft4Parameters::mu_r},
      {"poisson_ratio", {0.0, 0.5, false, true}, &Ft4Parameters::poisson_ratio},
  };
  return s;
}

const Spec& spec(const std::string& name) {
  for (const Spec& s : specs())
    if (name == s.name) return s;
  std::string list;
  for (const Spec& s : specs())
    list += (list.empty() ? "" : ", ") + std::string(s.name);
  throw InputError("unknown DEM parameter \"" + name + "\" (allowed: " + list + ")");
}

} // namespace

const std::vector<std::string>& ft4_parameter_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const Spec& s : specs())
      out.emplace_back(s.name);
    return out;
  }();
  return names;
}

const std::vector<std::string>& ft4_factor_names() {
  static const std::vector<std::string> names = {"e",  "mu_pp",          "chi",  "psi",
                                                 "f0", "surface_energy", "rho_s"};
  return names;
}

std::string ft4_parameter_range(const std::string& name) {
  if (name == "n") return "1.5 (k1 = (4/3) E* sqrt(R*) holds for n = 3/2 only)";
  return spec(name).range.describe();
}

void set_parameter(Ft4Parameters& p, const std::string& name, double value) {
  const Spec& s = spec(name);
  if (!std::isfinite(value) || !s.range.contains(value))
    throw InputError("DEM parameter " + name + " = " + fmt_g(value, 6) + " is outside " +
                     ft4_parameter_range(name));
  p.*s.field = value;
}

double get_parameter(const Ft4Parameters& p, const std::string& name) {
  return p.*spec(name).field;
}

void apply(Ft4Parameters& p, const calibration::Parameters& values) {
  for (const auto& [name, v] : values)
    set_parameter(p, name, v);
}

void validate(const Ft4Parameters& p, const std::string& where) {
  for (const Spec& s : specs()) {
    const double v = p.*s.field;
    if (!std::isfinite(v) || !s.range.contains(v))
      throw InputError(where + ": " + s.name + " = " + fmt_g(v, 6) + " is outside " +
                       ft4_parameter_range(s.name));
  }
  ft4_preset(p.preset);
}

Ft4Parameters parameters_from_json(const JsonNode& node) {
  node.require_object();
  node.allow_keys({"format", "version", "name", "material", "preset", "source", "parameters",
                   "parameter_sources", "description"});
  if (node.has("format") && node.string("format") != "demcal-parameters")
    node.child("format").fail("expected \"demcal-parameters\"");
  if (node.has("version")) node.integer("version", 1, 1);
  Ft4Parameters p;
  p.material = node.string("material", "");
  p.source = node.string("source", "");
  p.preset = node.string("preset", "quick");
  try {
    ft4_preset(p.preset);
  } catch (const InputError& e) {
    node.child("preset").fail(e.what());
  }
  const JsonNode values = node.child("parameters");
  values.require_object();
  for (const auto& item : values.raw().items()) {
    const Spec* found = nullptr;
    for (const Spec& s : specs())
      if (item.key() == s.name) found = &s;
    if (!found) {
      try {
        spec(item.key());
      } catch (const InputError& e) {
        values.child(item.key()).fail(e.what());
      }
    }
    const Range r = std::string(found->name) == "n" ? Range::closed(1.5, 1.5) : found->range;
    p.*found->field = values.number(item.key(), r);
  }
  return p;
}

Ft4Parameters load_parameters(const std::string& file) {
  const nlohmann::json j = JsonNode::load_file(file);
  JsonNode root(j, file);
  // A material file carries its default set under "dem_parameters".
  if (root.raw().is_object() && root.has("dem_parameters") && !root.has("parameters")) {
    Ft4Parameters p = parameters_from_json(root.child("dem_parameters"));
    if (p.material.empty()) p.material = root.string("name", "");
    return p;
  }
  return parameters_from_json(root);
}

nlohmann::json to_json(const Ft4Parameters& p) {
  nlohmann::json values = nlohmann::json::object();
  for (const Spec& s : specs())
    values[s.name] = p.*s.field;
  return {{"format", "demcal-parameters"},
          {"version", 1},
          {"material", p.material},
          {"preset", p.preset},
          {"source", p.source},
          {"parameters", values}};
}

void save_parameters(const Ft4Parameters& p, const std::string& file) {
  std::ofstream out(file);
  if (!out) throw InputError(file + ": cannot write the parameter file");
  out << to_json(p).dump(2) << "\n";
  if (!out) throw InputError(file + ": cannot write the parameter file");
}

Ft4Parameters rescaled(const Ft4Parameters& p, const Ft4Preset& to, std::string* warning) {
  if (warning) warning->clear();
  const Ft4Preset& from = ft4_preset(p.preset);
  // `to` may be a preset with its radius changed (the particle_size effect): compare radii.
  if (p.preset == to.name && from.particle_radius == to.particle_radius) return p;
  const double s = to.particle_radius / from.particle_radius;
  Ft4Parameters out = p;
  out.preset = to.name;
  out.f0 = p.f0 * s * s;
  out.surface_energy = p.surface_energy * s;
  if (warning)
    *warning = "parameter set " + (p.material.empty() ? std::string() : p.material + " ") +
               "was made at the " + from.name + " preset; rescaled to " + to.name +
               " (radius ratio " + fmt_g(s, 4) + "): f0 " + fmt_g(p.f0, 4) + " -> " +
               fmt_g(out.f0, 4) + " N, surface_energy " + fmt_g(p.surface_energy, 4) + " -> " +
               fmt_g(out.surface_energy, 4) + " J/m^2";
  return out;
}

} // namespace demcal::experiments
