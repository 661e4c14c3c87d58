// demcal simulate ft4 --params FILE.json | --material NAME [--tip-speed 100] [--fidelity quick]
//   [--seed N] [--out DIR] [--vtk] ...: the FT4 Basic Flow Energy test (experiments/ft4.hpp,
//   docs/ft4.md). Parses, wires and prints only.
#ifdef DEMCAL_HAVE_EXPERIMENTS
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "demcal/engine/mesh.hpp"
#include "demcal/experiments/ft4.hpp"
#include "demcal/experiments/materials.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"
#include "progress.hpp"

namespace demcal::cli {

namespace {

// The command table's usage (commands.cpp), the one `demcal simulate --help` prints.
const std::string kUsage = usage_line("simulate");

/// On a terminal: one bar redrawn in place with the phase and an ETA for the phase; otherwise one
/// plain line per phase.
class Ft4Progress {
public:
  Ft4Progress() : tty_(::isatty(STDERR_FILENO) == 1) {}
  ~Ft4Progress() { end(); }
  Ft4Progress(const Ft4Progress&) = delete;
  Ft4Progress& operator=(const Ft4Progress&) = delete;

  void operator()(const experiments::Ft4Progress& p) {
    if (p.phase != phase_) {
      end();
      phase_ = p.phase;
      phase_start_ = p.wall_time;
      if (!tty_) {
        std::fprintf(stderr, "demcal simulate ft4: %s (t = %s s simulated, %s elapsed)\n",
                     p.phase.c_str(), fmt_g(p.sim_time, 4).c_str(),
                     clock_text(p.wall_time).c_str());
        std::fflush(stderr);
      }
    }
    if (!tty_) return;
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(p.phase_fraction * kWidth);
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.append(static_cast<std::size_t>(kWidth - filled), '-');
    const double in_phase = p.wall_time - phase_start_;
    std::string eta =
        p.phase_fraction > 0.01
            ? "ETA " + clock_text(in_phase * (1.0 - p.phase_fraction) / p.phase_fraction)
            : "";
    std::fprintf(stderr, "\r%-20s [%s] %3d%% %s, %s elapsed\033[K", p.phase.c_str(), bar.c_str(),
                 static_cast<int>(100.0 * p.phase_fraction), eta.c_str(),
                 clock_text(p.wall_time).c_str());
    std::fflush(stderr);
    open_ = true;
  }

private:
  void end() {
    if (open_) std::fprintf(stderr, "\n");
    open_ = false;
  }
  bool tty_;
  bool open_ = false;
  std::string phase_;
  double phase_start_ = 0.0;
};

std::vector<double> parse_sequence(const std::string& text) {
  if (text == "paper") return experiments::paper_sequence();
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !(v > 0.0) || v > 1000.0)
      throw InputError("option --sequence: \"" + item +
                       "\" is not a tip speed in (0, 1000] mm/s (or give \"paper\")");
    out.push_back(v * 1e-3);
  }
  if (out.empty()) throw InputError("option --sequence: no tip speed given");
  return out;
}

} // namespace

