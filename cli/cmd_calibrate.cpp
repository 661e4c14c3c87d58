// demcal calibrate --material NAME [--data FILE|DIR] [--design pb12|pb20|bbd|ccd|lhs:N]
//   [--surrogate linear|interaction|quadratic] [--optimizer cobyla|bobyqa|slsqp|direct|ipopt]
//   [--fidelity quick] [--jobs N] [--executor local|mpi] [--db FILE] [--refine K] [--tolerance 3]
//   [--out DIR] [--stroke MM]
// Calibrates a material's DEM parameters against its FT4 measurements: the campaign of
// experiments/ft4_calibration.hpp run by the calibration loop (parsing, wiring, printing only).
#ifdef DEMCAL_HAVE_EXPERIMENTS
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "commands.hpp"
#include "demcal/calibration/compare.hpp"
#include "demcal/calibration/config.hpp"
#include "demcal/calibration/report.hpp"
#include "demcal/db/store.hpp"
#include "demcal/experiments/ft4_calibration.hpp"
#include "demcal/experiments/ft4_simulator.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/json_input.hpp"
#include "execution.hpp"
#include "progress.hpp"
#include "registry.hpp"

namespace demcal::cli {

namespace {

// The command table's usage (commands.cpp), the one `demcal calibrate --help` prints.
const std::string kUsage = usage_line("calibrate");

} // namespace

int cmd_calibrate(Args& args) {
  const auto material = args.value("--material");
  const auto data = args.value("--data");
  experiments::CalibrateSettings s;
  s.design = args.value("--design", s.design);
  s.surrogate = args.value("--surrogate", s.surrogate);
  s.optimizer = args.value("--optimizer", s.optimizer);
  s.fidelity = args.value("--fidelity", s.fidelity);
  const ExecutionArgs exec_args = read_execution_args(args);
  const std::string db_path = args.value("--db", db::kDefaultStorePath);
  s.refine = static_cast<int>(args.integer("--refine", s.refine, 0, 50));
  s.tolerance_percent = args.number("--tolerance", s.tolerance_percent, 1e-6, 100.0);
  s.seed = args.integer("--seed", s.seed, 0, (1LL << 62));
  s.bulk_density_target = !args.flag("--no-bulk-density");
  // A shorter stroke is for quick looks and tests on targets measured at that stroke (E_T of
  // another stroke is another quantity).
  s.stroke_mm = args.number("--stroke", s.stroke_mm, 1.0, 80.0);
  s.replicates = static_cast<int>(args.integer("--replicates", s.replicates, 1, 100));
  s.verify_replicates = static_cast<int>(args.integer("--verify-replicates", 0, 1, 100));
  const bool json = args.flag("--json");
  const auto out_opt = args.value("--out");
  args.finish();
  if (!material) throw InputError(std::string("calibrate needs --material NAME; usage: ") + kUsage);
  experiments::ft4_preset(s.fidelity);

  // Under MPI every rank gets here and reads the same inputs; only rank 0 goes past serve().
  Execution exec(exec_args, "demcal calibrate");
  // 1. The target and where it comes from.
  const experiments::MaterialFile m = experiments::load_material(*material);
  const experiments::Ft4Measurements meas = experiments::calibration_targets(m, data);
  if (exec.primary()) {
    std::printf("calibrating %s at the %s preset\n", m.name.c_str(), s.fidelity.c_str());
    for (const std::string& line : experiments::provenance(m, meas))
      std::printf("  %s\n", line.c_str());
  }

  // 2.-7. The campaign: plan, evaluate (cached in the store), fit, optimise, verify, refine.
  const nlohmann::json doc = experiments::ft4_campaign_document(m, meas, s);
  const calibration::SimulatorRegistry registry = simulator_registry();
  auto printer = std::make_shared<CampaignProgressPrinter>("demcal calibrate");
  const calibration::ProgressCallback progress = [printer](const calibration::Progress& p) {
    (*printer)(p);
  };
  auto prepare = [&] {
    return prepare_campaign(doc, "calibrate " + m.name, registry, exec.jobs(),
                            exec.primary() ? progress : calibration::ProgressCallback{});
  };
  if (!exec.primary()) return exec.serve(prepare);
  const PreparedCampaign prepared = exec.finish(prepare(), progress);
  const calibration::CampaignFile& file = *prepared.file;
  std::printf("plan: %s design, %zu runs, %s surrogate, %s optimiser\n", s.design.c_str(),
              prepared.campaign->initial_runs(), s.surrogate.c_str(), s.optimizer.c_str());
  std::printf("%s\n", exec.describe(prepared).c_str());
  std::fflush(stdout);
  db::Store store(db_path);
  const calibration::Summary sum = prepared.campaign->run(store);
  printer->end_bar();

  // 8. The calibrated parameter set, tagged with its preset, for simulate ft4 and the mixer.
  const std::string out = out_opt ? *out_opt : "out/calibrate-" + m.name + "-" + s.fidelity;
  std::filesystem::create_directories(out);
  const auto error = sum.verified_error();
  if (const calibration::Round* best = sum.best_round()) {
    const auto& sim = dynamic_cast<const experiments::Ft4Simulator&>(*file.simulator);
    experiments::Ft4Parameters p = sim.parameters_for(best->optimum);
    p.material = m.name;
    p.preset = s.fidelity;
    p.source = "demcal calibrate, campaign " + sum.name + " in " + store.path() +
               ", verified error " + fmt_f(100.0 * error.value_or(0.0), 2) + " %";
    experiments::save_parameters(p, out + "/parameters.json");
  }

  // The report: summary, provenance, surrogate diagnostics, parity plot (seed Fig. 8) and the
  // measured against the calibrated E_c(z) where the data has a curve (Figs. 9-10).
  calibration::ReportInput rin;
  rin.title =
      "Calibration of " + m.name + " on the FT4 Basic Flow Energy test (" + s.fidelity + " preset)";
  rin.summary = sum;
  rin.targets = file.options.targets;
  calibration::describe_campaign(rin, file.options, *file.simulator);
  rin.provenance = experiments::provenance(m, meas);
  rin.comparisons = calibration::compare_campaign(store, sum.campaign).responses;
  if (!meas.Ec.empty()) {
    calibration::ReportCurve c;
    c.x_label = "blade depth below the bed surface [mm]";
    c.y_label = "E_c [mJ]";
    c.measured = meas.Ec;
    if (const calibration::Round* best = sum.best_round(); best && !best->verification_runs.empty())
      for (const db::Response& r : store.responses(best->verification_runs.front()))
        if (r.name == "E_c" && r.is_curve())
          for (const auto& pt : r.curve)
            c.calibrated.emplace_back(pt.at(0).get<double>(), pt.at(1).get<double>());
    rin.curve = std::move(c);
  }
  if (sum.best_round()) rin.parameter_file = out + "/parameters.json";
  rin.command_line = "demcal calibrate --material " + m.name + (data ? " --data " + *data : "") +
                     " --design " + s.design + " --surrogate " + s.surrogate + " --optimizer " +
                     s.optimizer + " --fidelity " + s.fidelity + " --refine " +
                     std::to_string(s.refine) + " --tolerance " + fmt_g(s.tolerance_percent, 6) +
                     " --db " + store.path();
  // The options that enter the campaign's identity, where they differ from their defaults, so
  // that the command reproduces this campaign and not another.
  const experiments::CalibrateSettings defaults;
  if (s.seed != defaults.seed) rin.command_line += " --seed " + std::to_string(s.seed);
  if (!s.bulk_density_target) rin.command_line += " --no-bulk-density";
  if (s.stroke_mm != defaults.stroke_mm) rin.command_line += " --stroke " + fmt_g(s.stroke_mm, 6);
  if (s.replicates != defaults.replicates)
    rin.command_line += " --replicates " + std::to_string(s.replicates);
  if (s.verify_replicates != defaults.verify_replicates)
    rin.command_line += " --verify-replicates " + std::to_string(s.verify_replicates);
  calibration::write_calibration_report(out, rin);

  if (json) {
    nlohmann::json j = sum.to_json();
    j["tolerance"] = file.options.tolerance;
    j["store"] = store.path();
    j["out"] = out;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s", sum.report(file.options.targets).c_str());
    std::printf("calibrated parameters: %s/parameters.json, report: %s/report.md\n", out.c_str(),
                out.c_str());
    if (error)
      std::printf("verified error: %s %%\n", fmt_f(100.0 * *error, 2).c_str());
    else
      std::printf("verified error: none (no verification run succeeded)\n");
  }
  return sum.within_tolerance() ? 0 : 1;
}

} // namespace demcal::cli
#endif
