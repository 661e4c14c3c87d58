#include "commands.hpp"

namespace demcal::cli {

namespace {
const Command kCommands[] = {
    {"simulate",
     "run a DEM scenario, the FT4 test or the paddle mixer: simulate --scenario FILE.json --out "
     "DIR; the FT4 test: simulate ft4 "
     "--material NAME|--params FILE [--tip-speed MM_S] [--fidelity quick] [--seed N] [--out DIR]; "
     "the paddle mixer: simulate mixer --materials A B|"
     "--powders A.json B.json [--rpm N] [--stops t1,t2,...] [--fidelity quick] [--out DIR]",
     "demcal simulate --scenario FILE.json --out DIR [--threads N] [--vtk] [--restart FILE]\n"
     "demcal simulate ft4 --material NAME|--params FILE.json [--tip-speed 100] [--fidelity quick]\n"
     "                    [--seed 1] [--out DIR] [--vtk] [--threads N] [--conditioning]\n"
     "                    [--sequence paper|V1,V2,...] [--split delete|sweep] [--fill N]\n"
     "                    [--blade FILE.json | --blade-stl FILE.stl] [--export-blade FILE.stl]\n"
     "                    [--dt-fraction F] [--stroke MM]\n"
     "demcal simulate mixer --materials A B|--powders A.json B.json [--rpm 40] [--stops 1,2,4,6]\n"
     "                      [--fidelity quick] [--seed 1] [--out DIR] [--vtk] [--masses G_A,G_B]\n"
     "                      [--colour-a L,a,b] [--colour-b L,a,b]\n"
     "                      [--cross-rule average|geometric|first|second]\n"
     "                      [--colour-mixing linear_lab|linear_xyz|power] [--colour-exponent X]\n"
     "                      [--depth MM] [--geometry FILE.json] [--agitator-stl FILE.stl]\n"
     "                      [--export-agitator FILE.stl] [--measured FILE.csv] [--threads N]\n"
     "                      [--dt-fraction F]",
     "docs/scenario.md, docs/ft4.md, docs/mixer.md", cmd_simulate},
#ifdef DEMCAL_HAVE_EXPERIMENTS
    {"calibrate",
     "calibrate a material against its FT4 data: calibrate --material NAME [--data FILE|DIR] "
     "[--design pb12] [--surrogate linear] [--fidelity quick] [--jobs N] [--db FILE]",
     "demcal calibrate --material NAME [--data FILE|DIR] [--design pb12|pb20|bbd|ccd|lhs:N]\n"
     "                 [--surrogate linear|interaction|quadratic]\n"
     "                 [--optimizer cobyla|bobyqa|slsqp|direct|ipopt] [--fidelity quick]\n"
     "                 [--jobs N] [--executor local|mpi] [--db FILE] [--refine 3] [--tolerance 3]\n"
     "                 [--out DIR] [--seed N] [--no-bulk-density] [--stroke MM] [--replicates 1]\n"
     "                 [--verify-replicates N] [--json]",
     "docs/calibrate.md", cmd_calibrate},
    {"import",
     "measured data from CSV: import ft4 --csv FILE --material NAME [--columns MAP] [--out FILE]; "
     "import mixing --csv FILE --experiment FILE|NAME [--out FILE]",
     "demcal import ft4 --csv FILE --material NAME [--columns MAP] [--source TEXT] [--out "
     "FILE.json]\n"
     "demcal import mixing --csv FILE --experiment FILE|NAME [--columns MAP] [--source TEXT]\n"
     "                     [--out FILE.json]",
     "docs/datasets.md", cmd_import},
    {"export",
     "measured data to CSV: export ft4 --material NAME [--data FILE|DIR] [--out FILE.csv]; "
     "export mixing --experiment FILE|NAME [--out FILE.csv]",
     "demcal export ft4 --material NAME [--data FILE|DIR] [--out FILE.csv]\n"
     "demcal export mixing --experiment FILE|NAME [--data FILE|DIR] [--out FILE.csv]",
     "docs/datasets.md", cmd_export},
    {"synth",
     "synthetic lab data from a truth model: synth --truth TRUTH.json --out DATASET.json|DIR "
     "[--fidelity F] [--seed N] [--threads N] [--jobs N] [--executor local|mpi] [--db FILE]",
     "demcal synth --truth TRUTH.json --out DATASET.json|DIR [--fidelity F] [--seed N] [--threads "
     "N]\n"
     "             [--jobs N] [--executor local|mpi] [--db FILE] [--source TEXT] [--update DIR]",
     "docs/truth.md", cmd_synth},
    {"effects", "list the effect library (unmodelled effects): effects [--markdown]",
     "demcal effects [--markdown]", "docs/effects.md", cmd_effects},
#endif
#if defined(DEMCAL_HAVE_EXPERIMENTS) && defined(DEMCAL_HAVE_DIAGNOSIS)
    {"diagnose",
     "where the sim-to-real gap lies: diagnose --data FILE|DIR [--material M | --calibration "
     "ID[,ID...]] "
     "[--holdout SPEC] [--fidelity quick] [--jobs N] [--executor local|mpi] [--db FILE] "
     "[--out DIR] [--candidates EFFECT,...|none] [--test-split SPEC] [--effects FILE]",
     "demcal diagnose --data FILE|DIR [--material M | --calibration ID[,ID...]]\n"
     "                [--parameters M=FILE,...]\n"
     "                [--holdout SPEC] [--fidelity quick] [--jobs N] [--executor local|mpi]\n"
     "                [--db FILE] [--out DIR] [--replicas N] [--input-samples N]\n"
     "                [--u-num FRACTION] [--stroke MM] [--candidates EFFECT,...|none]\n"
     "                [--test-split SPEC] [--no-base-refit] [--screen N]\n"
     "                [--search-replicas N] [--effects FILE]",
     "docs/diagnosis.md", cmd_diagnose},
#endif
    {"design", "print a DOE plan: design --design KIND --factors FILE.json",
     "demcal design --design pb12|pb20|pb24|bbd|ccd|ff|lhs:N --factors FILE.json\n"
     "              [--ccd rotatable|face|inscribed] [--center N] [--replicates N]\n"
     "              [--randomize] [--seed N] [--coded] [--csv | --json]",
     "docs/design.md", cmd_design},
    {"runs", "list, show or export stored runs: runs list|show ID|export [--db FILE]",
     "demcal runs list [--material M] [--campaign C] [--status S] [--json|--csv] [--db FILE]\n"
     "demcal runs show ID [--json] [--db FILE]\n"
     "demcal runs export [--material M] [--campaign C] [--status S] [--json|--csv] [--db FILE]",
     "docs/store.md", cmd_runs},
    {"campaigns",
     "list, show or run campaigns: campaigns list|show ID|run --config FILE [--jobs N] [--db FILE]",
     "demcal campaigns list [--json] [--db FILE]\n"
     "demcal campaigns show ID [--json] [--db FILE]\n"
     "demcal campaigns run --config FILE.json [--db FILE] [--jobs N] [--executor local|mpi] "
     "[--json]",
     "docs/calibration.md, docs/store.md", cmd_campaigns},
    {"compare",
     "a campaign's surrogate against its simulations: compare [--campaign ID] [--validate N] "
     "[--db FILE] [--json] [--out DIR]",
     "demcal compare [--campaign NAME|ID] [--round R] [--validate N] [--seed S] [--jobs N]\n"
     "               [--db FILE] [--json] [--out DIR]",
     "docs/calibration.md", cmd_compare},
};
} // namespace

std::span<const Command> commands() {
  return kCommands;
}

std::string usage_line(const std::string& name) {
  for (const Command& c : kCommands) {
    if (name != c.name) continue;
    std::string out;
    bool folding = false;
    for (const char* p = c.usage; *p; ++p) {
      if (*p == '\n') {
        folding = true;
      } else if (folding && *p == ' ') {
        continue;
      } else {
        if (folding) out += ' ';
        folding = false;
        out += *p;
      }
    }
    return out;
  }
  return {};
}

} // namespace demcal::cli
