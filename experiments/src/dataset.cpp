#include "demcal/experiments/dataset.hpp"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "demcal/experiments/materials.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::experiments {

namespace fs = std::filesystem;

namespace {

/// A "source" must say something: an empty one is as good as none.
std::string required_source(const JsonNode& node) {
  const std::string s = node.string("source");
  if (s.find_first_not_of(" \t") == std::string::npos)
    node.child("source").fail("empty \"source\": every number must say where it comes from");
  return s;
}

SourcedNumber sourced_number(const JsonNode& parent, const std::string& key, Range range) {
  const JsonNode n = parent.child(key);
  n.allow_keys({"value", "source"});
  return {n.number("value", range), required_source(n)};
}

/// Material names are file stems and CSV cells: letters, digits, '_', '-', '.'.
void check_name(const JsonNode& parent, const std::string& key) {
  const std::string name = parent.string(key);
  const bool ok = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
  if (!ok)
    parent.child(key).fail("\"" + name + "\" is not a name (letters, digits, '_', '-', '.')");
}

/// "format" and "schema_version" come together; without both the file is of the format that
/// predates them (read as version 1, which only added keys).
int schema_version(const JsonNode& root, const char* format, bool& versioned) {
  versioned = root.has("format");
  if (!versioned) {
    if (root.has("schema_version"))
      root.child("schema_version")
          .fail("\"schema_version\" needs \"format\": \"" + std::string(format) + "\"");
    return kDatasetSchemaVersion;
  }
  if (root.string("format") != format)
    root.child("format").fail("expected \"" + std::string(format) + "\"");
  const JsonNode v = root.child("schema_version");
  if (!v.raw().is_number_integer())
    v.fail(std::string("expected an integer, got ") + v.raw().type_name());
  const long long n = v.raw().get<long long>();
  if (n < 1) v.fail("schema versions start at 1");
  if (n > kDatasetSchemaVersion)
    v.fail("schema version " + std::to_string(n) + " is newer than this demcal reads (up to " +
           std::to_string(kDatasetSchemaVersion) + "); update demcal");
  return static_cast<int>(n);
}

CielabColour parse_colour(const JsonNode& n) {
  n.allow_keys({"L", "a", "b", "source"});
  CielabColour c;
  c.L = n.number("L", Range::closed(0.0, 100.0));
  c.a = n.number("a", Range::closed(-128.0, 128.0));
  c.b = n.number("b", Range::closed(-128.0, 128.0));
  c.source = required_source(n);
  return c;
}

std::string g(double v) {
  return fmt_g(v, 10);
}

} // namespace

nlohmann::ordered_json json_number(double v) {
  if (std::isfinite(v) && v == std::trunc(v) && std::abs(v) < 9.0e15)
    return static_cast<std::int64_t>(v);
  return v;
}

DatasetKind dataset_kind(const nlohmann::json& doc, const std::string& file) {
  const JsonNode root(doc, file);
  root.require_object();
  if (!root.has("format")) return DatasetKind::material;
  const std::string f = root.string("format");
  if (f == kMaterialFormat) return DatasetKind::material;
  if (f == kMixingFormat) return DatasetKind::mixing;
  root.child("format").fail("unknown dataset format \"" + f + "\" (allowed: " + kMaterialFormat +
                            ", " + kMixingFormat + "; docs/datasets.md)");
}

