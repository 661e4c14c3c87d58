#include "commands.hpp"

namespace demcal::cli {

namespace {
const Command kCommands[] = {
    {"simulate",
     "run a DEM scenario: simulate --scenario FILE.json --out DIR; the FT4 test: simulate ft4 "
     "--material NAME|--params FILE [--tip-speed MM_S] [--fidelity quick] [--seed N] [--out DIR]; "
     "the paddle mixer: simulate mixer --materials A B|"
     "--powders A.json B.json [--rpm N] [--stops t1,t2,...] [--fidelity quick] [--out DIR]",
     cmd_simulate},
#ifdef DEMCAL_HAVE_EXPERIMENTS
    {"calibrate",
     "calibrate a material against its FT4 data: calibrate --material NAME [--data FILE|DIR] "
     "[--design pb12] [--surrogate linear] [--fidelity quick] [--jobs N] [--db FILE]",
     cmd_calibrate},
    {"import",
     "measured data from CSV: import ft4 --csv FILE --material NAME [--columns MAP] [--out FILE]; "
     "import mixing --csv FILE --experiment FILE|NAME [--out FILE]",
     cmd_import},
    {"export",
     "measured data to CSV: export ft4 --material NAME [--data FILE|DIR] [--out FILE.csv]; "
     "export mixing --experiment FILE|NAME [--out FILE.csv]",
     cmd_export},
    {"synth",
     "synthetic lab data from a truth model: synth --truth TRUTH.json --out DATASET.json|DIR "
     "[--fidelity F] [--seed N] [--threads N] [--jobs N] [--executor local|mpi] [--db FILE]",
     cmd_synth},
    {"effects", "list the effect library (unmodelled effects): effects [--markdown]", cmd_effects},
#endif
#if defined(DEMCAL_HAVE_EXPERIMENTS) && defined(DEMCAL_HAVE_DIAGNOSIS)
    {"diagnose",
     "where the sim-to-real gap lies: diagnose --data FILE|DIR [--material M | --calibration ID] "
     "[--holdout SPEC] [--fidelity quick] [--jobs N] [--executor local|mpi] [--db FILE] "
     "[--out DIR] [--candidates EFFECT,...|none] [--test-split SPEC] [--effects FILE]",
     cmd_diagnose},
#endif
    {"design", "print a DOE plan: design --design KIND --factors FILE.json", cmd_design},
    {"runs", "list, show or export stored runs: runs list|show ID|export [--db FILE]", cmd_runs},
    {"campaigns",
     "list, show or run campaigns: campaigns list|show ID|run --config FILE [--jobs N] [--db FILE]",
     cmd_campaigns},
    {"compare",
     "a campaign's surrogate against its simulations: compare [--campaign ID] [--validate N] "
     "[--db FILE] [--json] [--out DIR]",
     cmd_compare},
};
} // namespace

std::span<const Command> commands() {
  return kCommands;
}

} // namespace demcal::cli
