#pragma once
// The registration table of demcal subcommands (one entry per command, LAMMPS-style).
#include <span>
#include <string>

#include "args.hpp"

namespace demcal::cli {

struct Command {
  const char* name;
  const char* summary;    // one line of `demcal --help`
  const char* usage;      // `demcal NAME --help`: every form and option of the command
  const char* docs;       // the user documentation that explains the options, defaults and output
  int (*run)(Args& args); // returns the exit status; throws InputError for bad input (exit 2)
};

std::span<const Command> commands();
/// The usage of command `name` on one line, as error messages quote it: the table's multi-line
/// usage with each line break and its indentation folded to a space. Empty for an unknown name.
std::string usage_line(const std::string& name);

int cmd_simulate(Args& args);
int cmd_design(Args& args);
/// `simulate ft4`: the FT4 Basic Flow Energy test (cmd_simulate_ft4.cpp).
int cmd_simulate_ft4(Args& args);
/// `simulate mixer`: the MLH12 paddle mixer (cmd_simulate_mixer.cpp).
int cmd_simulate_mixer(Args& args);
/// `calibrate --material NAME`: the FT4 calibration of a material (cmd_calibrate.cpp).
int cmd_calibrate(Args& args);
/// `import ft4|mixing`: measured data from CSV into dataset files (cmd_import.cpp).
int cmd_import(Args& args);
/// `export ft4|mixing`: dataset files to the CSV `import` reads (cmd_import.cpp).
int cmd_export(Args& args);
/// `synth`: the truth generator (cmd_synth.cpp).
int cmd_synth(Args& args);
/// `effects`: the effect library (cmd_synth.cpp).
int cmd_effects(Args& args);
/// `diagnose`: the sim-to-real gap (cmd_diagnose.cpp).
int cmd_diagnose(Args& args);
int cmd_runs(Args& args);
int cmd_campaigns(Args& args);
/// `campaigns run`: cmd_campaigns hands its arguments over untouched (cmd_campaign_run.cpp).
int cmd_campaigns_run(Args& args);
/// `compare`: a campaign's surrogates against its runs and fresh validation runs (cmd_compare.cpp).
int cmd_compare(Args& args);

} // namespace demcal::cli
