#include "demcal/diagnosis/observations.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <set>
#include <string_view>
#include <system_error>

#include "demcal/diagnosis/statistics.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::diagnosis {

namespace {

const char* const kGrammar =
    "expected one of ft4/<material>/E_T@<v>, ft4/<material>/Ef@<v>/<a>-<b>mm, "
    "ft4/<material>/bulk_density, mix/<experiment>/chroma@<t>s/p<k>, mix/<experiment>/rsd@<t>s, "
    "mix/<experiment>/fill_level";

[[noreturn]] void bad_id(const std::string& id, const std::string& why) {
  throw InputError("observation id \"" + id + "\": " + why + " (" + kGrammar + ")");
}

bool name_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '.' || c == '-';
}

bool valid_name(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), name_char);
}

// A plain decimal: digits, optionally '.' and digits. Exponents and signs are not part of the
// grammar, so an id has one spelling per value once formatted.
bool parse_decimal(std::string_view s, double& out) {
  const std::size_t dot = s.find('.');
  const auto digits = [](std::string_view d) {
    return !d.empty() &&
           std::all_of(d.begin(), d.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (dot == std::string_view::npos ? !digits(s)
                                    : !(digits(s.substr(0, dot)) && digits(s.substr(dot + 1))))
    return false;
  // from_chars is locale-independent, unlike strtod.
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(out);
}

// The shortest fixed-notation spelling that reads back to the same double (std::to_chars), which
// parse_decimal accepts: 100 -> "100", 0.5 -> "0.5".
std::string format_decimal(double v, const char* what) {
  if (!std::isfinite(v) || v < 0.0)
    throw InputError(std::string("observation id: ") + what + " must be finite and >= 0");
  char buf[400];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed);
  DEMCAL_ASSERT(r.ec == std::errc(), "to_chars of a finite double");
  return std::string(buf, r.ptr);
}

// Splits "head@number[suffix]" into the number; false when the shape does not match.
bool at_number(std::string_view seg, std::string_view head, std::string_view suffix, double& v) {
  if (seg.size() < head.size() + 1 + suffix.size()) return false;
  if (seg.substr(0, head.size()) != head || seg[head.size()] != '@') return false;
  if (seg.substr(seg.size() - suffix.size()) != suffix) return false;
  const std::size_t from = head.size() + 1;
  return parse_decimal(seg.substr(from, seg.size() - suffix.size() - from), v);
}

std::vector<std::string_view> split_segments(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t slash = s.find('/', start);
    out.push_back(s.substr(start, slash == std::string_view::npos ? slash : slash - start));
    if (slash == std::string_view::npos) return out;
    start = slash + 1;
  }
}

void check_name(const std::string& name, const char* what) {
  if (!valid_name(name))
    throw InputError(std::string("observation id: ") + what + " \"" + name +
                     "\" must be non-empty and of the characters A-Z a-z 0-9 _ . -");
}

} // namespace

ObservationId parse_id(const std::string& id) {
  const std::vector<std::string_view> seg = split_segments(id);
  if (seg.size() < 3 || seg.size() > 4) bad_id(id, "wrong number of '/'-separated segments");
  if (!valid_name(seg[1])) bad_id(id, "the second segment is not a name of A-Z a-z 0-9 _ . -");
  ObservationId out;
  out.subject = std::string(seg[1]);
  const std::string_view what = seg[2];
  if (seg[0] == "ft4") {
    if (seg.size() == 3 && what == "bulk_density") {
      out.kind = Observable::bulk_density;
      return out;
    }
    if (seg.size() == 3 && at_number(what, "E_T", "", out.tip_speed)) {
      out.kind = Observable::ft4_energy;
    } else if (seg.size() == 4 && at_number(what, "Ef", "", out.tip_speed)) {
      out.kind = Observable::ft4_segment;
      const std::string_view range = seg[3];
      const std::size_t dash = range.find('-');
      if (dash == std::string_view::npos || range.size() < 2 ||
          range.substr(range.size() - 2) != "mm" ||
          !parse_decimal(range.substr(0, dash), out.depth_from_mm) ||
          !parse_decimal(range.substr(dash + 1, range.size() - 2 - dash - 1), out.depth_to_mm))
        bad_id(id, "the depth segment must read <a>-<b>mm");
      if (!(out.depth_to_mm > out.depth_from_mm))
        bad_id(id, "the depth segment must end below where it starts (b > a)");
    } else {
      bad_id(id, "unknown FT4 observable");
    }
    if (!(out.tip_speed > 0.0)) bad_id(id, "the tip speed must be > 0");
    return out;
  }
  if (seg[0] == "mix") {
    if (seg.size() == 3 && what == "fill_level") {
      out.kind = Observable::fill_level;
    } else if (seg.size() == 3 && at_number(what, "rsd", "s", out.time_s)) {
      out.kind = Observable::rsd;
    } else if (seg.size() == 4 && at_number(what, "chroma", "s", out.time_s)) {
      out.kind = Observable::chroma;
      const std::string_view p = seg[3];
      const auto r = std::from_chars(p.data() + std::min<std::size_t>(1, p.size()),
                                     p.data() + p.size(), out.point);
      if (p.size() < 2 || p[0] != 'p' || p[1] == '0' || r.ec != std::errc() ||
          r.ptr != p.data() + p.size() || out.point < 1)
        bad_id(id, "the sampling point must read p<k> with k = 1, 2, ...");
    } else {
      bad_id(id, "unknown mixing observable");
    }
    return out;
  }
  bad_id(id, "the first segment must be ft4 or mix");
}

