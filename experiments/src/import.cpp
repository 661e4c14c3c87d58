#include "demcal/experiments/import.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

#include "demcal/experiments/ft4.hpp"
#include "demcal/experiments/ft4_measure.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::experiments {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

/// Header names compare case-insensitively, '*' dropped (L*, a*, b*), every run of other
/// punctuation or blanks one '_': "Tip Speed" == "tip_speed", "E_T" == "e-t".
std::string normalise_name(const std::string& s) {
  std::string out;
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '*') continue;
    if (std::isalnum(u)) {
      out += static_cast<char>(std::tolower(u));
    } else if (!out.empty() && out.back() != '_') {
      out += '_';
    }
  }
  while (!out.empty() && out.back() == '_')
    out.pop_back();
  return out;
}

/// Units compare with blanks, dots, carets, asterisks and the middle dot dropped: "mN m" ==
/// "mN.m" == "mN·m", "kg/m^3" == "kg/m3".
std::string normalise_unit(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == ' ' || c == '.' || c == '^' || c == '*' || c == '\t') continue;
    if (static_cast<unsigned char>(c) == 0xC2 && i + 1 < s.size() &&
        static_cast<unsigned char>(s[i + 1]) == 0xB7) {
      ++i;
      continue;
    }
    out += c;
  }
  return out;
}

/// "E_T (mJ)" or "E_T [mJ]" -> ("E_T", "mJ").
std::pair<std::string, std::string> split_unit(const std::string& cell) {
  const std::string t = trim(cell);
  if (!t.empty() && (t.back() == ')' || t.back() == ']')) {
    const char open = t.back() == ')' ? '(' : '[';
    const auto p = t.rfind(open);
    if (p != std::string::npos && p > 0)
      return {trim(t.substr(0, p)), trim(t.substr(p + 1, t.size() - p - 2))};
  }
  return {t, ""};
}

enum class Dim { none, text, speed, energy, length, force, torque, density, percent, time };

struct Unit {
  const char* spelling; // normalised
  double factor;        // to the canonical unit
};

const char* dim_name(Dim d) {
  switch (d) {
  case Dim::speed:
    return "a speed";
  case Dim::energy:
    return "an energy";
  case Dim::length:
    return "a length";
  case Dim::force:
    return "a force";
  case Dim::torque:
    return "a torque";
  case Dim::density:
    return "a density";
  case Dim::percent:
    return "a percentage";
  case Dim::time:
    return "a time";
  default:
    return "";
  }
}

/// Accepted units per dimension, canonical unit first (the unit assumed when a header has none).
std::vector<Unit> units_of(Dim d) {
  switch (d) {
  case Dim::speed:
    return {{"mm/s", 1.0}, {"mms-1", 1.0}, {"cm/s", 10.0}, {"m/s", 1e3}, {"ms-1", 1e3}};
  case Dim::energy:
    return {{"mJ", 1.0}, {"J", 1e3}};
  case Dim::length:
    return {{"mm", 1.0}, {"cm", 10.0}, {"m", 1e3}};
  case Dim::force:
    return {{"N", 1.0}, {"mN", 1e-3}};
  case Dim::torque:
    return {{"mNm", 1.0}, {"Nm", 1e3}};
  case Dim::density:
    return {{"kg/m3", 1.0}, {"kgm-3", 1.0}, {"g/ml", 1e3},
            {"g/mL", 1e3},  {"g/cm3", 1e3}, {"gcm-3", 1e3}};
  case Dim::percent:
    return {{"%", 1.0}};
  case Dim::time:
    return {{"s", 1.0}, {"min", 60.0}};
  default:
    return {};
  }
}

/// The units as a reader spells them, for messages.
const char* units_text(Dim d) {
  switch (d) {
  case Dim::speed:
    return "mm/s, cm/s, m/s";
  case Dim::energy:
    return "mJ, J";
  case Dim::length:
    return "mm, cm, m";
  case Dim::force:
    return "N, mN";
  case Dim::torque:
    return "mN m, N m";
  case Dim::density:
    return "kg/m^3, g/ml, g/cm^3";
  case Dim::percent:
    return "%";
  case Dim::time:
    return "s, min";
  default:
    return "";
  }
}

struct Field {
  const char* name;
  Dim dim;
  std::vector<const char*> aliases; // normalised
};