MaterialMeasurements parse_measurements(const JsonNode& meas) {
  MaterialMeasurements m;
  meas.allow_keys({"ft4_bfe", "bulk_density_kg_m3", "source"});
  if (meas.has("source")) meas.string("source"); // a note on the whole set (unversioned files)
  if (meas.has("ft4_bfe")) {
    std::map<long long, std::string> tests;                           // test -> path
    std::map<std::pair<double, long long>, std::string> speed_repeat; // -> path
    std::map<double, long long> at_speed;
    for (const JsonNode& t : meas.array("ft4_bfe", 1)) {
      t.allow_keys(
          {"test", "tip_speed_mm_s", "repeat", "E_T_mJ", "cv_percent", "cv", "Ec_curve", "source"});
      Ft4BfeResult r;
      if (t.has("test")) {
        r.test = t.integer("test", 1, 1000000);
        if (const auto it = tests.find(*r.test); it != tests.end())
          t.child("test").fail("test " + std::to_string(*r.test) + " appears twice (also " +
                               it->second + ")");
        tests[*r.test] = t.path();
      }
      r.tip_speed_mm_s = t.number("tip_speed_mm_s", {0.0, 1000.0, true, false});
      const long long seen = at_speed[r.tip_speed_mm_s]++;
      r.repeat = t.integer("repeat", 1, 1000000, seen + 1);
      if (const auto it = speed_repeat.find({r.tip_speed_mm_s, r.repeat}); it != speed_repeat.end())
        (t.has("repeat") ? t.child("repeat") : t)
            .fail("repeat " + std::to_string(r.repeat) + " at " + g(r.tip_speed_mm_s) +
                  " mm/s appears twice (also " + it->second + ")");
      speed_repeat[{r.tip_speed_mm_s, r.repeat}] = t.path();
      r.E_T_mJ = t.number("E_T_mJ", {0.0, 1e9, true, false});
      if (t.has("cv_percent") && t.has("cv"))
        t.child("cv").fail("give the repeats' CV once, as \"cv_percent\"");
      if (t.has("cv_percent")) r.cv_percent = t.number("cv_percent", Range::closed(0.0, 100.0));
      if (t.has("cv")) r.cv_percent = 100.0 * t.number("cv", Range::closed(0.0, 1.0));
      if (t.has("Ec_curve")) {
        for (const JsonNode& p : t.array("Ec_curve", 1)) {
          if (!p.raw().is_array() || p.size() != 2) p.fail("expected [depth_mm, Ec_mJ]");
          const double z = p.at(0).as_number(Range::closed(0.0, 1000.0));
          const double e = p.at(1).as_number(Range::any());
          if (!r.Ec_curve.empty() && !(z > r.Ec_curve.back().first))
            p.at(0).fail("depth " + g(z) + " mm is not below the previous point's (" +
                         g(r.Ec_curve.back().first) + " mm): depths increase along the curve");
          r.Ec_curve.emplace_back(z, e);
        }
      }
      r.source = required_source(t);
      m.ft4_bfe.push_back(std::move(r));
    }
  }
  if (meas.has("bulk_density_kg_m3"))
    m.bulk_density_kg_m3 = sourced_number(meas, "bulk_density_kg_m3", {1.0, 30000.0, true, true});
  return m;
}

MaterialData parse_material_data(const nlohmann::json& doc, const std::string& file) {
  MaterialData d;
  d.file = file;
  d.json = doc;
  const JsonNode root(d.json, file);
  root.require_object();
  root.allow_keys({"format", "schema_version", "name", "description", "source", "facts",
                   "dem_parameters", "calibration_ranges", "measurements", "colour", "version"});
  d.schema_version = schema_version(root, kMaterialFormat, d.versioned);
  check_name(root, "name");
  d.name = root.string("name");
  d.description = root.string("description", "");
  if (!root.has("source")) root.fail("a material file needs a \"source\"");
  d.source = required_source(root);
  if (root.has("facts")) {
    const JsonNode facts = root.child("facts");
    facts.require_object();
    for (const auto& item : facts.raw().items()) {
      const JsonNode f = facts.child(item.key());
      if (item.key() == "colour_cielab") {
        d.colour = parse_colour(f);
        continue;
      }
      f.allow_keys({"value", "unit", "source"});
      if (!f.has("value") || !f.has("source"))
        f.fail("every fact needs a \"value\" and its \"source\"");
      if (f.has("unit")) f.string("unit");
      required_source(f);
    }
  }
  if (root.has("measurements")) {
    d.has_measurements = true;
    d.measurements = parse_measurements(root.child("measurements"));
  }
  return d;
}

