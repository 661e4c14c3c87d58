#include "demcal/diagnosis/holdout.hpp"

#include <algorithm>
#include <cstdint>
#include <iterator>

#include "demcal/util/error.hpp"

namespace demcal::diagnosis {

namespace {

const char* const kHoldoutGrammar =
    "a holdout specification is KEYWORD=PATTERN[,PATTERN...][;KEYWORD=...] with KEYWORD one of "
    "calibrate, holdout, ignore";
const char* const kPart2Grammar =
    "a part 2 split is leave-one-group-out or test=PATTERN[,PATTERN...]";

// A piece of the specification with its 0-based offset, so errors can point at it.
struct Piece {
  std::string_view text;
  std::size_t pos = 0;
};

bool blank(char c) {
  return c == ' ' || c == '\t';
}

Piece trim(Piece p) {
  while (!p.text.empty() && blank(p.text.front())) {
    p.text.remove_prefix(1);
    ++p.pos;
  }
  while (!p.text.empty() && blank(p.text.back()))
    p.text.remove_suffix(1);
  return p;
}

std::vector<Piece> split_at(Piece p, char sep) {
  std::vector<Piece> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t at = p.text.find(sep, start);
    const std::size_t end = at == std::string_view::npos ? p.text.size() : at;
    out.push_back({p.text.substr(start, end - start), p.pos + start});
    if (at == std::string_view::npos) return out;
    start = at + 1;
  }
}

[[noreturn]] void syntax_error(const char* what, const char* grammar, std::size_t pos,
                               std::string_view text, const std::string& why) {
  throw InputError(std::string(what) + ": at character " + std::to_string(pos + 1) + " (\"" +
                   std::string(text) + "\"): " + why + "; " + grammar);
}

bool pattern_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '.' || c == '-' || c == '/' || c == '@' || c == '*' || c == '?';
}

// Checks one pattern; p.pos is where it starts in the specification, for the error's position.
void check_pattern(const char* what, const char* grammar, Piece p) {
  if (p.text.empty()) syntax_error(what, grammar, p.pos, p.text, "empty pattern");
  for (std::size_t i = 0; i < p.text.size(); ++i) {
    const char c = p.text[i];
    if (!pattern_char(c))
      syntax_error(what, grammar, p.pos + i, p.text,
                   std::string("character '") + c +
                       "' is not allowed in a pattern (A-Z a-z 0-9 _ . - / @ * ?)");
    if (c == '*' && p.text.substr(i, 3) == "***")
      syntax_error(what, grammar, p.pos + i, p.text, "'***' is ambiguous: use '*' or '**'");
    if (c == '/' && (i == 0 || i + 1 == p.text.size() || p.text[i + 1] == '/'))
      syntax_error(what, grammar, p.pos + i, p.text, "empty segment in a pattern");
  }
}

// The patterns after "keyword=", validated.
std::vector<std::string> parse_patterns(const char* what, const char* grammar, Piece list) {
  std::vector<std::string> out;
  for (const Piece& raw : split_at(list, ',')) {
    const Piece p = trim(raw);
    check_pattern(what, grammar, p);
    out.emplace_back(p.text);
  }
  return out;
}

// Memoised match of pattern[pi..] against id[si..]: 0 unknown, 1 no, 2 yes.
struct Matcher {
  std::string_view pattern, id;
  std::vector<std::uint8_t> memo;

  bool match(std::size_t pi, std::size_t si) {
    std::uint8_t& m = memo[pi * (id.size() + 1) + si];
    if (m == 0) m = compute(pi, si) ? 2 : 1;
    return m == 2;
  }

  bool compute(std::size_t pi, std::size_t si) {
    if (pi == pattern.size()) return si == id.size();
    const char c = pattern[pi];
    if (c == '*') {
      const bool across = pi + 1 < pattern.size() && pattern[pi + 1] == '*';
      const std::size_t next = pi + (across ? 2 : 1);
      for (std::size_t k = si; k <= id.size(); ++k) {
        if (match(next, k)) return true;
        if (!across && k < id.size() && id[k] == '/') return false; // '*' stays in its segment
      }
      return false;
    }
    if (si == id.size()) return false;
    if (c == '?') return id[si] != '/' && match(pi + 1, si + 1);
    return id[si] == c && match(pi + 1, si + 1);
  }
};

} // namespace

const char* to_string(Role r) {
  switch (r) {
  case Role::calibrate:
    return "calibrate";
  case Role::holdout:
    return "holdout";
  case Role::ignore:
    return "ignore";
  }
  return "holdout";
}

HoldoutSpec default_holdout_spec() {
  HoldoutSpec s;
  s.rules.push_back({Role::calibrate, "ft4/*/E_T@100", false});
  s.rules.push_back({Role::calibrate, "ft4/*/bulk_density", false});
  return s;
}

