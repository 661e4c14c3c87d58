// demcal simulate mixer --powders A.json B.json | --materials P_5 W_6 [--rpm N] [--stops t1,...]
//   [--fidelity quick] [--seed N] [--out DIR] [--vtk] ...: the MLH12 paddle mixer
//   (experiments/mixer.hpp, docs/mixer.md). Parses, wires and prints only.
#ifdef DEMCAL_HAVE_EXPERIMENTS
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "demcal/engine/mesh.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/experiments/mixer.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"

namespace demcal::cli {

namespace {

// The command table's usage (commands.cpp), the one `demcal simulate --help` prints.
const std::string kUsage = usage_line("simulate");

std::vector<double> parse_list(const std::string& flag, const std::string& text, double lo,
                               double hi, const std::string& what) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(v) || v < lo || v > hi)
      throw InputError("option " + flag + ": \"" + item + "\" is not " + what + " in [" +
                       fmt_g(lo, 6) + ", " + fmt_g(hi, 6) + "]");
    out.push_back(v);
  }
  if (out.empty()) throw InputError("option " + flag + ": no value given");
  return out;
}

experiments::Lab parse_colour(const std::string& flag, const std::string& text) {
  const std::vector<double> v = parse_list(flag, text, -200.0, 200.0, "a CIELAB value");
  if (v.size() != 3 || v[0] < 0.0 || v[0] > 100.0)
    throw InputError("option " + flag +
                     ": expected L,a,b with L in [0, 100] and a, b in [-200, "
                     "200], got \"" +
                     text + "\"");
  return {v[0], v[1], v[2]};
}

/// A powder from a bundled material name or from a file (a demcal-parameters file, or a material
/// file with its dem_parameters); its colour from the material file when there is one.
experiments::MixerPowder load_powder(const std::string& spec, bool is_file) {
  experiments::MixerPowder p;
  p.name = spec;
  std::optional<experiments::MaterialFile> mat;
  if (!is_file) {
    mat = experiments::load_material(spec);
    p.parameters = mat->defaults;
  } else {
    const nlohmann::json j = JsonNode::load_file(spec);
    if (j.is_object() && j.contains("dem_parameters")) {
      mat = experiments::read_material_file(spec);
      p.parameters = mat->defaults;
    } else {
      p.parameters = experiments::load_parameters(spec);
      const std::vector<std::string> known = experiments::material_names();
      if (!p.parameters.material.empty() &&
          std::find(known.begin(), known.end(), p.parameters.material) != known.end())
        mat = experiments::load_material(p.parameters.material);
    }
  }
  if (!p.parameters.material.empty() && !is_file) p.name = p.parameters.material;
  if (mat) {
    if (const auto c = experiments::material_colour(*mat)) {
      p.colour = c->first;
      p.colour_source = c->second;
    }
  }
  return p;
}

class MixerProgressLine {
public:
  MixerProgressLine() : tty_(::isatty(STDERR_FILENO) == 1) {}
  ~MixerProgressLine() {
    if (open_) std::fprintf(stderr, "\n");
  }
  MixerProgressLine(const MixerProgressLine&) = delete;
  MixerProgressLine& operator=(const MixerProgressLine&) = delete;
  void operator()(const experiments::MixerProgress& p) {
    if (p.phase != phase_) {
      if (open_) std::fprintf(stderr, "\n");
      open_ = false;
      phase_ = p.phase;
      if (!tty_) {
        std::fprintf(stderr, "demcal simulate mixer: %s (t = %s s simulated, %s s elapsed)\n",
                     p.phase.c_str(), fmt_g(p.sim_time, 4).c_str(), fmt_g(p.wall_time, 4).c_str());
        std::fflush(stderr);
      }
    }
    if (!tty_) return;
    std::fprintf(stderr, "\r%-12s %3d%%  t = %s s simulated, %s s elapsed\033[K", p.phase.c_str(),
                 static_cast<int>(100.0 * p.phase_fraction), fmt_g(p.sim_time, 4).c_str(),
                 fmt_g(p.wall_time, 4).c_str());
    std::fflush(stderr);
    open_ = true;
  }

private:
  bool tty_;
  bool open_ = false;
  std::string phase_;
};

} // namespace