MixingExperiment parse_mixing_experiment(const nlohmann::json& doc, const std::string& file,
                                         bool require_stops) {
  MixingExperiment x;
  x.file = file;
  x.json = doc;
  const JsonNode root(x.json, file);
  root.require_object();
  root.allow_keys({"format", "schema_version", "name", "description", "source", "mixer", "powders",
                   "fill_level_percent", "shaft_speed_rpm", "sampling_depth_mm", "sampling_points",
                   "stops"});
  bool versioned = false;
  if (!root.has("format")) root.fail("a mixing file needs \"format\": \"demcal-mixing\"");
  x.schema_version = schema_version(root, kMixingFormat, versioned);
  check_name(root, "name");
  x.name = root.string("name");
  x.description = root.string("description", "");
  x.source = required_source(root);
  x.mixer = root.string("mixer");

  const std::vector<JsonNode> powders = root.array("powders");
  if (powders.size() != 2)
    root.child("powders").fail("a mixing experiment mixes two powders, got " +
                               std::to_string(powders.size()));
  for (const JsonNode& p : powders) {
    p.allow_keys({"material", "mass_g", "side", "source"});
    MixingPowder mp;
    check_name(p, "material");
    mp.material = p.string("material");
    mp.mass_g = p.number("mass_g", {0.0, 1e7, true, false});
    mp.side = p.choice("side", {"low_x", "high_x"}, "");
    mp.source = required_source(p);
    x.powders.push_back(std::move(mp));
  }
  if (x.powders[0].material == x.powders[1].material)
    powders[1].child("material").fail("the two powders are the same material");
  if (!x.powders[0].side.empty() && x.powders[0].side == x.powders[1].side)
    powders[1].child("side").fail("both powders on the same side of a lateral fill");

  x.fill_level_percent = sourced_number(root, "fill_level_percent", {0.0, 100.0, true, false});
  x.shaft_speed_rpm = sourced_number(root, "shaft_speed_rpm", {0.0, 10000.0, true, false});
  if (root.has("sampling_depth_mm"))
    x.sampling_depth_mm = sourced_number(root, "sampling_depth_mm", {0.0, 10000.0, true, false});

  const JsonNode sp = root.child("sampling_points");
  sp.allow_keys({"frame", "source", "points"});
  x.sampling_frame = sp.string("frame");
  x.sampling_source = required_source(sp);
  for (const JsonNode& p : sp.array("points", 2)) {
    p.allow_keys({"point", "position_mm"});
    SamplingPoint s;
    const long long expect = static_cast<long long>(x.sampling_points.size()) + 1;
    s.point = static_cast<int>(p.integer("point", 1, 1000000));
    if (s.point != expect)
      p.child("point").fail("sampling points are numbered 1, 2, ... in order: expected " +
                            std::to_string(expect));
    s.position_mm = p.vec3("position_mm");
    x.sampling_points.push_back(s);
  }
  const int n_points = static_cast<int>(x.sampling_points.size());

  if (!root.has("stops")) {
    if (require_stops)
      root.fail("missing required key \"stops\" (the colorimeter readings at each stop)");
    return x;
  }
  for (const JsonNode& s : root.array("stops", require_stops ? 1 : 0)) {
    s.allow_keys({"time_s", "source", "readings"});
    MixingStop stop;
    stop.time_s = s.number("time_s", Range::non_negative());
    if (!x.stops.empty() && !(stop.time_s > x.stops.back().time_s))
      s.child("time_s").fail("stop at " + g(stop.time_s) + " s is not after the previous stop (" +
                             g(x.stops.back().time_s) + " s): stops are in time order");
    stop.source = required_source(s);
    std::vector<bool> seen(static_cast<std::size_t>(n_points) + 1, false);
    for (const JsonNode& r : s.array("readings")) {
      r.allow_keys({"point", "L", "a", "b"});
      LabReading lr;
      lr.point = static_cast<int>(r.integer("point", 1, n_points));
      if (seen[static_cast<std::size_t>(lr.point)])
        r.child("point").fail("a second reading at point " + std::to_string(lr.point));
      seen[static_cast<std::size_t>(lr.point)] = true;
      lr.L = r.number("L", Range::closed(0.0, 100.0));
      lr.a = r.number("a", Range::closed(-128.0, 128.0));
      lr.b = r.number("b", Range::closed(-128.0, 128.0));
      stop.readings.push_back(lr);
    }
    std::string missing;
    for (int p = 1; p <= n_points; ++p)
      if (!seen[static_cast<std::size_t>(p)])
        missing += (missing.empty() ? "" : ", ") + std::to_string(p);
    if (!missing.empty())
      s.child("readings")
          .fail("no reading at point(s) " + missing + ": every stop reads all " +
                std::to_string(n_points) + " sampling points");
    std::sort(stop.readings.begin(), stop.readings.end(),
              [](const LabReading& l, const LabReading& r) { return l.point < r.point; });
    x.stops.push_back(std::move(stop));
  }
  return x;
}

nlohmann::ordered_json measurements_to_json(const MaterialMeasurements& m) {
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  if (!m.ft4_bfe.empty()) {
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const Ft4BfeResult& r : m.ft4_bfe) {
      nlohmann::ordered_json e;
      if (r.test) e["test"] = *r.test;
      e["tip_speed_mm_s"] = json_number(r.tip_speed_mm_s);
      e["repeat"] = r.repeat;
      e["E_T_mJ"] = json_number(r.E_T_mJ);
      if (r.cv_percent) e["cv_percent"] = json_number(*r.cv_percent);
      if (!r.Ec_curve.empty()) {
        nlohmann::ordered_json c = nlohmann::ordered_json::array();
        for (const auto& [z, ec] : r.Ec_curve)
          c.push_back({json_number(z), json_number(ec)});
        e["Ec_curve"] = std::move(c);
      }
      e["source"] = r.source;
      list.push_back(std::move(e));
    }
    out["ft4_bfe"] = std::move(list);
  }
  if (m.bulk_density_kg_m3)
    out["bulk_density_kg_m3"] = {{"value", json_number(m.bulk_density_kg_m3->value)},
                                 {"source", m.bulk_density_kg_m3->source}};
  return out;
}

