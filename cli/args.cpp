#include "args.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::cli {

Args::Args(int argc, char** argv, int first) {
  for (int i = first; i < argc; ++i)
    tok_.emplace_back(argv[i]);
  used_.assign(tok_.size(), false);
}

Args::Args(std::vector<std::string> tokens) : tok_(std::move(tokens)), used_(tok_.size(), false) {}

std::optional<std::string> Args::value(const std::string& name) {
  for (std::size_t i = 0; i < tok_.size(); ++i) {
    if (used_[i]) continue;
    if (tok_[i] == name) {
      if (i + 1 >= tok_.size()) throw InputError("option " + name + " needs a value");
      used_[i] = used_[i + 1] = true;
      return tok_[i + 1];
    }
    if (tok_[i].rfind(name + "=", 0) == 0) {
      used_[i] = true;
      return tok_[i].substr(name.size() + 1);
    }
  }
  return std::nullopt;
}

std::string Args::value(const std::string& name, const std::string& fallback) {
  auto v = value(name);
  return v ? *v : fallback;
}

double Args::number(const std::string& name, double fallback, double lo, double hi) {
  auto v = value(name);
  if (!v) return fallback;
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(v->c_str(), &end);
  if (end == v->c_str() || *end != '\0' || errno != 0 || !std::isfinite(x))
    throw InputError("option " + name + ": \"" + *v + "\" is not a number");
  if (x < lo || x > hi)
    throw InputError("option " + name + ": " + *v + " out of range; allowed: [" + fmt_g(lo, 6) +
                     ", " + fmt_g(hi, 6) + "]");
  return x;
}

long long Args::integer(const std::string& name, long long fallback, long long lo, long long hi) {
  auto v = value(name);
  if (!v) return fallback;
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v->c_str(), &end, 10);
  if (end == v->c_str() || *end != '\0' || errno != 0)
    throw InputError("option " + name + ": \"" + *v + "\" is not an integer");
  if (x < lo || x > hi)
    throw InputError("option " + name + ": " + *v + " out of range; allowed: [" +
                     std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return x;
}

bool Args::subcommand(const std::string& name) {
  if (tok_.empty() || used_[0] || tok_[0] != name) return false;
  used_[0] = true;
  return true;
}

bool Args::flag(const std::string& name) {
  for (std::size_t i = 0; i < tok_.size(); ++i)
    if (!used_[i] && tok_[i] == name) {
      used_[i] = true;
      return true;
    }
  return false;
}

std::optional<std::string> Args::positional(std::size_t i) {
  std::size_t k = 0;
  for (std::size_t t = 0; t < tok_.size(); ++t) {
    if (used_[t] || tok_[t].rfind("--", 0) == 0) continue;
    if (k++ == i) {
      used_[t] = true;
      return tok_[t];
    }
  }
  return std::nullopt;
}

void Args::finish() {
  for (std::size_t i = 0; i < tok_.size(); ++i)
    if (!used_[i]) throw InputError("unknown or unexpected argument \"" + tok_[i] + "\"");
}

} // namespace demcal::cli
