// Outputs of the mixer experiment: CSV tables, summary.json and SVG plots (docs/mixer.md,
// "Outputs"). The space-time map of the axial concentration (seed Fig. 22) is a heat map that
// util/svg.hpp does not draw; it is written here with the same axis rules (nice ticks).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "demcal/experiments/mixer.hpp"
#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"
#include "demcal/util/svg.hpp"

namespace demcal::experiments {

namespace {

std::string num(double v) {
  return std::isfinite(v) ? fmt_g(v, 8) : "nan";
}

std::ofstream open_out(const std::string& path) {
  std::ofstream out(path);
  if (!out) throw InputError(path + ": cannot write");
  return out;
}

void close_out(std::ofstream& out, const std::string& path) {
  out.close();
  if (!out) throw InputError(path + ": cannot write");
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out = open_out(path);
  out << text;
  close_out(out, path);
}

/// Diverging colour of a concentration in [0, 1]: powder B's end blue, the ideal mix 0.5 white,
/// powder A's end red (ColorBrewer RdBu end points), linear in sRGB.
std::string concentration_colour(double c) {
  if (!std::isfinite(c)) return "#d9d9d9";
  c = std::clamp(c, 0.0, 1.0);
  const double lo[3] = {33, 102, 172}, mid[3] = {247, 247, 247}, hi[3] = {178, 24, 43};
  double rgb[3];
  for (int k = 0; k < 3; ++k)
    rgb[k] = c < 0.5 ? lo[k] + (mid[k] - lo[k]) * (c / 0.5)
                     : mid[k] + (hi[k] - mid[k]) * ((c - 0.5) / 0.5);
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", static_cast<int>(std::lround(rgb[0])),
                static_cast<int>(std::lround(rgb[1])), static_cast<int>(std::lround(rgb[2])));
  return buf;
}

/// Heat map of the axial concentration profiles against mixing time: one column per profile
/// (spanning to the next profile's time), one row per axial bin.
std::string svg_axial_map(const MixerResult& r, const std::string& title) {
  const int W = 720, H = 440, left = 70, right = 120, top = 40, bottom = 55;
  const double pw = W - left - right, ph = H - top - bottom;
  std::vector<const MixerProfileRow*> rows;
  for (const MixerProfileRow& p : r.profiles)
    if (rows.empty() || p.t_s > rows.back()->t_s + 1e-9)
      rows.push_back(&p);
    else
      rows.back() = &p; // the stop's profile replaces the turning one at the same time
  std::ostringstream s;
  s << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" "
       "version=\"1.1\" width=\""
    << W << "\" height=\"" << H << "\" viewBox=\"0 0 " << W << ' ' << H
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
       "fill=\"white\"/>\n<text x=\""
    << W / 2 << "\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">" << xml_escape(title)
    << "</text>\n";
  if (rows.empty() || rows.front()->profile.x.empty()) {
    s << "<text x=\"" << W / 2 << "\" y=\"" << H / 2
      << "\" text-anchor=\"middle\">no profiles</text>\n</svg>\n";
    return s.str();
  }
  const double t_end = rows.size() > 1 ? rows.back()->t_s : 1.0;
  const double t_max = t_end > 0.0 ? t_end : 1.0;
  const std::vector<double>& xs = rows.front()->profile.x;
  const double x0 = xs.front() - 0.5 * (xs.size() > 1 ? xs[1] - xs[0] : 0.01);
  const double x1 = xs.back() + 0.5 * (xs.size() > 1 ? xs[1] - xs[0] : 0.01);
  auto px = [&](double t) { return left + pw * t / t_max; };
  auto py = [&](double x) { return top + ph * (1.0 - (x - x0) / (x1 - x0)); };
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const double ta = rows[k]->t_s;
    const double tb = k + 1 < rows.size() ? rows[k + 1]->t_s : ta + t_max / 50.0;
    const double xa = px(ta), xb = std::min(px(tb), left + pw);
    if (!(xb > xa)) continue;
    for (std::size_t i = 0; i < xs.size(); ++i) {
      const double half = 0.5 * (x1 - x0) / static_cast<double>(xs.size());
      const double ya = py(xs[i] + half), yb = py(xs[i] - half);
      s << "<rect x=\"" << fmt_f(xa, 2) << "\" y=\"" << fmt_f(ya, 2) << "\" width=\""
        << fmt_f(xb - xa + 0.3, 2) << "\" height=\"" << fmt_f(yb - ya + 0.3, 2) << "\" fill=\""
        << concentration_colour(rows[k]->profile.concentration[i]) << "\"/>\n";
    }
  }
  s << "<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << pw << "\" height=\"" << ph
    << "\" fill=\"none\" stroke=\"black\"/>\n";
  const AxisTicks tt = nice_ticks(0.0, t_max, 6);
  for (double t : tt.values) {
    if (t > t_max + 1e-12) continue;
    s << "<line x1=\"" << fmt_f(px(t), 2) << "\" y1=\"" << top + ph << "\" x2=\"" << fmt_f(px(t), 2)
      << "\" y2=\"" << top + ph + 5 << "\" stroke=\"black\"/><text x=\"" << fmt_f(px(t), 2)
      << "\" y=\"" << top + ph + 18 << "\" text-anchor=\"middle\">" << fmt_f(t, tt.decimals)
      << "</text>\n";
  }
  const AxisTicks xt = nice_ticks(x0 * 1e3, x1 * 1e3, 7);
  for (double v : xt.values) {
    if (v < x0 * 1e3 - 1e-9 || v > x1 * 1e3 + 1e-9) continue;
    s << "<line x1=\"" << left - 5 << "\" y1=\"" << fmt_f(py(v * 1e-3), 2) << "\" x2=\"" << left
      << "\" y2=\"" << fmt_f(py(v * 1e-3), 2) << "\" stroke=\"black\"/><text x=\"" << left - 8
      << "\" y=\"" << fmt_f(py(v * 1e-3) + 4, 2) << "\" text-anchor=\"end\">"
      << fmt_f(v, xt.decimals) << "</text>\n";
  }
  s << "<text x=\"" << left + pw / 2 << "\" y=\"" << H - 12
    << "\" text-anchor=\"middle\">mixing time [s]</text>\n<text x=\"18\" y=\"" << top + ph / 2
    << "\" text-anchor=\"middle\" transform=\"rotate(-90 18 " << top + ph / 2
    << ")\">axial position x [mm]</text>\n";
  // Colour bar.
  const double bx = left + pw + 30, bw = 18;
  for (int k = 0; k < 50; ++k) {
    const double c0 = k / 50.0;
    s << "<rect x=\"" << bx << "\" y=\"" << fmt_f(top + ph * (1.0 - (k + 1) / 50.0), 2)
      << "\" width=\"" << bw << "\" height=\"" << fmt_f(ph / 50.0 + 0.3, 2) << "\" fill=\""
      << concentration_colour(c0 + 0.01) << "\"/>\n";
  }
  s << "<rect x=\"" << bx << "\" y=\"" << top << "\" width=\"" << bw << "\" height=\"" << ph
    << "\" fill=\"none\" stroke=\"black\"/>\n";
  for (double c : {0.0, 0.5, 1.0})
    s << "<text x=\"" << bx + bw + 5 << "\" y=\"" << fmt_f(top + ph * (1.0 - c) + 4, 2) << "\">"
      << fmt_f(c, 1) << "</text>\n";
  s << "<text x=\"" << bx + bw / 2 << "\" y=\"" << top - 8
    << "\" text-anchor=\"middle\">A fraction</text>\n</svg>\n";
  return s.str();
}

} // namespace