HoldoutSpec parse_holdout(const std::string& spec) {
  const char* const what = "--holdout";
  HoldoutSpec out = default_holdout_spec();
  const Piece whole{spec, 0};
  if (trim(whole).text.empty()) syntax_error(what, kHoldoutGrammar, 0, spec, "empty specification");
  const std::vector<Piece> clauses = split_at(whole, ';');
  for (std::size_t c = 0; c < clauses.size(); ++c) {
    const Piece clause = trim(clauses[c]);
    if (clause.text.empty()) {
      // Point at the ';' that opens or closes the empty clause.
      const std::size_t at = c > 0 ? clauses[c].pos - 1 : clauses[c].pos + clauses[c].text.size();
      syntax_error(what, kHoldoutGrammar, at, ";", "empty clause");
    }
    const std::size_t eq = clause.text.find('=');
    if (eq == std::string_view::npos)
      syntax_error(what, kHoldoutGrammar, clause.pos, clause.text, "expected KEYWORD=PATTERN");
    const Piece keyword = trim({clause.text.substr(0, eq), clause.pos});
    Role role = Role::holdout;
    if (keyword.text == "calibrate") {
      role = Role::calibrate;
    } else if (keyword.text == "holdout") {
      role = Role::holdout;
    } else if (keyword.text == "ignore") {
      role = Role::ignore;
    } else {
      syntax_error(what, kHoldoutGrammar, keyword.pos, keyword.text,
                   keyword.text.empty() ? "missing keyword" : "unknown keyword");
    }
    const Piece list{clause.text.substr(eq + 1), clause.pos + eq + 1};
    for (std::string& p : parse_patterns(what, kHoldoutGrammar, list))
      out.rules.push_back({role, std::move(p), true});
  }
  return out;
}

bool glob_match(std::string_view pattern, std::string_view id) {
  Matcher m{pattern, id, std::vector<std::uint8_t>((pattern.size() + 1) * (id.size() + 1), 0)};
  return m.match(0, 0);
}

Role role_of(const HoldoutSpec& spec, const std::string& id) {
  Role role = Role::holdout;
  for (const HoldoutRule& r : spec.rules)
    if (glob_match(r.pattern, id)) role = r.role;
  return role;
}

HoldoutSplit split_observations(const std::vector<Observation>& observations,
                                const HoldoutSpec& spec) {
  HoldoutSplit out;
  for (std::size_t i = 0; i < observations.size(); ++i) {
    switch (role_of(spec, observations[i].id)) {
    case Role::calibrate:
      out.calibrate.push_back(i);
      break;
    case Role::holdout:
      out.holdout.push_back(i);
      break;
    case Role::ignore:
      out.ignored.push_back(i);
      break;
    }
  }
  for (const HoldoutRule& r : spec.rules) {
    if (!r.from_user) continue;
    const bool used =
        std::any_of(observations.begin(), observations.end(),
                    [&](const Observation& o) { return glob_match(r.pattern, o.id); });
    if (!used && std::find(out.unmatched_patterns.begin(), out.unmatched_patterns.end(),
                           r.pattern) == out.unmatched_patterns.end())
      out.unmatched_patterns.push_back(r.pattern);
  }
  return out;
}

Part2Split parse_part2_split(const std::string& spec) {
  const char* const what = "part 2 split";
  const Piece whole = trim({spec, 0});
  Part2Split out;
  if (whole.text == "leave-one-group-out") return out;
  const std::size_t eq = whole.text.find('=');
  const Piece keyword = trim({whole.text.substr(0, eq), whole.pos});
  if (eq == std::string_view::npos || keyword.text != "test")
    syntax_error(what, kPart2Grammar, keyword.pos, keyword.text,
                 "expected leave-one-group-out or test=");
  out.kind = Part2Split::Kind::test_patterns;
  out.test_patterns =
      parse_patterns(what, kPart2Grammar, {whole.text.substr(eq + 1), whole.pos + eq + 1});
  return out;
}

std::vector<Fold> split_for_part2(const std::vector<Observation>& observations,
                                  const HoldoutSplit& split, const Part2Split& how,
                                  const std::vector<int>& central) {
  if (split.holdout.empty())
    throw InputError("no held-out data: every observation calibrates or is ignored, so part 2 "
                     "has nothing to fit or test on (see --holdout)");
  for (std::size_t i : split.holdout)
    DEMCAL_ASSERT(i < observations.size(), "a held-out index beyond the observations");
  DEMCAL_ASSERT(std::is_sorted(split.holdout.begin(), split.holdout.end()),
                "held-out indices out of order");
  const auto rest = [&](const std::vector<std::size_t>& test) {
    std::vector<std::size_t> fit;
    std::set_difference(split.holdout.begin(), split.holdout.end(), test.begin(), test.end(),
                        std::back_inserter(fit));
    return fit;
  };
  std::vector<Fold> folds;
  if (how.kind == Part2Split::Kind::test_patterns) {
    Fold f;
    f.test_group = "test";
    for (std::size_t i : split.holdout)
      if (std::any_of(how.test_patterns.begin(), how.test_patterns.end(),
                      [&](const std::string& p) { return glob_match(p, observations[i].id); }))
        f.test.push_back(i);
    if (f.test.empty())
      throw InputError("the part 2 split leaves no test part: its patterns match no held-out "
                       "observation");
    f.fit = rest(f.test);
    if (f.fit.empty())
      throw InputError("the part 2 split leaves no fitting part: its patterns match every "
                       "held-out observation");
    folds.push_back(std::move(f));
    return folds;
  }
  std::vector<Observation> held;
  for (std::size_t i : split.holdout)
    held.push_back(observations[i]);
  for (const Group& g : standard_groups(held, central)) {
    Fold f;
    f.test_group = g.name;
    for (std::size_t m : g.members)
      f.test.push_back(split.holdout[m]);
    f.fit = rest(f.test);
    if (!f.fit.empty()) folds.push_back(std::move(f));
  }
  if (folds.empty())
    throw InputError("the leave-one-group-out split leaves no fitting part: the held-out data "
                     "form a single group; hold out more (see --holdout) or give test=PATTERN");
  return folds;
}

} // namespace demcal::diagnosis
