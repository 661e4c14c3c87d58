// demcal: calibrate DEM models of cohesive powders against bulk lab tests.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "commands.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace {

void usage(std::FILE* to) {
  std::fprintf(to, "usage: demcal <command> [options]\n\ncommands:\n");
  for (const auto& c : demcal::cli::commands())
    std::fprintf(to, "  %-10s %s\n", c.name, c.summary);
  std::fprintf(to, "\n  --version  print the version and git revision\n");
}

} // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  if (std::strcmp(argv[1], "--version") == 0) {
    std::printf("demcal %s (%s)\n", demcal::version(), demcal::git_revision());
    return 0;
  }
  for (const auto& c : demcal::cli::commands()) {
    if (c.name != std::string(argv[1])) continue;
    // `demcal NAME --help` anywhere on the line (also after a subcommand: `runs show --help`)
    // prints the command's usage instead of running it.
    for (int i = 2; i < argc; ++i)
      if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
        // The summary is "what it does: short synopsis"; the usage above replaces the synopsis.
        const std::string what(c.summary, std::strcspn(c.summary, ":"));
        std::printf("usage:\n%s\n\n%s.\nOptions, defaults, outputs and exit statuses: %s\n",
                    c.usage, what.c_str(), c.docs);
        return 0;
      }
    try {
      demcal::cli::Args args(argc, argv, 2);
      return c.run(args);
    } catch (const demcal::InputError& e) {
      std::fprintf(stderr, "demcal %s: error: %s\n", c.name, e.what());
      return 2;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "demcal %s: internal error: %s\n", c.name, e.what());
      return 3;
    }
  }
  std::fprintf(stderr, "demcal: unknown command \"%s\"\n", argv[1]);
  usage(stderr);
  return 2;
}