std::string format_id(const ObservationId& id) {
  const char* subject_kind =
      (id.kind == Observable::ft4_energy || id.kind == Observable::ft4_segment ||
       id.kind == Observable::bulk_density)
          ? "material"
          : "experiment";
  check_name(id.subject, subject_kind);
  switch (id.kind) {
  case Observable::ft4_energy:
  case Observable::ft4_segment: {
    if (!(id.tip_speed > 0.0)) throw InputError("observation id: the tip speed must be > 0");
    std::string out = "ft4/" + id.subject + (id.kind == Observable::ft4_energy ? "/E_T@" : "/Ef@") +
                      format_decimal(id.tip_speed, "the tip speed");
    if (id.kind == Observable::ft4_energy) return out;
    if (!(id.depth_to_mm > id.depth_from_mm))
      throw InputError("observation id: a depth segment must end below where it starts");
    return out + "/" + format_decimal(id.depth_from_mm, "a depth") + "-" +
           format_decimal(id.depth_to_mm, "a depth") + "mm";
  }
  case Observable::bulk_density:
    return "ft4/" + id.subject + "/bulk_density";
  case Observable::chroma:
    if (id.point < 1) throw InputError("observation id: sampling points are numbered from 1");
    return "mix/" + id.subject + "/chroma@" + format_decimal(id.time_s, "the time") + "s/p" +
           std::to_string(id.point);
  case Observable::rsd:
    return "mix/" + id.subject + "/rsd@" + format_decimal(id.time_s, "the time") + "s";
  case Observable::fill_level:
    return "mix/" + id.subject + "/fill_level";
  }
  throw InvariantError("format_id: unknown observable kind");
}

std::string ft4_energy_id(const std::string& material, double tip_speed) {
  ObservationId id;
  id.kind = Observable::ft4_energy;
  id.subject = material;
  id.tip_speed = tip_speed;
  return format_id(id);
}

std::string ft4_segment_id(const std::string& material, double tip_speed, double depth_from_mm,
                           double depth_to_mm) {
  ObservationId id;
  id.kind = Observable::ft4_segment;
  id.subject = material;
  id.tip_speed = tip_speed;
  id.depth_from_mm = depth_from_mm;
  id.depth_to_mm = depth_to_mm;
  return format_id(id);
}

std::string bulk_density_id(const std::string& material) {
  ObservationId id;
  id.kind = Observable::bulk_density;
  id.subject = material;
  return format_id(id);
}

std::string chroma_id(const std::string& experiment, double time_s, int point) {
  ObservationId id;
  id.kind = Observable::chroma;
  id.subject = experiment;
  id.time_s = time_s;
  id.point = point;
  return format_id(id);
}

std::string rsd_id(const std::string& experiment, double time_s) {
  ObservationId id;
  id.kind = Observable::rsd;
  id.subject = experiment;
  id.time_s = time_s;
  return format_id(id);
}

std::string fill_level_id(const std::string& experiment) {
  ObservationId id;
  id.kind = Observable::fill_level;
  id.subject = experiment;
  return format_id(id);
}

