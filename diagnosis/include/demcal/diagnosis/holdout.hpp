#pragma once
// Which observations calibrate the model and which judge it (docs/diagnosis.md, "Holdout
// specification").
//
//   SPEC    := clause (';' clause)*
//   clause  := ('calibrate' | 'holdout' | 'ignore') '=' pattern (',' pattern)*
//   pattern := a glob over observation ids: '*' any run of characters within one '/'-separated
//              segment, '**' any run across segments, '?' one character other than '/'; the
//              other characters [A-Za-z0-9_.-/@] match themselves.
// Blanks around keywords, '=', ',' and ';' are ignored. Rules apply in order, later ones override
// earlier ones; the defaults come first: calibrate=ft4/*/E_T@100,ft4/*/bulk_density, and an
// observation no rule matches is held out.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "demcal/diagnosis/observations.hpp"

namespace demcal::diagnosis {

enum class Role { calibrate, holdout, ignore };
/// "calibrate", "holdout", "ignore".
const char* to_string(Role r);

struct HoldoutRule {
  Role role = Role::holdout;
  std::string pattern;
  bool from_user = true; // false for the default rules
};

struct HoldoutSpec {
  std::vector<HoldoutRule> rules; // applied in order
};

/// The default rules alone.
HoldoutSpec default_holdout_spec();
/// The defaults followed by the clauses of `spec`. InputError on a syntax error, naming the
/// character position (1-based), the offending text and the allowed keywords.
HoldoutSpec parse_holdout(const std::string& spec);

/// Whether `id` matches `pattern` (the glob above; the pattern is not validated here).
bool glob_match(std::string_view pattern, std::string_view id);
/// The role of the last rule that matches `id`; holdout when none does.
Role role_of(const HoldoutSpec& spec, const std::string& id);

struct HoldoutSplit {
  std::vector<std::size_t> calibrate; // indices into the observations, ascending
  std::vector<std::size_t> holdout;
  std::vector<std::size_t> ignored;
  /// The user's patterns that match no observation (likely typos; the caller may warn).
  std::vector<std::string> unmatched_patterns;
};

HoldoutSplit split_observations(const std::vector<Observation>& observations,
                                const HoldoutSpec& spec);

/// How part 2 splits the held-out observations into a fitting and a test part:
///   "leave-one-group-out" (default): one fold per standard group of the held-out data, testing
///                                    that group and fitting on the rest of the held-out data;
///   "test=PATTERN(,PATTERN)*":       one fold testing the held-out observations that match.
struct Part2Split {
  enum class Kind { leave_one_group_out, test_patterns };
  Kind kind = Kind::leave_one_group_out;
  std::vector<std::string> test_patterns;
};
/// InputError on a syntax error, like parse_holdout.
Part2Split parse_part2_split(const std::string& spec);

struct Fold {
  std::string test_group;        // the group tested ("test" for a pattern split)
  std::vector<std::size_t> fit;  // indices into the observations, ascending
  std::vector<std::size_t> test; // ascending
};

/// The folds of part 2 over split.holdout. InputError when nothing is held out ("no held-out
/// data"), when a pattern split leaves no test part or no fitting part, or when no group of a
/// leave-one-group-out split leaves fitting data. A group covering all held-out data (with
/// nothing left to fit on) gives no fold.
std::vector<Fold> split_for_part2(const std::vector<Observation>& observations,
                                  const HoldoutSplit& split, const Part2Split& how = {},
                                  const std::vector<int>& central = kCentralPoints);

} // namespace demcal::diagnosis