nlohmann::json mixer_summary_json(const MixerResult& r, const MixerOptions& o, const MixerPowder& a,
                                  const MixerPowder& b) {
  auto jnum = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  auto rsd = [&](const LatticeRsd& l) {
    return nlohmann::json{{"rsd", jnum(l.rsd)},
                          {"mean_concentration", jnum(l.mean_concentration)},
                          {"occupied_cells", l.occupied},
                          {"mean_count", l.mean_count},
                          {"samples", l.samples}};
  };
  nlohmann::json stops = nlohmann::json::array();
  for (const MixerStop& s : r.stops)
    stops.push_back({{"t_s", s.t_s},
                     {"rsd_whole", rsd(s.whole)},
                     {"rsd_central", rsd(s.central)},
                     {"rsd_whole_full_depth", rsd(s.whole_full_depth)},
                     {"rsd_central_full_depth", rsd(s.central_full_depth)},
                     {"rsd_chroma", jnum(s.rsd_chroma)},
                     {"hold", s.settle}});
  nlohmann::json phases = nlohmann::json::array();
  double mixing_wall = 0.0, hold_wall = 0.0;
  for (const MixerPhase& p : r.phases) {
    phases.push_back({{"name", p.name},
                      {"sim_time_s", p.sim_time},
                      {"wall_time_s", p.wall_time},
                      {"detail", p.detail}});
    if (p.name.rfind("mix ", 0) == 0) mixing_wall += p.wall_time;
    if (p.name.rfind("hold ", 0) == 0) hold_wall += p.wall_time;
  }
  double torque = 0.0;
  for (const MixerTorqueRow& t : r.torque)
    torque += t.shaft_Nm;
  if (!r.torque.empty()) torque /= static_cast<double>(r.torque.size());
  nlohmann::json paddles = nlohmann::json::array();
  const std::vector<PaddlePlacement> pads = paddle_layout(o.geometry);
  for (std::size_t k = 0; k < r.pk_paddle.size(); ++k)
    paddles.push_back({{"paddle", k + 1},
                       {"x_mm", pads[k].x * 1e3},
                       {"kinetic_pressure_Pa", jnum(r.pk_paddle[k])},
                       {"points", r.pk_paddle_points[k]}});
  auto powder = [&](const MixerPowder& p, const Ft4Parameters& sim, long n, double m) {
    return nlohmann::json{
        {"name", p.name},
        {"mass_requested_g", p.mass * 1e3},
        {"mass_g", m * 1e3},
        {"pairs", n},
        {"colour_cielab", {{"L", p.colour.L}, {"a", p.colour.a}, {"b", p.colour.b}}},
        {"colour_source", p.colour_source},
        {"parameters", to_json(sim)}};
  };
  nlohmann::json j = {{"experiment", "mlh12_mixer"},
                      {"status", r.ok ? "completed" : "failed"},
                      {"reason", r.reason},
                      {"preset", o.preset},
                      {"seed", o.seed},
                      {"fill_level_percent", r.fill_level_percent},
                      {"rpm", o.rpm},
                      {"omega_rad_s", r.omega},
                      {"powder_a", powder(a, r.parameters_a, r.particles_a, r.mass_a)},
                      {"powder_b", powder(b, r.parameters_b, r.particles_b, r.mass_b)},
                      {"cross_rule", to_string(o.cross_rule)},
                      {"cross_parameters", to_json(r.parameters_cross)},
                      {"meshes", r.mesh_names},
                      {"time_step_s", r.dt},
                      {"rayleigh_time_s", r.rayleigh_time},
                      {"time_step_fraction", r.rayleigh_time > 0.0 ? r.dt / r.rayleigh_time : 0.0},
                      {"steps", r.steps},
                      {"wall_time_s", r.wall_time},
                      {"wall_time_mixing_s", mixing_wall},
                      {"wall_time_holds_s", hold_wall},
                      {"mean_shaft_torque_Nm", torque},
                      {"mean_power_W", torque * r.omega},
                      {"kinetic_pressure_samples", r.pk_samples},
                      {"kinetic_pressure_paddles", paddles},
                      {"stops", stops},
                      {"phases", phases},
                      {"warnings", r.warnings},
                      {"configuration", configuration(o)}};
  return j;
}