void validate_observations(const std::vector<Observation>& observations) {
  std::set<std::string> seen;
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const Observation& o = observations[i];
    const std::string who = "observation " + std::to_string(i + 1) + " (\"" + o.id + "\")";
    if (o.id.empty()) throw InputError(who + ": the id is empty");
    if (!seen.insert(o.id).second) throw InputError(who + ": the id appears twice");
    if (!std::isfinite(o.measured) || !std::isfinite(o.predicted))
      throw InputError(who + ": measured and predicted must be finite");
    const double u[] = {o.u_meas, o.u_seed, o.u_input, o.u_num};
    const char* const names[] = {"u_meas", "u_seed", "u_input", "u_num"};
    bool any = false;
    for (int k = 0; k < 4; ++k) {
      if (!std::isfinite(u[k]) || u[k] < 0.0)
        throw InputError(who + ": " + names[k] + " must be finite and >= 0");
      any = any || u[k] > 0.0;
    }
    const double dof[] = {o.dof_meas, o.dof_seed, o.dof_input};
    const char* const dof_names[] = {"dof_meas", "dof_seed", "dof_input"};
    for (int k = 0; k < 3; ++k)
      if (!(std::isinf(dof[k]) && dof[k] > 0.0) &&
          !(dof[k] >= 1.0 && dof[k] <= 1e6 && dof[k] == std::floor(dof[k])))
        throw InputError(who + ": " + dof_names[k] +
                         " must be a whole number from 1 to 1e6 (an estimate from n values has "
                         "n - 1) or +inf (known), got " +
                         fmt_g(dof[k]));
    if (!any)
      throw InputError(who + ": every uncertainty component is 0, so its validation uncertainty "
                             "is 0 and no test is defined; give at least u_meas");
    if (!o.input_predictions.empty()) {
      for (double v : o.input_predictions)
        if (!std::isfinite(v)) throw InputError(who + ": an input prediction is not finite");
      if (o.input_predictions.size() < 2)
        throw InputError(who + ": 1 input prediction; u_input needs at least 2 parameter sets");
      const double sd = replica_sd(o.input_predictions);
      if (!(std::abs(sd - o.u_input) <= 1e-9 * std::max(sd, o.u_input)))
        throw InputError(who + ": u_input " + fmt_g(o.u_input) +
                         " is not the sample standard deviation of its input predictions (" +
                         fmt_g(sd) + ")");
    }
  }
  // Inside a block, either every member with u_input > 0 has input predictions of one count (the
  // sets' sample covariance) or none has (full correlation): a mixture need not be a covariance.
  std::map<std::string, std::pair<std::size_t, std::size_t>> block_sets; // block -> (count, first)
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const Observation& o = observations[i];
    if (o.block.empty() || (o.u_input == 0.0 && o.input_predictions.empty())) continue;
    const auto [it, fresh] = block_sets.emplace(o.block, std::pair{o.input_predictions.size(), i});
    if (!fresh && it->second.first != o.input_predictions.size())
      throw InputError("observation " + std::to_string(i + 1) + " (\"" + o.id + "\") of block \"" +
                       o.block + "\" has " + std::to_string(o.input_predictions.size()) +
                       " input predictions, observation " + std::to_string(it->second.second + 1) +
                       " (\"" + observations[it->second.second].id + "\") of the same block " +
                       std::to_string(it->second.first) +
                       ": give every member with u_input the predictions of the same sets");
  }
}

void set_input_predictions(Observation& o, std::vector<double> predictions) {
  for (double v : predictions)
    if (!std::isfinite(v))
      throw InputError("observation \"" + o.id + "\": an input prediction is not finite");
  o.u_input = replica_sd(predictions);
  o.dof_input = static_cast<double>(predictions.size() - 1);
  o.input_predictions = std::move(predictions);
}

std::vector<Group> standard_groups(const std::vector<Observation>& observations,
                                   const std::vector<int>& central) {
  const std::set<int> central_set(central.begin(), central.end());
  std::vector<Group> groups;
  std::map<std::string, std::size_t> index; // group name -> position in `groups`
  std::set<std::string> seen;
  const auto add = [&](const std::string& name, std::size_t member) {
    auto [it, fresh] = index.emplace(name, groups.size());
    if (fresh) groups.push_back({name, {}});
    groups[it->second].members.push_back(member);
  };
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const std::string& raw = observations[i].id;
    // Groups are keyed by the canonical spelling, so "E_T@100.0" and "E_T@100" share a group.
    const ObservationId id = parse_id(raw);
    if (!seen.insert(format_id(id)).second)
      throw InputError("observation id \"" + raw + "\" appears twice");
    switch (id.kind) {
    case Observable::ft4_energy:
      add(ft4_energy_id(id.subject, id.tip_speed), i);
      break;
    case Observable::ft4_segment:
      add("ft4/" + id.subject + "/Ef@" + format_decimal(id.tip_speed, "the tip speed"), i);
      break;
    case Observable::bulk_density:
      add(bulk_density_id(id.subject), i);
      break;
    case Observable::chroma:
      add("mix/" + id.subject + "/chroma@" + format_decimal(id.time_s, "the time") + "s", i);
      add("mix/" + id.subject + (central_set.count(id.point) ? "/chroma/central" : "/chroma/end"),
          i);
      break;
    case Observable::rsd:
      add("mix/" + id.subject + "/rsd", i);
      break;
    case Observable::fill_level:
      add(fill_level_id(id.subject), i);
      break;
    }
  }
  return groups;
}

} // namespace demcal::diagnosis
