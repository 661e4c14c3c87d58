#pragma once
// Minimal, strict command-line parsing: every flag a command accepts is queried by name; anything
// left over is a usage error (exit status 2), so a misspelt flag never passes silently.
// Query all flags first, then positionals.
#include <optional>
#include <string>
#include <vector>

namespace demcal::cli {

class Args {
public:
  Args(int argc, char** argv, int first);
  explicit Args(std::vector<std::string> tokens);

  /// Value of "--name VALUE" or "--name=VALUE"; std::nullopt when absent.
  std::optional<std::string> value(const std::string& name);
  std::string value(const std::string& name, const std::string& fallback);
  double number(const std::string& name, double fallback, double lo, double hi);
  long long integer(const std::string& name, long long fallback, long long lo, long long hi);
  /// A switch without a value ("--json").
  bool flag(const std::string& name);
  /// True (and consumed) when the first token is `name`: a sub-command such as `simulate ft4`.
  bool subcommand(const std::string& name);
  /// The i-th token that is neither a flag nor a flag's value.
  std::optional<std::string> positional(std::size_t i);
  /// Throws InputError naming the first token nobody asked for.
  void finish();

private:
  std::vector<std::string> tok_;
  std::vector<bool> used_;
};

} // namespace demcal::cli
