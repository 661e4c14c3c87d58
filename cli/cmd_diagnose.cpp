// demcal diagnose --data FILE|DIR [--material M | --calibration ID] [--parameters M=FILE]
//   [--holdout SPEC] [--fidelity F] [--jobs N] [--db FILE] [--out DIR] [--replicas N]
//   [--input-samples N] [--u-num F]: where the sim-to-real gap lies (diagnosis/diagnose.hpp,
//   docs/diagnosis.md). Parsing, wiring and printing only.
#if defined(DEMCAL_HAVE_EXPERIMENTS) && defined(DEMCAL_HAVE_DIAGNOSIS)
#include <cstdio>
#include <string>

#include "commands.hpp"
#include "demcal/db/store.hpp"
#include "demcal/diagnosis/diagnose.hpp"
#include "demcal/util/error.hpp"
#include "registry.hpp"

namespace demcal::cli {

namespace {

const char* kUsage =
    "diagnose --data FILE|DIR [--material M | --calibration ID] [--parameters M=FILE,...] "
    "[--holdout SPEC] [--fidelity quick] [--jobs N] [--db FILE] [--out DIR] [--replicas N] "
    "[--input-samples N] [--u-num FRACTION] [--stroke MM]";

} // namespace

int cmd_diagnose(Args& args) {
  diagnosis::DiagnoseOptions o;
  const auto data = args.value("--data");
  const auto material = args.value("--material");
  const long long calibration = args.integer("--calibration", -1, 1, (1LL << 62));
  const auto parameters = args.value("--parameters");
  o.holdout = args.value("--holdout", "");
  o.fidelity = args.value("--fidelity", o.fidelity);
  o.jobs = static_cast<int>(args.integer("--jobs", 1, 1, 1024));
  o.db = args.value("--db", db::kDefaultStorePath);
  o.out = args.value("--out", "diagnosis");
  o.replicas = static_cast<int>(args.integer("--replicas", o.replicas, 1, 50));
  o.input_samples = static_cast<int>(args.integer("--input-samples", o.input_samples, 0, 50));
  const auto u_num = args.value("--u-num");
  const auto stroke = args.value("--stroke");
  args.finish();
  if (!data) throw InputError(std::string("diagnose needs --data FILE|DIR; usage: ") + kUsage);
  o.data = *data;
  if (material) o.materials = {*material};
  if (calibration >= 0) {
    if (material && calibration < 0) throw InputError("--calibration needs an id");
    o.calibration = calibration;
  }
  if (parameters) {
    std::string list = *parameters;
    std::size_t pos = 0;
    while (pos <= list.size()) {
      const std::size_t comma = std::min(list.find(',', pos), list.size());
      const std::string item = list.substr(pos, comma - pos);
      const std::size_t eq = item.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
        throw InputError("option --parameters: \"" + item + "\" is not MATERIAL=FILE");
      o.parameter_files[item.substr(0, eq)] = item.substr(eq + 1);
      pos = comma + 1;
    }
  }
  if (u_num) {
    try {
      o.u_num = std::stod(*u_num);
    } catch (const std::exception&) {
      throw InputError("option --u-num: \"" + *u_num + "\" is not a number");
    }
    if (!(o.u_num >= 0.0 && o.u_num <= 1.0))
      throw InputError("option --u-num: " + *u_num + " is outside [0, 1] (a fraction)");
  }
  if (stroke) {
    try {
      o.stroke_mm = std::stod(*stroke);
    } catch (const std::exception&) {
      throw InputError("option --stroke: \"" + *stroke + "\" is not a number of mm");
    }
  }
  // Everything checkable is checked before the first simulation (exit status 2).
  diagnosis::validate(o);
  const diagnosis::DiagnoseResult r =
      diagnosis::diagnose(o, simulator_registry(), [](const diagnosis::DiagnoseProgress& p) {
        std::fprintf(stderr, "demcal diagnose: %s\n", p.message.c_str());
        std::fflush(stderr);
      });
  for (const std::string& line : r.summary)
    std::printf("%s\n", line.c_str());
  std::printf("outputs in %s/ (diagnosis.json, report.md, SVG plots)\n", o.out.c_str());
  return 0;
}

} // namespace demcal::cli
#endif