int cmd_simulate_ft4(Args& args) {
  const auto material = args.value("--material");
  const auto params_file = args.value("--params");
  const double tip_speed = args.number("--tip-speed", 100.0, -1e300, 1e300);
  const std::string fidelity = args.value("--fidelity", "quick");
  const auto seed = args.integer("--seed", 1, 0, (1LL << 62));
  const std::string out = args.value("--out", "out/ft4");
  const bool vtk = args.flag("--vtk");
  const auto threads = args.integer("--threads", 0, 0, 1024);
  const bool conditioning = args.flag("--conditioning");
  const auto sequence = args.value("--sequence");
  const std::string split = args.value("--split", "");
  const auto fill = args.integer("--fill", 0, 1, 100'000'000);
  const auto blade_json = args.value("--blade");
  const auto blade_stl = args.value("--blade-stl");
  const auto export_blade = args.value("--export-blade");
  const double dt_fraction = args.number("--dt-fraction", 0.0, 0.0, 0.3);
  const double stroke_mm = args.number("--stroke", 70.0, 1.0, 80.0);
  args.finish();

  if (material.has_value() == params_file.has_value())
    throw InputError(std::string("give exactly one of --material NAME or --params FILE.json; "
                                 "usage: ") +
                     kUsage);
  if (!(tip_speed > 0.0) || tip_speed > 1000.0)
    throw InputError("option --tip-speed: " + fmt_g(tip_speed, 6) +
                     " mm/s is outside (0, 1000] mm/s");

  experiments::Ft4Parameters params;
  if (material) {
    const experiments::MaterialFile m = experiments::load_material(*material);
    params = m.defaults;
    std::printf("material %s: default parameter set (%s), from %s\n", m.name.c_str(),
                m.defaults.source.c_str(), m.file.c_str());
  } else {
    params = experiments::load_parameters(*params_file);
    std::printf("parameters from %s%s\n", params_file->c_str(),
                params.source.empty() ? "" : (" (" + params.source + ")").c_str());
  }

  experiments::Ft4Options o;
  o.preset = fidelity;
  experiments::ft4_preset(fidelity); // unknown preset: exit 2 before anything else
  o.tip_speed = tip_speed * 1e-3;
  o.seed = static_cast<std::uint64_t>(seed);
  o.threads = static_cast<int>(threads);
  o.conditioning = conditioning;
  if (sequence) o.sequence = parse_sequence(*sequence);
  o.split = split;
  o.fill_pairs = fill;
  o.time_step_fraction = dt_fraction;
  o.stroke = stroke_mm * 1e-3;
  if (blade_json) {
    const nlohmann::json j = JsonNode::load_file(*blade_json);
    o.blade = experiments::blade_from_json(JsonNode(j, *blade_json));
  }
  if (blade_stl) o.blade_stl = *blade_stl;
  if (vtk) o.vtk_dir = out + "/vtk";
  if (export_blade) {
    experiments::validate(o.blade);
    engine::write_stl_binary(experiments::make_ft4_blade(o.blade), *export_blade);
    std::printf("blade written to %s\n", export_blade->c_str());
  }

  std::string warning;
  const experiments::Ft4Parameters scaled =
      experiments::rescaled(params, experiments::ft4_preset(o.preset), &warning);
  if (!warning.empty()) std::fprintf(stderr, "demcal simulate ft4: warning: %s\n", warning.c_str());
  experiments::validate(o, scaled);

  Ft4Progress progress;
  const experiments::Ft4Result r = experiments::run_ft4(o, params, std::ref(progress));
  experiments::write_ft4_outputs(r, o, out);
  for (const experiments::Ft4Phase& ph : r.phases)
    std::printf("  %-20s %9s s simulated %9s s wall  %s\n", ph.name.c_str(),
                fmt_g(ph.sim_time, 4).c_str(), fmt_g(ph.wall_time, 4).c_str(), ph.detail.c_str());
  std::printf("bed: %ld particles, %s g, bulk density %s kg/m^3; time step %s s (%s T_R), %ld "
              "steps, %s s wall\n",
              r.bed_particles, fmt_g(r.bed_mass_kg * 1e3, 5).c_str(),
              fmt_g(r.bulk_density, 5).c_str(), fmt_g(r.dt, 4).c_str(),
              fmt_g(r.rayleigh_time > 0 ? r.dt / r.rayleigh_time : 0.0, 3).c_str(), r.steps,
              fmt_g(r.wall_time, 4).c_str());
  if (!r.ok) {
    std::fprintf(stderr, "demcal simulate ft4: run failed: %s\n", r.reason.c_str());
    return 1;
  }
  for (const experiments::Ft4Test& t : r.tests)
    std::printf("test at %s mm/s: E_T = %s mJ (tare %s N, blade axial work %s mJ)\n",
                fmt_g(t.tip_speed * 1e3, 4).c_str(), fmt_g(t.E_T_mJ, 5).c_str(),
                fmt_g(t.tare_N, 4).c_str(), fmt_g(t.blade_work_mJ, 4).c_str());
  std::printf("E_T = %s mJ, bulk density = %s kg/m^3\n", fmt_g(r.tests.back().E_T_mJ, 5).c_str(),
              fmt_g(r.bulk_density, 5).c_str());
  std::printf("outputs in %s/ (curve.csv, summary.json%s)\n", out.c_str(), vtk ? ", vtk/" : "");
  return 0;
}

} // namespace demcal::cli
#endif