const std::vector<Field>& ft4_field_table() {
  static const std::vector<Field> t = {
      {"test", Dim::none, {"test", "test_number", "test_no", "test_id"}},
      {"tip_speed", Dim::speed, {"tip_speed", "blade_tip_speed", "tip_speed_mm_s"}},
      {"repeat", Dim::none, {"repeat", "repeat_index", "run"}},
      {"E_T", Dim::energy, {"e_t", "et", "total_energy", "basic_flow_energy", "bfe"}},
      {"cv", Dim::percent, {"cv", "cv_percent", "coefficient_of_variation"}},
      {"depth", Dim::length, {"depth", "blade_depth"}},
      {"Ec", Dim::energy, {"ec", "e_c", "cumulative_energy", "cumulative_flow_energy"}},
      {"F", Dim::force, {"f", "force", "vertical_force"}},
      {"T", Dim::torque, {"t", "torque"}},
      {"bulk_density",
       Dim::density,
       {"bulk_density", "split_bulk_density", "conditioned_bulk_density", "cbd"}},
      {"bulk_density_source", Dim::text, {"bulk_density_source"}},
      {"source", Dim::text, {"source"}},
  };
  return t;
}

const std::vector<Field>& mixing_field_table() {
  static const std::vector<Field> t = {
      {"time", Dim::time, {"time", "mixing_time", "stop_time", "time_s"}},
      {"point", Dim::none, {"point", "sampling_point", "sample_point"}},
      {"x", Dim::length, {"x"}},
      {"y", Dim::length, {"y"}},
      {"z", Dim::length, {"z"}},
      {"L", Dim::none, {"l", "l_star", "lightness"}},
      {"a", Dim::none, {"a", "a_star"}},
      {"b", Dim::none, {"b", "b_star"}},
      {"source", Dim::text, {"source"}},
  };
  return t;
}

std::vector<std::string> names_of(const std::vector<Field>& table) {
  std::vector<std::string> out;
  for (const Field& f : table)
    out.emplace_back(f.name);
  return out;
}

/// The columns of one CSV resolved against a field table: index and unit factor per field.
class Columns {
public:
  Columns(const CsvTable& csv, const std::vector<Field>& table, const ColumnMap& map) : csv_(csv) {
    std::vector<std::string> header_names;
    for (const std::string& h : csv.header)
      header_names.push_back(normalise_name(split_unit(h).first));
    std::vector<bool> used(csv.header.size(), false);
    // Mapped fields first, so that a default name never takes a column the map gives another.
    for (const bool mapped : {true, false})
      for (const Field& f : table) {
        const auto it = map.find(f.name);
        if ((it != map.end()) != mapped) continue;
        std::optional<std::size_t> hit;
        std::string map_unit;
        if (mapped) {
          const auto [name, unit] = split_unit(it->second);
          map_unit = unit;
          const std::string want = normalise_name(name);
          for (std::size_t i = 0; i < header_names.size() && !hit; ++i)
            if (header_names[i] == want) hit = i;
          if (!hit)
            fail_header("no column \"" + it->second + "\" (--columns " + f.name + "=" + it->second +
                        "); the header has: " + header_list());
          if (used[*hit])
            fail_header("column \"" + csv.header[*hit] + "\" is mapped to two fields (" +
                        owner_.at(*hit) + " and " + f.name + ")");
        } else {
          for (std::size_t i = 0; i < header_names.size() && !hit; ++i)
            for (const char* a : f.aliases)
              if (!used[i] && header_names[i] == a) {
                hit = i;
                break;
              }
        }
        if (!hit) continue;
        used[*hit] = true;
        index_[f.name] = *hit;
        owner_[*hit] = f.name;
        factor_[f.name] = unit_factor(f, *hit, map_unit);
      }
    for (std::size_t i = 0; i < csv.header.size(); ++i)
      if (!used[i] && !trim(csv.header[i]).empty()) ignored.push_back(csv.header[i]);
  }

  bool has(const std::string& field) const { return index_.count(field) != 0; }
  std::string header_of(const std::string& field) const { return csv_.header[index_.at(field)]; }

  [[noreturn]] void fail_header(const std::string& what) const {
    throw InputError(csv_.file + ": line " + std::to_string(csv_.header_line) + ": " + what);
  }
  [[noreturn]] void fail(std::size_t row, const std::string& what) const {
    throw InputError(csv_.file + ": line " + std::to_string(csv_.lines[row]) + ": " + what);
  }
  [[noreturn]] void fail_cell(std::size_t row, const std::string& field,
                              const std::string& what) const {
    fail(row, "column \"" + header_of(field) + "\": " + what);
  }

