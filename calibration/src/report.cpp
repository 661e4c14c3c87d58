#include "demcal/calibration/report.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <utility>

#include "demcal/optimizer/solver.hpp"
#include "demcal/surrogate/basis.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/svg.hpp"

namespace demcal::calibration {

namespace {

const char* const kRoles[] = {"design", "refinement", "verification", "validation"};

/// A number for a table: 6 significant digits, "n/a" where it does not exist.
std::string g(double v) {
  return std::isfinite(v) ? fmt_g(v, 6) : std::string("n/a");
}

/// A statistic in [0, 1] or so: 4 decimals.
std::string stat(double v) {
  return std::isfinite(v) ? fmt_f(v, 4) : std::string("n/a");
}

std::string percent(double fraction) {
  return std::isfinite(fraction) ? fmt_f(100.0 * fraction, 2) + " %" : std::string("n/a");
}

/// A p-value: small ones in scientific notation.
std::string p_value(double p) {
  if (!std::isfinite(p)) return "n/a";
  return p < 1e-4 ? "< 0.0001" : fmt_f(p, 4);
}

std::string duration(double s) {
  if (!std::isfinite(s) || s < 0) return "n/a";
  if (s < 120) return fmt_f(s, 1) + " s";
  const long t = std::lround(s);
  const std::string mm = (t / 60 % 60 < 10 ? "0" : "") + std::to_string(t / 60 % 60);
  if (t < 3600) return std::to_string(t / 60) + " min " + std::to_string(t % 60) + " s";
  return std::to_string(t / 3600) + " h " + mm + " min";
}

/// Text inside a Markdown table cell: a literal | would end the cell.
std::string cell(std::string s) {
  for (std::size_t at = s.find('|'); at != std::string::npos; at = s.find('|', at + 2))
    s.replace(at, 1, "\\|");
  for (char& c : s)
    if (c == '\n') c = ' ';
  return s;
}

std::string code(const std::string& s) {
  return "`" + cell(s) + "`";
}

std::string row(const std::vector<std::string>& cells) {
  std::string s = "|";
  for (const std::string& c : cells)
    s += " " + c + " |";
  return s + "\n";
}

std::string table_head(const std::vector<std::string>& cells) {
  std::string s = row(cells) + "|";
  for (std::size_t i = 0; i < cells.size(); ++i)
    s += "---|";
  return s + "\n";
}

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
  f.close();
  if (!f) throw InputError("cannot write report file " + path.string());
}

std::string summary_section(const ReportInput& in) {
  const Summary& s = in.summary;
  std::string out = "## Summary\n\n" + table_head({"", ""});
  auto line = [&](const std::string& k, const std::string& v) {
    if (!v.empty()) out += row({k, cell(v)});
  };
  line("material", in.material);
  line("fidelity (preset)", in.fidelity);
  line("design", in.design);
  line("surrogate", in.surrogate);
  line("optimiser", in.optimiser);
  line("campaign", s.name + " (id " + std::to_string(s.campaign.value) + ")");
  line("runs", std::to_string(s.runs) + " (" + std::to_string(s.computed) + " computed, " +
                   std::to_string(s.reused) + " reused from the store, " +
                   std::to_string(s.failed) + " failed)");
  line("rounds", std::to_string(s.rounds.size()) + " (" +
                     std::to_string(s.rounds.empty() ? 0 : s.rounds.size() - 1) +
                     " refinement rounds)");
  line("wall time", duration(in.wall_time_s.value_or(s.wall_time_s)));
  const auto e = s.verified_error();
  line("verified error", (e ? percent(*e) : std::string("none (no verification succeeded)")) +
                             " against a tolerance of " + percent(in.tolerance));
  line("result", std::string(s.within_tolerance() ? "converged" : "NOT converged") + " (" +
                     to_string(s.status) + ": " + s.message + ")");
  if (!in.parameter_file.empty()) out += row({"calibrated parameters", code(in.parameter_file)});
  return out + "\n";
}

std::string provenance_section(const ReportInput& in) {
  std::string out = "## Data and provenance\n\n";
  if (in.provenance.empty()) return out + "No provenance was recorded for the measured values.\n\n";
  for (const std::string& p : in.provenance)
    out += "- " + p + "\n";
  return out + "\n";
}

std::string targets_section(const ReportInput& in) {
  const Round* b = in.summary.best_round();
  std::string out = "## Targets\n\n";
  if (in.targets.empty()) return out + "No targets.\n\n";
  out += table_head({"response", "measured", "weight", "predicted at the optimum",
                     "verified (simulated)", "error"});
  for (const TargetSpec& t : in.targets) {
    std::string pred = "-", ver = "-", err = "-";
    if (b) {
      if (const auto it = b->predicted.find(t.response); it != b->predicted.end())
        pred = g(it->second);
      if (const auto it = b->verified.find(t.response); it != b->verified.end()) {
        ver = g(it->second);
        err = percent(std::abs(t.measured - it->second) / std::abs(t.measured));
      }
    }
    out += row({code(t.response), g(t.measured), g(t.weight), pred, ver, err});
  }
  if (b)
    out += "\nValues of round " + std::to_string(b->round) +
           ", the round with the smallest verified error. The error of a target is relative "
           "to its measurement (Eq. 18).\n";
  return out + "\n";
}

std::string optimum_section(const ReportInput& in) {
  const Summary& s = in.summary;
  const Round* b = s.best_round();
  std::string out = "## Optimum parameters\n\n";
  if (!b) return out + "No verified optimum: every verification failed or none ran.\n\n";
  out += "Round " + std::to_string(b->round) +
         ". The interval of a factor is its extent over "
         "the set where the surrogates predict every target within the tolerance, the other "
         "factors compensating; derived quantities have none.\n\n";
  out += table_head({"parameter", "value", "interval low", "interval high"});
  std::vector<std::string> order = s.parameter_names;
  if (order.empty())
    for (const auto& [n, v] : b->optimum)
      order.push_back(n);
  for (const std::string& n : order) {
    const auto v = b->optimum.find(n);
    if (v == b->optimum.end()) continue;
    const auto iv = b->intervals.find(n);
    out += row({code(n), g(v->second), iv != b->intervals.end() ? g(iv->second.first) : "-",
                iv != b->intervals.end() ? g(iv->second.second) : "-"});
  }
  if (!in.parameter_file.empty())
    out += "\nThe calibrated parameter set is in " + code(in.parameter_file) + ".\n";
  return out + "\n";
}

std::string diagnostics_section(const ReportInput& in) {
  std::string out = "## Surrogate diagnostics\n\n";
  if (in.comparisons.empty()) return out + "No surrogate was compared.\n\n";
  out += "R² is the fit to the runs, Q² its leave-one-out counterpart (1 - PRESS / SST): a Q² "
         "well below R² means the surface follows individual runs rather than a trend. RMSE is "
         "sqrt(SSE / n), s the residual standard error.\n\n";
  for (const ResponseComparison& c : in.comparisons) {
    out += "### " + code(c.response) + ": " + c.model + " surrogate of round " +
           std::to_string(c.round) + " (surrogate #" + std::to_string(c.surrogate.value) + ")\n\n";
    if (!c.surface) {
      out += "The surrogate was not loaded.\n\n";
      continue;
    }
    const surrogate::Diagnostics& d = c.surface->diagnostics();
    out += table_head({"runs", "terms", "R²", "adjusted R²", "Q²", "RMSE", "s", "PRESS"});
    out += row({std::to_string(d.runs), std::to_string(d.terms), stat(d.r2), stat(d.r2_adj),
                stat(d.q2), g(d.rmse), g(d.residual_std_error), g(d.press)});
    if (d.lack_of_fit) {
      const surrogate::LackOfFit& l = *d.lack_of_fit;
      out += "\nLack of fit: F = " + g(l.f) + " on (" + std::to_string(l.df_lack) + ", " +
             std::to_string(l.df_pure) + ") degrees of freedom, p = " + p_value(l.p_value) + " (" +
             std::to_string(l.distinct_points) + " distinct points; a small p says the " + c.model +
             " model misses a trend the replicates resolve).\n";
    }
    out += "\n" + table_head({"term", "estimate (coded units)", "std. error", "t", "p"});
    for (const surrogate::Coefficient& k : d.coefficients)
      out += row({code(k.term), g(k.estimate), g(k.std_error), g(k.t_value), p_value(k.p_value)});
    out += "\n";
  }
  return out;
}

std::string parity_section(const ReportInput& in) {
  std::string out = "## Surrogate against simulations\n\n";
  if (in.comparisons.empty()) return out + "No parity data.\n\n";
  out += "Each point is one simulation: its response (x) against the surrogate's prediction at "
         "its parameters (y), as in Fig. 8 of the seed paper. Points on the line y = x are "
         "predicted exactly; the dashed lines are the relative tolerance. Fitted runs show how "
         "well the surface follows its data, leave-one-out predictions how well it predicts a "
         "run it did not see, held-out runs (verification runs, runs outside a trust region) "
         "and validation runs (fresh random points) how well it predicts new simulations.\n\n";
  for (const ResponseComparison& c : in.comparisons) {
    out += "### " + code(c.response) + "\n\n";
    out += "![" + cell(c.response) + ": surrogate against simulations](" +
           parity_file_name(c.response) + ")\n\n";
    std::vector<const ParityPoint*> fitted;
    for (const ParityPoint& p : c.points)
      if (p.fitted()) fitted.push_back(&p);
    const PredictionScore in_fit = score(fitted, false), loo = score(fitted, true);
    out += table_head({"points", "n", "RMSE", "R²", "max abs. error", "mean rel. error"});
    auto line = [&](const std::string& name, const PredictionScore& s) {
      out += row({name, std::to_string(s.n), g(s.rmse), stat(s.r2), g(s.max_abs_error),
                  percent(s.mean_relative_error)});
    };
    line("fitted runs", in_fit);
    line("fitted runs, leave-one-out", loo);
    line("held out", c.held_out);
    if (c.validation.n > 0) line("validation", c.validation);
    out += "\n";
  }
  return out;
}

std::string curve_section(const ReportInput& in) {
  if (!in.curve || in.curve->measured.empty()) return {};
  std::string out =
      "## " + in.curve->title + "\n\n![" + cell(in.curve->title) + "](ec_curve.svg)\n\n";
  if (in.curve->calibrated.empty())
    out += "No calibrated curve: the simulation at the optimum did not give one.\n\n";
  return out;
}

std::string rounds_section(const ReportInput& in) {
  const Summary& s = in.summary;
  std::string out = "## Rounds\n\n";
  if (s.rounds.empty()) return out + "No round was completed.\n\n";
  out += "Round 0 is the initial design over the whole box; each later round is a scaled "
         "design in a trust region around the best optimum so far.\n\n";
  out += table_head({"round", "design", "runs planned", "fitted", "optimiser", "predicted error",
                     "verified error", "verdict"});
  for (const Round& r : s.rounds)
    out += row({std::to_string(r.round), cell(r.design), std::to_string(r.planned),
                std::to_string(r.fitted), optimizer::to_string(r.optimisation.status),
                percent(r.predicted_error),
                r.verified_error ? percent(*r.verified_error) : std::string("-"),
                r.verified_error ? (r.within_tolerance ? "within tolerance" : "rejected")
                                 : "not verified"});
  out +=
      "\nPredicted (surrogate at the round's optimum) and verified (simulated there) values:\n\n";
  std::vector<std::string> head = {"round"};
  for (const TargetSpec& t : in.targets) {
    head.push_back(code(t.response) + " predicted");
    head.push_back(code(t.response) + " verified");
  }
  out += table_head(head);
  for (const Round& r : s.rounds) {
    std::vector<std::string> cells = {std::to_string(r.round)};
    for (const TargetSpec& t : in.targets) {
      const auto p = r.predicted.find(t.response);
      const auto v = r.verified.find(t.response);
      cells.push_back(p != r.predicted.end() ? g(p->second) : "-");
      cells.push_back(v != r.verified.end() ? g(v->second) : "-");
    }
    out += row(cells);
  }
  return out + "\n";
}

std::string failures_section(const ReportInput& in) {
  std::string out = "## Failed runs\n\n";
  if (in.summary.failures.empty()) return out + "None.\n\n";
  out += "Failed runs are dropped from the fits.\n\n" + table_head({"run", "seed", "reason"});
  for (const RunOutcome& f : in.summary.failures)
    out += row({std::to_string(f.id.value), std::to_string(f.seed), cell(f.reason)});
  if (in.summary.replacements.empty()) {
    out += "\nThe fits proceed with the remaining runs (on_failure continue).\n";
    return out + "\n";
  }
  out += "\nThe design is completed (on_failure replace): each failed design run is replaced by "
         "a run with its seed halfway to the centre of its region, at most " +
         std::to_string(kMaxReplacements) + " times, and the fits use the replacements.\n\n" +
         table_head({"round", "failed run", "replacement", "attempt", "outcome"});
  for (const Replacement& r : in.summary.replacements)
    out += row({std::to_string(r.round), std::to_string(r.failed.value),
                std::to_string(r.replacement.value), std::to_string(r.attempt),
                r.done ? "done" : "failed"});
  return out + "\n";
}

} // namespace