nlohmann::ordered_json stops_to_json(const std::vector<MixingStop>& stops) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const MixingStop& s : stops) {
    nlohmann::ordered_json readings = nlohmann::ordered_json::array();
    for (const LabReading& r : s.readings) {
      nlohmann::ordered_json e;
      e["point"] = r.point;
      e["L"] = json_number(r.L);
      e["a"] = json_number(r.a);
      e["b"] = json_number(r.b);
      readings.push_back(std::move(e));
    }
    nlohmann::ordered_json e;
    e["time_s"] = json_number(s.time_s);
    e["source"] = s.source;
    e["readings"] = std::move(readings);
    out.push_back(std::move(e));
  }
  return out;
}

const MaterialData& Dataset::material(const std::string& name) const {
  std::vector<const MaterialData*> hits;
  for (const MaterialData& m : materials)
    if (m.name == name) hits.push_back(&m);
  if (hits.size() == 1) return *hits.front();
  if (hits.size() > 1) {
    std::string list;
    for (const MaterialData* m : hits)
      list += (list.empty() ? "" : ", ") + m->file;
    throw InputError(path + ": material " + name + " is in several files (" + list +
                     "): which one holds its data is ambiguous");
  }
  if (materials.size() == 1 && mixing.empty())
    throw InputError(materials.front().file + ": /name is \"" + materials.front().name +
                     "\", but the data is wanted for " + name);
  std::string list;
  for (const MaterialData& m : materials)
    list += (list.empty() ? "" : ", ") + m.name;
  throw InputError(path + ": no material file named " + name +
                   (list.empty() ? std::string(" (it holds none)") : " (it holds: " + list + ")"));
}

const MixingExperiment& Dataset::mixing_experiment(const std::string& name) const {
  std::vector<const MixingExperiment*> hits;
  for (const MixingExperiment& m : mixing)
    if (m.name == name) hits.push_back(&m);
  if (hits.size() == 1) return *hits.front();
  if (hits.size() > 1)
    throw InputError(path + ": mixing experiment " + name + " is in several files (" +
                     hits[0]->file + ", " + hits[1]->file + ")");
  std::string list;
  for (const MixingExperiment& m : mixing)
    list += (list.empty() ? "" : ", ") + m.name;
  throw InputError(path + ": no mixing experiment named " + name +
                   (list.empty() ? std::string(" (it holds none)") : " (it holds: " + list + ")"));
}

Dataset load_dataset(const std::string& path) {
  Dataset d;
  d.path = path;
  std::vector<std::string> files;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    for (const auto& entry : fs::recursive_directory_iterator(path, ec))
      if (entry.is_regular_file() && entry.path().extension() == ".json")
        files.push_back(entry.path().string());
    if (ec) throw InputError(path + ": cannot read the directory: " + ec.message());
    std::sort(files.begin(), files.end());
    if (files.empty()) throw InputError(path + ": no dataset files (*.json) in this directory");
  } else {
    files.push_back(path);
  }
  auto add = [&d](const nlohmann::json& doc, const std::string& f) {
    if (dataset_kind(doc, f) == DatasetKind::mixing) {
      d.mixing.push_back(parse_mixing_experiment(doc, f));
    } else if (doc.contains("dem_parameters")) {
      // A full material file: its parameter set and ranges are validated too.
      d.materials.push_back(material_from_json(doc, f).data);
    } else {
      d.materials.push_back(parse_material_data(doc, f));
    }
  };
  for (const std::string& f : files) {
    const nlohmann::json doc = JsonNode::load_file(f);
    if (doc.is_object() && doc.contains("format") && doc["format"] == kDatasetBundleFormat) {
      const JsonNode root(doc, f);
      root.allow_keys({"format", "schema_version", "documents"});
      root.integer("schema_version", 1, kDatasetSchemaVersion);
      const std::vector<JsonNode> docs = root.array("documents", 1);
      for (std::size_t i = 0; i < docs.size(); ++i)
        add(docs[i].raw(), f + " /documents/" + std::to_string(i));
      continue;
    }
    add(doc, f);
  }
  return d;
}