  /// A row has exactly the header's cells; a short row misses the columns past its end.
  void check_width(std::size_t row) const {
    const std::size_t n = csv_.rows[row].size(), want = csv_.header.size();
    if (n < want)
      fail(row, "missing column \"" + csv_.header[n] + "\": the row has " + std::to_string(n) +
                    " cells, the header " + std::to_string(want));
    if (n > want)
      fail(row,
           std::to_string(n) + " cells, but the header has " + std::to_string(want) + " columns");
  }

  std::string text(std::size_t row, const std::string& field) const {
    return has(field) ? trim(csv_.rows[row][index_.at(field)]) : "";
  }
  bool empty(std::size_t row, const std::string& field) const { return text(row, field).empty(); }

  /// The cell as a number in the field's canonical unit, checked against `range` (canonical).
  double number(std::size_t row, const std::string& field, Range range,
                const char* unit_name) const {
    const std::string t = text(row, field);
    if (t.empty()) fail_cell(row, field, "empty cell; a number is needed");
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
      fail_cell(row, field, "\"" + t + "\" is not a number");
    const double c = v * factor_.at(field);
    if (!range.contains(c))
      fail_cell(row, field,
                "value " + fmt_g(c, 8) + (*unit_name ? std::string(" ") + unit_name : "") +
                    " out of range; allowed: " + range.describe());
    return c;
  }
  std::optional<double> optional_number(std::size_t row, const std::string& field, Range range,
                                        const char* unit_name) const {
    if (empty(row, field)) return std::nullopt;
    return number(row, field, range, unit_name);
  }
  long long integer(std::size_t row, const std::string& field, long long lo, long long hi) const {
    const std::string t = text(row, field);
    if (t.empty()) fail_cell(row, field, "empty cell; an integer is needed");
    errno = 0;
    char* end = nullptr;
    const long long v = std::strtoll(t.c_str(), &end, 10);
    if (end == t.c_str() || *end != '\0' || errno == ERANGE)
      fail_cell(row, field, "\"" + t + "\" is not an integer");
    if (v < lo || v > hi)
      fail_cell(row, field,
                "value " + t + " out of range; allowed: [" + std::to_string(lo) + ", " +
                    std::to_string(hi) + "]");
    return v;
  }

  std::vector<std::string> ignored;

private:
  std::string header_list() const {
    std::string s;
    for (const std::string& h : csv_.header)
      s += (s.empty() ? "\"" : ", \"") + h + "\"";
    return s;
  }

  double unit_factor(const Field& f, std::size_t col, const std::string& map_unit) const {
    std::string unit = split_unit(csv_.header[col]).second;
    if (unit.empty()) unit = map_unit;
    if (f.dim == Dim::none || f.dim == Dim::text) {
      if (!unit.empty())
        fail_header("column \"" + csv_.header[col] + "\": " + f.name + " takes no unit, got \"" +
                    unit + "\"");
      return 1.0;
    }
    const std::vector<Unit> units = units_of(f.dim);
    if (unit.empty()) return units.front().factor;
    const std::string u = normalise_unit(unit);
    for (const Unit& x : units)
      if (u == x.spelling) return x.factor;
    fail_header("column \"" + csv_.header[col] + "\": unit \"" + unit + "\" is not a unit of " +
                f.name + ", " + dim_name(f.dim) + " (allowed: " + units_text(f.dim) + ")");
  }

  const CsvTable& csv_;
  std::map<std::string, std::size_t> index_;
  std::map<std::size_t, std::string> owner_;
  std::map<std::string, double> factor_;
};

std::string num(double v) {
  return json_number(v).dump();
}

std::string join_row(const std::vector<std::string>& cells) {
  std::string line;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    if (i) line += ',';
    line += csv_field(cells[i]);
  }
  return line + "\n";
}

std::string lines_text(long first, long last) {
  return first == last ? "line " + std::to_string(first)
                       : "lines " + std::to_string(first) + "-" + std::to_string(last);
}

const Range kTipSpeed{0.0, 1000.0, true, false};
const Range kEnergy{0.0, 1e9, true, false};
const Range kDepth = Range::closed(0.0, 1000.0);
const Range kDensity{1.0, 30000.0, true, true};