std::string parity_file_name(const std::string& response) {
  std::string name = response;
  for (char& c : name) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-';
    if (!ok) c = '_';
  }
  return "parity_" + name + ".svg";
}

std::string parity_svg(const ResponseComparison& c, std::optional<double> tolerance) {
  ParityPlot plot;
  plot.title = c.response + ": " + c.model + " surrogate of round " + std::to_string(c.round);
  plot.x_label = "simulated " + c.response;
  plot.y_label = "predicted " + c.response + " (surrogate)";
  if (tolerance && std::isfinite(*tolerance)) plot.tolerance = tolerance;
  for (std::size_t r = 0; r < std::size(kRoles); ++r) {
    const char* role = kRoles[r];
    PointGroup group;
    group.name = role;
    group.style = r;
    for (const ParityPoint& p : c.points) {
      if (p.role != role) continue;
      group.points.emplace_back(p.simulated, p.predicted);
      group.labels.push_back("run " + std::to_string(p.run.value) + " (" + p.role + ", round " +
                             std::to_string(p.round) + "): simulated " + g(p.simulated) +
                             ", predicted " + g(p.predicted));
    }
    if (!group.points.empty()) plot.groups.push_back(std::move(group));
  }
  return svg_parity(plot);
}

void describe_campaign(ReportInput& in, const Options& options, const Simulator& simulator) {
  in.material = simulator.material();
  in.fidelity = simulator.fidelity();
  in.design = options.design.name;
  in.surrogate = surrogate::to_string(options.surrogate);
  in.optimiser = options.algorithm + " (" + optimizer::to_string(options.objective) +
                 " relative error, aim " +
                 fmt_f(100.0 * options.aim.value_or(options.tolerance / 4.0), 2) + " %)";
  in.tolerance = options.tolerance;
  if (in.targets.empty()) in.targets = options.targets;
}