int cmd_simulate_mixer(Args& args) {
  const auto powders = args.value("--powders");
  const auto materials = args.value("--materials");
  const double rpm = args.number("--rpm", 40.0, -1e300, 1e300);
  const auto stops = args.value("--stops");
  const std::string fidelity = args.value("--fidelity", "quick");
  const auto seed = args.integer("--seed", 1, 0, (1LL << 62));
  const std::string out = args.value("--out", "out/mixer");
  const bool vtk = args.flag("--vtk");
  const auto threads = args.integer("--threads", 0, 0, 1024);
  const auto masses = args.value("--masses");
  const auto colour_a = args.value("--colour-a");
  const auto colour_b = args.value("--colour-b");
  const std::string cross = args.value("--cross-rule", "average");
  const std::string mixing = args.value("--colour-mixing", "linear_lab");
  const double exponent = args.number("--colour-exponent", 1.0, 1e-3, 100.0);
  const double depth = args.number("--depth", 20.0, 1e-3, 1000.0);
  const auto geometry = args.value("--geometry");
  const auto agitator_stl = args.value("--agitator-stl");
  const auto export_agitator = args.value("--export-agitator");
  const auto measured_file = args.value("--measured");
  const double dt_fraction = args.number("--dt-fraction", 0.0, 0.0, 0.3);
  // The second powder follows its flag as a positional argument.
  const auto second = args.positional(0);
  args.finish();

  if (powders.has_value() == materials.has_value())
    throw InputError(std::string("give exactly one of --powders A.json B.json or --materials "
                                 "NAME_A NAME_B; usage: ") +
                     kUsage);
  if (!second)
    throw InputError(std::string(powders ? "--powders" : "--materials") +
                     " needs two powders; usage: " + kUsage);
  if (!std::isfinite(rpm) || !(rpm > 0.0) || rpm > 300.0)
    throw InputError("option --rpm: " + fmt_g(rpm, 6) + " is outside (0, 300] rev/min");
  experiments::mixer_preset(fidelity); // unknown preset: exit 2 before anything else

  const bool files = powders.has_value();
  experiments::MixerPowder a = load_powder(files ? *powders : *materials, files);
  experiments::MixerPowder b = load_powder(*second, files);
  if (masses) {
    const std::vector<double> g = parse_list("--masses", *masses, 1e-3, 1e5, "a mass in g");
    if (g.size() != 2) throw InputError("option --masses: expected two masses G_A,G_B in g");
    a.mass = g[0] * 1e-3;
    b.mass = g[1] * 1e-3;
  }
  if (colour_a) {
    a.colour = parse_colour("--colour-a", *colour_a);
    a.colour_source = "--colour-a";
  }
  if (colour_b) {
    b.colour = parse_colour("--colour-b", *colour_b);
    b.colour_source = "--colour-b";
  }
  for (const experiments::MixerPowder* p : {&a, &b})
    if (p->colour_source.empty())
      throw InputError("no colour for powder " + p->name +
                       ": its material file has no facts.colour_cielab or known facts.colour; "
                       "give --colour-" +
                       (p == &a ? "a" : "b") + " L,a,b");

  experiments::MixerOptions o;
  o.preset = fidelity;
  o.rpm = rpm;
  if (stops) o.stops = parse_list("--stops", *stops, 1e-6, 3600.0, "a mixing time in s");
  o.seed = static_cast<std::uint64_t>(seed);
  o.threads = static_cast<int>(threads);
  o.cross_rule = experiments::parse_cross_rule(cross);
  o.colour_mixing = experiments::parse_colour_mixing(mixing);
  o.colour_exponent = exponent;
  o.surface_depth = depth * 1e-3;
  o.scoop.depth = depth * 1e-3;
  o.time_step_fraction = dt_fraction;
  if (geometry) {
    const nlohmann::json j = JsonNode::load_file(*geometry);
    o.geometry = experiments::mixer_geometry_from_json(JsonNode(j, *geometry));
  }
  if (agitator_stl) o.agitator_stl = *agitator_stl;
  if (vtk) o.vtk_dir = out + "/vtk";
  std::vector<experiments::MeasuredRsd> measured;
  if (measured_file) measured = experiments::read_measured_rsd(*measured_file);

  // Everything is checked before anything is simulated (rescaled as run_mixer will).
  const experiments::MixerPreset& pre = experiments::mixer_preset(o.preset);
  experiments::MixerPowder sa = a, sb = b;
  std::string wa, wb;
  sa.parameters = experiments::rescaled_to_mixer(a.parameters, pre, &wa);
  sb.parameters = experiments::rescaled_to_mixer(b.parameters, pre, &wb);
  experiments::validate(o, sa, sb);
  for (const std::string* w : {&wa, &wb})
    if (!w->empty()) std::fprintf(stderr, "demcal simulate mixer: warning: %s\n", w->c_str());
  if (export_agitator) {
    engine::write_stl_binary(experiments::make_mixer_agitator(o.geometry), *export_agitator);
    std::printf("agitator written to %s\n", export_agitator->c_str());
  }
  std::printf("powder A %s (%s g, colour L*a*b* %s %s %s from %s)\n", a.name.c_str(),
              fmt_g(a.mass * 1e3, 5).c_str(), fmt_g(a.colour.L, 4).c_str(),
              fmt_g(a.colour.a, 4).c_str(), fmt_g(a.colour.b, 4).c_str(), a.colour_source.c_str());
  std::printf("powder B %s (%s g, colour L*a*b* %s %s %s from %s)\n", b.name.c_str(),
              fmt_g(b.mass * 1e3, 5).c_str(), fmt_g(b.colour.L, 4).c_str(),
              fmt_g(b.colour.a, 4).c_str(), fmt_g(b.colour.b, 4).c_str(), b.colour_source.c_str());

  MixerProgressLine progress;
  const experiments::MixerResult r = experiments::run_mixer(o, a, b, std::ref(progress));
  experiments::write_mixer_outputs(r, o, a, b, out, measured);
  for (const experiments::MixerPhase& ph : r.phases)
    std::printf("  %-10s %9s s simulated %9s s wall  %s\n", ph.name.c_str(),
                fmt_g(ph.sim_time, 4).c_str(), fmt_g(ph.wall_time, 4).c_str(), ph.detail.c_str());
  for (const std::string& w : r.warnings)
    if (w != wa && w != wb) std::fprintf(stderr, "demcal simulate mixer: warning: %s\n", w.c_str());
  std::printf("fill: %ld + %ld pairs (%s g + %s g), fill level %s %%; time step %s s, %ld steps, "
              "%s s wall\n",
              r.particles_a, r.particles_b, fmt_g(r.mass_a * 1e3, 5).c_str(),
              fmt_g(r.mass_b * 1e3, 5).c_str(), fmt_g(r.fill_level_percent, 3).c_str(),
              fmt_g(r.dt, 4).c_str(), r.steps, fmt_g(r.wall_time, 4).c_str());
  if (!r.ok) {
    std::fprintf(stderr, "demcal simulate mixer: run failed: %s\n", r.reason.c_str());
    return 1;
  }
  std::printf("%8s %10s %11s %10s\n", "t_s", "rsd_whole", "rsd_central", "rsd_chroma");
  for (const experiments::MixerStop& s : r.stops)
    std::printf("%8s %10s %11s %10s\n", fmt_g(s.t_s, 4).c_str(), fmt_g(s.whole.rsd, 4).c_str(),
                fmt_g(s.central.rsd, 4).c_str(), fmt_g(s.rsd_chroma, 4).c_str());
  std::printf("outputs in %s/ (rsd.csv, samples.csv, axial_profile.csv, kinetic_pressure.csv, "
              "summary.json, SVG plots%s)\n",
              out.c_str(), vtk ? ", vtk/" : "");
  return 0;
}

} // namespace demcal::cli
#endif