/// Offset of the first byte that does not start or continue a well-formed UTF-8 sequence (RFC
/// 3629, section 4: no overlong forms, no surrogates, nothing above U+10FFFF), or npos. A cell the
/// dataset stores must be valid UTF-8, or writing the JSON document fails.
std::size_t first_invalid_utf8(const std::string& text) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  std::size_t i = 0;
  while (i < text.size()) {
    const unsigned char c = byte(i);
    std::size_t len = 0;
    unsigned char lo = 0x80, hi = 0xBF; // allowed range of the second byte
    if (c < 0x80)
      len = 1;
    else if (c >= 0xC2 && c <= 0xDF)
      len = 2;
    else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      if (c == 0xE0) lo = 0xA0;
      if (c == 0xED) hi = 0x9F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      if (c == 0xF0) lo = 0x90;
      if (c == 0xF4) hi = 0x8F;
    } else {
      return i;
    }
    if (i + len > text.size()) return i;
    for (std::size_t k = 1; k < len; ++k) {
      const unsigned char b = byte(i + k);
      if (k == 1 ? (b < lo || b > hi) : (b < 0x80 || b > 0xBF)) return i;
    }
    i += len;
  }
  return std::string::npos;
}

} // namespace

CsvTable parse_csv(const std::string& text, const std::string& file) {
  CsvTable t;
  t.file = file;
  if (const std::size_t bad = first_invalid_utf8(text); bad != std::string::npos) {
    // An FT4 export saved as Windows-1252 carries its unit signs (a micro or degree sign) as
    // single bytes.
    const long bad_line =
        1 + static_cast<long>(
                std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(bad), '\n'));
    throw InputError(file + ": line " + std::to_string(bad_line) + ": text is not UTF-8 (byte " +
                     std::to_string(bad) + "); save the CSV as UTF-8");
  }
  std::size_t i = 0;
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) i = 3; // UTF-8 byte order mark
  long line = 1;
  bool first = true;
  while (i < text.size()) {
    const long start = line;
    std::vector<std::string> cells;
    std::string cell;
    bool quoted = false, was_quoted = false;
    for (; i < text.size(); ++i) {
      const char c = text[i];
      if (quoted) {
        if (c == '"') {
          if (i + 1 < text.size() && text[i + 1] == '"') {
            cell += '"';
            ++i;
          } else {
            quoted = false;
          }
        } else {
          if (c == '\n') ++line;
          cell += c;
        }
      } else if (c == '"' && trim(cell).empty() && !was_quoted) {
        quoted = was_quoted = true;
        cell.clear();
      } else if (c == ',') {
        cells.push_back(was_quoted ? cell : trim(cell));
        cell.clear();
        was_quoted = false;
      } else if (c == '\n' || c == '\r') {
        if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
        ++i;
        ++line;
        break;
      } else if (was_quoted) {
        if (c != ' ' && c != '\t')
          throw InputError(file + ": line " + std::to_string(line) +
                           ": text after a closing quote");
      } else {
        cell += c;
      }
    }
    if (quoted)
      throw InputError(file + ": line " + std::to_string(start) +
                       ": a quoted cell is never closed");
    cells.push_back(was_quoted ? cell : trim(cell));
    const bool blank = std::all_of(cells.begin(), cells.end(),
                                   [](const std::string& s) { return trim(s).empty(); });
    if (blank) continue;
    if (first) {
      t.header = std::move(cells);
      t.header_line = start;
      first = false;
    } else {
      t.rows.push_back(std::move(cells));
      t.lines.push_back(start);
    }
  }
  if (first) throw InputError(file + ": empty CSV file (no header line)");
  return t;
}

CsvTable read_csv(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file + ": cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_csv(ss.str(), file);
}