void write_mixer_outputs(const MixerResult& r, const MixerOptions& o, const MixerPowder& a,
                         const MixerPowder& b, const std::string& dir,
                         const std::vector<MeasuredRsd>& measured) {
  std::filesystem::create_directories(dir);
  const std::vector<double> pts = o.sampling_points.empty()
                                      ? default_sampling_points(o.geometry.vessel_length)
                                      : o.sampling_points;
  {
    const std::string path = dir + "/rsd.csv";
    std::ofstream out = open_out(path);
    out << "t_s,rsd_whole,rsd_central,rsd_chroma\n";
    for (const MixerStop& s : r.stops)
      out << num(s.t_s) << ',' << num(s.whole.rsd) << ',' << num(s.central.rsd) << ','
          << num(s.rsd_chroma) << '\n';
    close_out(out, path);
  }
  {
    const std::string path = dir + "/samples.csv";
    std::ofstream out = open_out(path);
    out << "t_s,point,x_mm,concentration,L,a,b,chroma\n";
    for (const MixerStop& s : r.stops)
      for (std::size_t k = 0; k < s.samples.size(); ++k) {
        const ScoopSample& q = s.samples[k];
        out << num(s.t_s) << ',' << k + 1 << ',' << num(q.x * 1e3) << ',' << num(q.concentration)
            << ',' << num(q.colour.L) << ',' << num(q.colour.a) << ',' << num(q.colour.b) << ','
            << num(q.chroma) << '\n';
      }
    close_out(out, path);
  }
  {
    const std::string path = dir + "/axial_profile.csv";
    std::ofstream out = open_out(path);
    out << "t_s,stop,x_mm,concentration,line_density_per_m\n";
    for (const MixerProfileRow& p : r.profiles)
      for (std::size_t i = 0; i < p.profile.x.size(); ++i)
        out << num(p.t_s) << ',' << (p.stop ? 1 : 0) << ',' << num(p.profile.x[i] * 1e3) << ','
            << num(p.profile.concentration[i]) << ',' << num(p.profile.line_density[i]) << '\n';
    close_out(out, path);
  }
  {
    const std::string path = dir + "/kinetic_pressure.csv";
    std::ofstream out = open_out(path);
    out << "x_mm,kinetic_pressure_Pa,points\n";
    for (std::size_t i = 0; i < r.pk_axial.size(); ++i)
      out << num(r.pk_x[i] * 1e3) << ',' << num(r.pk_axial[i]) << ',' << r.pk_axial_points[i]
          << '\n';
    close_out(out, path);
  }
  const std::vector<PaddlePlacement> pads = paddle_layout(o.geometry);
  {
    const std::string path = dir + "/kinetic_pressure_paddles.csv";
    std::ofstream out = open_out(path);
    out << "paddle,x_mm,kinetic_pressure_Pa,points\n";
    for (std::size_t k = 0; k < r.pk_paddle.size(); ++k)
      out << k + 1 << ',' << num(pads[k].x * 1e3) << ',' << num(r.pk_paddle[k]) << ','
          << r.pk_paddle_points[k] << '\n';
    close_out(out, path);
  }
  {
    const std::string path = dir + "/planes.csv";
    std::ofstream out = open_out(path);
    out << "t_s,paddle,x_mm,y_mm,z_mm,concentration,solid_fraction\n";
    for (const MixerPlaneRow& p : r.planes)
      for (std::size_t i = 0; i < p.y.size(); ++i)
        out << num(p.t_s) << ',' << p.paddle << ',' << num(p.x * 1e3) << ',' << num(p.y[i] * 1e3)
            << ',' << num(p.z[i] * 1e3) << ',' << num(p.concentration[i]) << ','
            << num(p.solid_fraction[i]) << '\n';
    close_out(out, path);
  }
  {
    const std::string path = dir + "/torque.csv";
    std::ofstream out = open_out(path);
    out << "t_s,angle_rad,shaft_Nm";
    for (const std::string& n : r.mesh_names)
      out << ',' << n << "_Nm";
    out << '\n';
    for (const MixerTorqueRow& t : r.torque) {
      out << num(t.t_s) << ',' << num(t.angle) << ',' << num(t.shaft_Nm);
      for (double v : t.mesh_Nm)
        out << ',' << num(v);
      out << '\n';
    }
    close_out(out, path);
  }
  {
    const std::string path = dir + "/summary.json";
    std::ofstream out = open_out(path);
    out << mixer_summary_json(r, o, a, b).dump(2) << "\n";
    close_out(out, path);
  }
  // Plots.
  LinePlot rsd;
  rsd.title = "RSD against mixing time: " + a.name + " + " + b.name + " (" + o.preset + ")";
  rsd.x_label = "mixing time [s]";
  rsd.y_label = "RSD [-]";
  LineSeries whole{"DEM, whole mixer (Eq. 19)", {}, true, false};
  LineSeries central{"DEM, central region (points 3-6)", {}, true, false};
  LineSeries chroma{"DEM chroma, 8 scoops (Eq. 21)", {}, true, true};
  for (const MixerStop& s : r.stops) {
    whole.points.emplace_back(s.t_s, s.whole.rsd);
    central.points.emplace_back(s.t_s, s.central.rsd);
    chroma.points.emplace_back(s.t_s, s.rsd_chroma);
  }
  rsd.series = {whole, central, chroma};
  if (!measured.empty()) {
    LineSeries m{"measured", {}, true, true}, mc{"measured, central", {}, true, true};
    for (const MeasuredRsd& p : measured) {
      m.points.emplace_back(p.t_s, p.rsd);
      if (std::isfinite(p.rsd_central)) mc.points.emplace_back(p.t_s, p.rsd_central);
    }
    rsd.series.push_back(m);
    if (!mc.points.empty()) rsd.series.push_back(mc);
  }
  write_text(dir + "/rsd.svg", svg_lines(rsd));
  write_text(dir + "/axial_map.svg",
             svg_axial_map(r, "Axial concentration of " + a.name + " against time (seed Fig. 22)"));
  LinePlot pk;
  pk.title = "Time-averaged kinetic pressure (Eqs. 23-24)";
  pk.x_label = "axial position x [mm]";
  pk.y_label = "kinetic pressure [Pa]";
  LineSeries axial{"along the axis", {}, false, false}, per{"per paddle", {}, true, true};
  for (std::size_t i = 0; i < r.pk_axial.size(); ++i)
    axial.points.emplace_back(r.pk_x[i] * 1e3, r.pk_axial[i]);
  for (std::size_t k = 0; k < r.pk_paddle.size(); ++k)
    per.points.emplace_back(pads[k].x * 1e3, r.pk_paddle[k]);
  pk.series = {axial, per};
  write_text(dir + "/kinetic_pressure.svg", svg_lines(pk));
  LinePlot tq;
  tq.title = "Shaft torque (" + fmt_g(o.torque_interval * 1e3, 3) + " ms means)";
  tq.x_label = "mixing time [s]";
  tq.y_label = "torque [N m]";
  LineSeries shaft{"shaft (all meshes)", {}, false, false};
  for (const MixerTorqueRow& t : r.torque)
    shaft.points.emplace_back(t.t_s, t.shaft_Nm);
  tq.series = {shaft};
  write_text(dir + "/torque.svg", svg_lines(tq));
}

} // namespace demcal::experiments