void write_calibration_report(const std::string& dir, const ReportInput& in) {
  const std::filesystem::path root(dir);
  std::error_code ec;
  std::filesystem::create_directories(root, ec);
  if (ec) throw InputError("cannot create report directory " + dir + ": " + ec.message());

  for (const ResponseComparison& c : in.comparisons)
    write_file(root / parity_file_name(c.response), parity_svg(c, in.tolerance));
  if (in.curve && !in.curve->measured.empty()) {
    LinePlot plot;
    plot.title = in.curve->title;
    plot.x_label = in.curve->x_label;
    plot.y_label = in.curve->y_label;
    plot.series.push_back({in.curve->measured_label, in.curve->measured, true, false});
    if (!in.curve->calibrated.empty())
      plot.series.push_back({in.curve->calibrated_label, in.curve->calibrated, false, true});
    write_file(root / "ec_curve.svg", svg_lines(plot));
  }

  std::string md = "# " + (in.title.empty() ? "Calibration report" : in.title) + "\n\n";
  md += summary_section(in);
  md += provenance_section(in);
  md += targets_section(in);
  md += optimum_section(in);
  md += diagnostics_section(in);
  md += parity_section(in);
  md += curve_section(in);
  md += rounds_section(in);
  md += failures_section(in);
  if (!in.command_line.empty()) md += "## Reproduce\n\n```\n" + in.command_line + "\n```\n\n";
  md += "Written by demcal " + std::string(version()) + " (" + git_revision() + ").\n";
  write_file(root / "report.md", md);
}

} // namespace demcal::calibration