std::string csv_field(const std::string& cell) {
  const bool quote = cell.find_first_of(",\"\r\n") != std::string::npos ||
                     (!cell.empty() && (cell.front() == ' ' || cell.back() == ' ' ||
                                        cell.front() == '\t' || cell.back() == '\t'));
  if (!quote) return cell;
  std::string out = "\"";
  for (char c : cell)
    out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

const std::vector<std::string>& ft4_csv_fields() {
  static const std::vector<std::string> f = names_of(ft4_field_table());
  return f;
}

const std::vector<std::string>& mixing_csv_fields() {
  static const std::vector<std::string> f = names_of(mixing_field_table());
  return f;
}

ColumnMap parse_column_map(const std::string& text, const std::vector<std::string>& fields) {
  ColumnMap map;
  std::stringstream ss(text);
  std::string pair;
  while (std::getline(ss, pair, ',')) {
    if (trim(pair).empty()) continue;
    const auto eq = pair.find('=');
    if (eq == std::string::npos)
      throw InputError("--columns: \"" + trim(pair) + "\" is not FIELD=HEADER");
    const std::string field = trim(pair.substr(0, eq)), header = trim(pair.substr(eq + 1));
    if (std::find(fields.begin(), fields.end(), field) == fields.end()) {
      std::string list;
      for (const std::string& f : fields)
        list += (list.empty() ? "" : ", ") + f;
      throw InputError("--columns: unknown field \"" + field + "\" (fields: " + list + ")");
    }
    if (header.empty()) throw InputError("--columns: no header given for " + field);
    if (map.count(field)) throw InputError("--columns: " + field + " is mapped twice");
    map[field] = header;
  }
  return map;
}

Ft4CsvImport import_ft4_csv(const CsvTable& csv, const CsvImportOptions& options) {
  const Columns col(csv, ft4_field_table(), options.columns);
  Ft4CsvImport out;
  out.ignored_columns = col.ignored;
  out.curves = col.has("depth");
  out.rows = csv.rows.size();
  if (!col.has("tip_speed"))
    col.fail_header("no tip speed column (looked for \"tip_speed\"; map one with --columns "
                    "tip_speed=HEADER)");
  if (!out.curves && !col.has("E_T"))
    col.fail_header("no E_T column (one row per test) and no depth column (depth-resolved "
                    "curves); map them with --columns E_T=HEADER or depth=HEADER");
  const bool from_forces = out.curves && !col.has("Ec") && (col.has("F") || col.has("T"));
  if (from_forces && !(col.has("F") && col.has("T")))
    col.fail_header(std::string("a depth-resolved curve of force and torque needs both; no ") +
                    (col.has("F") ? "T" : "F") + " column");
  if (out.curves && !col.has("Ec") && !from_forces && !col.has("E_T"))
    col.fail_header("a depth-resolved file needs E_c, or F and T, per sample");
  if (out.curves && !col.has("test") && !col.has("repeat"))
    col.fail_header("a depth-resolved file needs a test or repeat column to tell its tests apart");
  if (csv.rows.empty()) throw InputError(csv.file + ": no data rows below the header");

  const Ft4Options ft4;
  auto row_source = [&](std::size_t r, long first_line, long last_line) {
    if (!col.empty(r, "source")) return col.text(r, "source");
    if (!options.source.empty()) return options.source;
    return csv.file + ", " + lines_text(first_line, last_line) + " (demcal import ft4)";
  };

  struct Bulk {
    double value;
    std::string source;
    long line;
  };
  std::vector<Bulk> bulk;
  std::map<long long, long> test_line;                            // test -> first line
  std::map<std::pair<double, long long>, long> speed_repeat_line; // -> first line
  std::map<double, long long> at_speed;

  // The tests, each a span of rows [first, last] (one row per test, or contiguous samples).
  std::vector<std::pair<std::size_t, std::size_t>> spans;
  for (std::size_t r = 0; r < csv.rows.size(); ++r) {
    col.check_width(r);
    if (!out.curves) {
      spans.emplace_back(r, r);
      continue;
    }
    auto key = [&](std::size_t i) {
      return col.text(i, "test") + "\x1f" + col.text(i, "tip_speed") + "\x1f" +
             col.text(i, "repeat");
    };
    if (!spans.empty() && key(spans.back().first) == key(r))
      spans.back().second = r;
    else
      spans.emplace_back(r, r);
  }

  for (const auto& [first, last] : spans) {
    const long line0 = csv.lines[first], line1 = csv.lines[last];
    Ft4BfeResult t;
    if (col.has("test") && !col.empty(first, "test")) {
      t.test = col.integer(first, "test", 1, 1000000);
      if (const auto it = test_line.find(*t.test); it != test_line.end())
        col.fail(first, "duplicated test: test " + std::to_string(*t.test) + " is also on line " +
                            std::to_string(it->second));
      test_line[*t.test] = line0;
    }
    t.tip_speed_mm_s = col.number(first, "tip_speed", kTipSpeed, "mm/s");
    const long long seen = at_speed[t.tip_speed_mm_s]++;
    t.repeat = col.has("repeat") ? col.integer(first, "repeat", 1, 1000000) : seen + 1;
    if (const auto it = speed_repeat_line.find({t.tip_speed_mm_s, t.repeat});
        it != speed_repeat_line.end())
      col.fail(first, "duplicated test: repeat " + std::to_string(t.repeat) + " at " +
                          fmt_g(t.tip_speed_mm_s, 10) + " mm/s is also on line " +
                          std::to_string(it->second));
    speed_repeat_line[{t.tip_speed_mm_s, t.repeat}] = line0;
    const std::optional<double> E_T =
        col.has("E_T") ? col.optional_number(first, "E_T", kEnergy, "mJ") : std::nullopt;
    t.cv_percent = col.optional_number(first, "cv", Range::closed(0.0, 100.0), "%");
    t.source = row_source(first, line0, line1);

    double Ec_forces = 0.0;
    for (std::size_t r = first; r <= last; ++r) {
      if (r != first) {
        // Every row of a test repeats its test-level cells.
        for (const char* f : {"E_T", "cv", "source"})
          if (col.has(f) && col.text(r, f) != col.text(first, f))
            col.fail_cell(r, f,
                          "differs from line " + std::to_string(line0) + "'s, the same test's");
      }
      if (!out.curves) break;
      const bool no_sample =
          col.empty(r, "depth") && col.empty(r, "Ec") && col.empty(r, "F") && col.empty(r, "T");
      if (no_sample) {
        if (first != last) col.fail(r, "a row without a sample among the samples of its test");
        continue;
      }
      const double z = col.number(r, "depth", kDepth, "mm");
      if (!t.Ec_curve.empty()) {
        const double prev = t.Ec_curve.back().first;
        if (z == prev)
          col.fail(r, "duplicated sample at depth " + fmt_g(z, 10) + " mm (also line " +
                          std::to_string(csv.lines[r - 1]) + ")");
        if (z < prev)
          col.fail(r, "depth " + fmt_g(z, 10) + " mm is above the previous sample's (" +
                          fmt_g(prev, 10) + " mm): a test's samples go down");
      }
      double ec = 0.0;
      if (col.has("Ec")) {
        ec = col.number(r, "Ec", Range::any(), "mJ");
      } else if (from_forces) {
        // Seed Eq. 2 per sample: E_f = (F + T / (R tan alpha)) dz, dz from the previous sample
        // (from the surface for the first).
        const double force = col.number(r, "F", Range::any(), "N");
        const double torque = 1e-3 * col.number(r, "T", Range::any(), "mN m"); // [N m]
        const double dz = 1e-3 * (z - (t.Ec_curve.empty() ? 0.0 : t.Ec_curve.back().first));
        Ec_forces += 1e3 * flow_energy_increment(force, torque, ft4.blade.tip_radius,
                                                 ft4.helix_angle_deg * M_PI / 180.0, dz);
        ec = Ec_forces;
      } else {
        col.fail(r, "a sample needs E_c, or F and T");
      }
      t.Ec_curve.emplace_back(z, ec);
    }
    if (E_T)
      t.E_T_mJ = *E_T;
    else if (!t.Ec_curve.empty() && t.Ec_curve.back().second > 0.0)
      t.E_T_mJ = t.Ec_curve.back().second;
    else if (!t.Ec_curve.empty())
      col.fail(last, "E_T (E_c at the deepest sample) is " + fmt_g(t.Ec_curve.back().second, 6) +
                         " mJ; a flow energy is positive");
    else if (col.has("E_T"))
      col.fail_cell(first, "E_T", "empty cell; a test needs its E_T or samples");
    else
      col.fail(first, "no samples and no E_T column: a test needs its E_T or samples");

    for (std::size_t r = first; r <= last; ++r)
      if (const auto b = col.optional_number(r, "bulk_density", kDensity, "kg/m^3"))
        bulk.push_back({*b,
                        col.empty(r, "bulk_density_source") ? row_source(r, line0, line1)
                                                            : col.text(r, "bulk_density_source"),
                        csv.lines[r]});
    out.measurements.ft4_bfe.push_back(std::move(t));
  }

  if (bulk.size() == 1) {
    out.measurements.bulk_density_kg_m3 = SourcedNumber{bulk.front().value, bulk.front().source};
  } else if (bulk.size() > 1) {
    // The FT4 reports a conditioned bulk density per test; the dataset holds one split-bed
    // value: their mean, with every row's source.
    double sum = 0.0;
    std::string lines, sources;
    std::set<std::string> seen;
    for (const Bulk& b : bulk) {
      sum += b.value;
      lines += (lines.empty() ? "" : ", ") + std::to_string(b.line);
      if (seen.insert(b.source).second) sources += (sources.empty() ? "" : "; ") + b.source;
    }
    out.measurements.bulk_density_kg_m3 =
        SourcedNumber{sum / static_cast<double>(bulk.size()),
                      "mean of " + std::to_string(bulk.size()) + " values (" + csv.file +
                          ", lines " + lines + "): " + sources};
  }
  return out;
}

std::string ft4_material_document(const MaterialFile& material, const MaterialMeasurements& m) {
  const nlohmann::ordered_json base = load_ordered_json(material.file);
  nlohmann::ordered_json doc;
  doc["format"] = kMaterialFormat;
  doc["schema_version"] = kDatasetSchemaVersion;
  for (const auto& [key, value] : base.items())
    if (key != "format" && key != "schema_version") doc[key] = value;
  doc["measurements"] = measurements_to_json(m);
  const std::string text = doc.dump(2) + "\n";
  material_from_json(nlohmann::json::parse(text), material.file + " with the imported data");
  return text;
}

std::string export_ft4_csv(const MaterialMeasurements& m, const std::string& file) {
  if (m.ft4_bfe.empty()) throw InputError(file + ": /measurements: no FT4 BFE results to export");
  bool has_test = false, has_cv = false, curves = false;
  for (const Ft4BfeResult& r : m.ft4_bfe) {
    has_test = has_test || r.test.has_value();
    has_cv = has_cv || r.cv_percent.has_value();
    curves = curves || !r.Ec_curve.empty();
  }
  const bool bulk = m.bulk_density_kg_m3.has_value();
  std::vector<std::string> header;
  if (has_test) header.push_back("test");
  header.insert(header.end(), {"tip_speed (mm/s)", "repeat", "E_T (mJ)"});
  if (has_cv) header.push_back("cv (%)");
  if (curves) header.insert(header.end(), {"depth (mm)", "Ec (mJ)"});
  if (bulk) header.insert(header.end(), {"bulk_density (kg/m^3)", "bulk_density_source"});
  header.push_back("source");
  std::string out = join_row(header);
  bool first_row = true;
  for (const Ft4BfeResult& r : m.ft4_bfe) {
    const std::size_t samples = std::max<std::size_t>(1, r.Ec_curve.size());
    for (std::size_t i = 0; i < samples; ++i) {
      std::vector<std::string> cells;
      if (has_test) cells.push_back(r.test ? std::to_string(*r.test) : "");
      cells.insert(cells.end(), {num(r.tip_speed_mm_s), std::to_string(r.repeat), num(r.E_T_mJ)});
      if (has_cv) cells.push_back(r.cv_percent ? num(*r.cv_percent) : "");
      if (curves) {
        cells.push_back(r.Ec_curve.empty() ? "" : num(r.Ec_curve[i].first));
        cells.push_back(r.Ec_curve.empty() ? "" : num(r.Ec_curve[i].second));
      }
      if (bulk) {
        // One split-bed value: on the first row only, so that the import reads it back as is.
        cells.push_back(first_row ? num(m.bulk_density_kg_m3->value) : "");
        cells.push_back(first_row ? m.bulk_density_kg_m3->source : "");
      }
      cells.push_back(r.source);
      out += join_row(cells);
      first_row = false;
    }
  }
  return out;
}

MixingCsvImport import_mixing_csv(const CsvTable& csv, const MixingExperiment& x,
                                  const CsvImportOptions& options) {
  const Columns col(csv, mixing_field_table(), options.columns);
  MixingCsvImport out;
  out.ignored_columns = col.ignored;
  out.rows = csv.rows.size();
  for (const char* f : {"time", "point", "L", "a", "b"})
    if (!col.has(f))
      col.fail_header(std::string("no ") + f + " column (map one with --columns " + f + "=HEADER)");
  const bool positions = col.has("x") || col.has("y") || col.has("z");
  if (positions && !(col.has("x") && col.has("y") && col.has("z")))
    col.fail_header("positions need all three columns x, y and z");
  if (csv.rows.empty()) throw InputError(csv.file + ": no data rows below the header");
  const int n_points = static_cast<int>(x.sampling_points.size());

  std::size_t first = 0; // first row of the current stop
  std::map<int, long> point_line;
  std::vector<std::pair<double, long>> closed; // stops so far: time, first line
  auto close_stop = [&](std::size_t last) {
    MixingStop& s = out.stops.back();
    std::string missing;
    for (int p = 1; p <= n_points; ++p)
      if (!point_line.count(p)) missing += (missing.empty() ? "" : ", ") + std::to_string(p);
    if (!missing.empty())
      col.fail(first, "the stop at " + fmt_g(s.time_s, 10) + " s (" +
                          lines_text(csv.lines[first], csv.lines[last]) +
                          ") has no reading at point(s) " + missing + " of " + x.name + "'s " +
                          std::to_string(n_points));
    std::sort(s.readings.begin(), s.readings.end(),
              [](const LabReading& a, const LabReading& b) { return a.point < b.point; });
    if (col.empty(first, "source"))
      s.source = !options.source.empty()
                     ? options.source
                     : csv.file + ", " + lines_text(csv.lines[first], csv.lines[last]) +
                           " (demcal import mixing)";
  };
  for (std::size_t r = 0; r < csv.rows.size(); ++r) {
    col.check_width(r);
    const double time = col.number(r, "time", Range::non_negative(), "s");
    if (out.stops.empty() || time != out.stops.back().time_s) {
      for (const auto& [t, line] : closed)
        if (t == time)
          col.fail(r, "duplicated stop: the stop at " + fmt_g(time, 10) + " s began on line " +
                          std::to_string(line) + "; a stop's readings are consecutive rows");
      if (!out.stops.empty()) {
        close_stop(r - 1);
        if (time < out.stops.back().time_s)
          col.fail_cell(r, "time",
                        "the stop at " + fmt_g(time, 10) + " s comes after the stop at " +
                            fmt_g(out.stops.back().time_s, 10) + " s: stops are in time order");
      }
      closed.emplace_back(time, csv.lines[r]);
      out.stops.push_back(MixingStop{time, {}, col.text(r, "source")});
      first = r;
      point_line.clear();
    } else if (col.text(r, "source") != col.text(first, "source")) {
      col.fail_cell(r, "source",
                    "differs from line " + std::to_string(csv.lines[first]) +
                        "'s: the readings of one stop share one source");
    }
    LabReading lr;
    lr.point = static_cast<int>(col.integer(r, "point", 1, 1000000));
    if (lr.point > n_points)
      col.fail_cell(r, "point",
                    std::to_string(lr.point) + " is not a sampling point of " + x.name +
                        " (points 1 to " + std::to_string(n_points) + ")");
    if (const auto it = point_line.find(lr.point); it != point_line.end())
      col.fail(r, "duplicated reading at point " + std::to_string(lr.point) + " of the stop at " +
                      fmt_g(time, 10) + " s (also line " + std::to_string(it->second) + ")");
    point_line[lr.point] = csv.lines[r];
    lr.L = col.number(r, "L", Range::closed(0.0, 100.0), "");
    lr.a = col.number(r, "a", Range::closed(-128.0, 128.0), "");
    lr.b = col.number(r, "b", Range::closed(-128.0, 128.0), "");
    if (positions) {
      const auto& want = x.sampling_points[static_cast<std::size_t>(lr.point - 1)].position_mm;
      const std::array<double, 3> got = {col.number(r, "x", Range::any(), "mm"),
                                         col.number(r, "y", Range::any(), "mm"),
                                         col.number(r, "z", Range::any(), "mm")};
      for (int k = 0; k < 3; ++k)
        if (std::abs(got[k] - want[k]) > 1e-6 * (1.0 + std::abs(want[k])))
          col.fail(r, "position (" + fmt_g(got[0], 8) + ", " + fmt_g(got[1], 8) + ", " +
                          fmt_g(got[2], 8) + ") mm differs from point " + std::to_string(lr.point) +
                          "'s in " + x.file + " (" + fmt_g(want[0], 8) + ", " + fmt_g(want[1], 8) +
                          ", " + fmt_g(want[2], 8) + ")");
    }
    out.stops.back().readings.push_back(lr);
  }
  close_stop(csv.rows.size() - 1);
  return out;
}

std::string mixing_document(const MixingExperiment& x, const std::vector<MixingStop>& stops) {
  nlohmann::ordered_json doc = load_ordered_json(x.file);
  doc["stops"] = stops_to_json(stops);
  const std::string text = doc.dump(2) + "\n";
  parse_mixing_experiment(nlohmann::json::parse(text), x.file + " with the imported readings");
  return text;
}

std::string export_mixing_csv(const MixingExperiment& x) {
  if (x.stops.empty()) throw InputError(x.file + ": /stops: no readings to export");
  std::string out =
      join_row({"time (s)", "point", "x (mm)", "y (mm)", "z (mm)", "L*", "a*", "b*", "source"});
  for (const MixingStop& s : x.stops)
    for (const LabReading& r : s.readings) {
      const auto& p = x.sampling_points[static_cast<std::size_t>(r.point - 1)].position_mm;
      out += join_row({num(s.time_s), std::to_string(r.point), num(p[0]), num(p[1]), num(p[2]),
                       num(r.L), num(r.a), num(r.b), s.source});
    }
  return out;
}

} // namespace demcal::experiments