std::vector<std::string> mixing_names() {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fs::path(data_directory()) / "mixing", ec))
    if (entry.path().extension() == ".json") out.push_back(entry.path().stem().string());
  std::sort(out.begin(), out.end());
  return out;
}

MixingExperiment find_mixing_experiment(const std::string& file_or_name, bool require_stops) {
  std::error_code ec;
  if (fs::is_regular_file(file_or_name, ec))
    return parse_mixing_experiment(JsonNode::load_file(file_or_name), file_or_name, require_stops);
  const std::vector<std::string> names = mixing_names();
  if (std::find(names.begin(), names.end(), file_or_name) == names.end()) {
    std::string list;
    for (const std::string& n : names)
      list += (list.empty() ? "" : ", ") + n;
    throw InputError("no mixing experiment file \"" + file_or_name + "\" and no bundled one of " +
                     "that name (bundled: " + (list.empty() ? std::string("none") : list) +
                     "; files in " + data_directory() + "/mixing)");
  }
  const std::string file = data_directory() + "/mixing/" + file_or_name + ".json";
  MixingExperiment x = parse_mixing_experiment(JsonNode::load_file(file), file, require_stops);
  if (x.name != file_or_name)
    throw InputError(file + ": /name is \"" + x.name + "\", expected \"" + file_or_name + "\"");
  return x;
}

std::vector<std::string> provenance_lines(const MaterialData& m) {
  std::vector<std::string> out;
  if (m.json.contains("facts"))
    for (const auto& item : m.json.at("facts").items()) {
      if (item.key() == "colour_cielab") continue;
      const nlohmann::json& f = item.value();
      const nlohmann::json& v = f.at("value");
      std::string text = v.is_string() ? v.get<std::string>() : v.dump();
      if (f.contains("unit")) text += " " + f.at("unit").get<std::string>();
      out.push_back(item.key() + " = " + text + ": " + f.at("source").get<std::string>());
    }
  if (m.colour)
    out.push_back("colour L* = " + g(m.colour->L) + ", a* = " + g(m.colour->a) +
                  ", b* = " + g(m.colour->b) + ": " + m.colour->source);
  for (const Ft4BfeResult& r : m.measurements.ft4_bfe) {
    std::string text = "FT4 BFE";
    if (r.test) text += " test " + std::to_string(*r.test);
    text += " at " + g(r.tip_speed_mm_s) + " mm/s, repeat " + std::to_string(r.repeat) +
            ": E_T = " + g(r.E_T_mJ) + " mJ";
    if (r.cv_percent) text += ", CV of the repeats " + g(*r.cv_percent) + " %";
    if (!r.Ec_curve.empty()) text += ", E_c(z) at " + std::to_string(r.Ec_curve.size()) + " depths";
    out.push_back(text + ": " + r.source);
  }
  if (m.measurements.bulk_density_kg_m3)
    out.push_back("split-bed bulk density = " + g(m.measurements.bulk_density_kg_m3->value) +
                  " kg/m^3: " + m.measurements.bulk_density_kg_m3->source);
  return out;
}

std::vector<std::string> provenance_lines(const MixingExperiment& x) {
  std::vector<std::string> out;
  for (const MixingPowder& p : x.powders)
    out.push_back("powder " + p.material + ": " + g(p.mass_g) + " g" +
                  (p.side.empty() ? "" : " at " + p.side) + ": " + p.source);
  out.push_back("fill level = " + g(x.fill_level_percent.value) +
                " %: " + x.fill_level_percent.source);
  out.push_back("shaft speed = " + g(x.shaft_speed_rpm.value) +
                " rpm: " + x.shaft_speed_rpm.source);
  if (x.sampling_depth_mm)
    out.push_back("sampling depth = " + g(x.sampling_depth_mm->value) +
                  " mm: " + x.sampling_depth_mm->source);
  out.push_back("positions of the " + std::to_string(x.sampling_points.size()) +
                " sampling points (" + x.sampling_frame + "): " + x.sampling_source);
  for (const MixingStop& s : x.stops)
    out.push_back("L*a*b* at " + std::to_string(s.readings.size()) + " points, stop at " +
                  g(s.time_s) + " s: " + s.source);
  return out;
}

void write_file_atomically(const std::string& path, const std::string& text) {
  const fs::path target(path);
  if (target.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(target.parent_path(), ec);
  }
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (!out) {
      std::remove(tmp.c_str());
      throw InputError(path + ": cannot write the file");
    }
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw InputError(path + ": cannot write the file: " + ec.message());
  }
}

} // namespace demcal::experiments
