#include "demcal/engine/output.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <unordered_map>

#include "demcal/util/error.hpp"
#include "demcal/util/format.hpp"

namespace demcal::engine {

namespace {
std::FILE* open_csv(const std::string& path, const char* header) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw InputError(path + ": cannot open for writing");
  std::fprintf(f, "%s\n", header);
  return f;
}
} // namespace

Recorder::Recorder(const std::string& dir, const Scenario& sc, double dt)
    : dir_(dir), opt_(sc.output) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir + ": cannot create output directory: " + ec.message());
  history_every_ = opt_.history_steps > 0 ? opt_.history_steps
                   : opt_.history_interval > 0.0
                       ? std::max<long>(1, std::lround(opt_.history_interval / dt))
                       : std::max<long>(1, std::lround(sc.duration / dt / 100.0));
  if (opt_.history != OutputOptions::Select::none) {
    particles_.reset(open_csv(dir + "/particles.csv", "t,id,x,y,z,vx,vy,vz,wx,wy,wz"));
    if (opt_.history == OutputOptions::Select::all) {
      ids_ = sc.setup.particles.id;
      for (const PairParticle& q : sc.setup.pairs)
        ids_.push_back(q.id);
    } else {
      ids_ = opt_.history_ids;
    }
    std::sort(ids_.begin(), ids_.end());
  }
  if (opt_.geometry) {
    for (const Wall& w : sc.setup.walls)
      walls_.emplace_back(open_csv(dir + "/geometry_" + w.name + ".csv", "t,fx,fy,fz,tx,ty,tz"));
    for (const MeshWall& w : sc.setup.meshes)
      walls_.emplace_back(open_csv(dir + "/geometry_" + w.name + ".csv", "t,fx,fy,fz,tx,ty,tz"));
  }
  if (opt_.vtk_steps > 0 || opt_.vtk_interval > 0.0) {
    vtk_every_ = opt_.vtk_steps > 0 ? opt_.vtk_steps
                                    : std::max<long>(1, std::lround(opt_.vtk_interval / dt));
    VtkSeriesOptions vo;
    vo.encoding = opt_.vtk_encoding;
    vo.bodies = opt_.vtk_bodies;
    vo.wall_extent = 2.0 * norm(sc.setup.domain.hi - sc.setup.domain.lo);
    vtk_ = std::make_unique<VtkSeries>(dir + "/vtk", "snapshot", vo);
  }
  if (opt_.energy_steps > 0)
    energy_.reset(open_csv(dir + "/energy.csv",
                           "t,kinetic,rotational,elastic,potential,total,normal_damping,"
                           "tangential_damping,friction,rolling,plastic,dissipated,wall_work,"
                           "residual"));
}

Recorder::~Recorder() = default;

void Recorder::observe(const Simulation& sim) {
  const long step = sim.steps();
  const std::string t = fmt_g(sim.time(), 12);
  if (step % history_every_ == 0) {
    if (particles_) {
      const Bodies& p = sim.bodies();
      std::unordered_map<std::int64_t, std::size_t> slot;
      slot.reserve(p.size());
      for (std::size_t i = 0; i < p.size(); ++i)
        slot[p.id[i]] = i;
      for (std::int64_t id : ids_) {
        const std::size_t i = slot.at(id);
        const Vec3 &x = p.x[i], &v = p.v[i], &w = p.w[i];
        std::fprintf(particles_.get(),
                     "%s,%lld,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g\n", t.c_str(),
                     static_cast<long long>(id), x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z);
      }
    }
    const std::size_t nw = sim.walls().size();
    for (std::size_t k = 0; k < walls_.size(); ++k) {
      const Vec3& f = k < nw ? sim.walls()[k].force : sim.meshes()[k - nw].force;
      const Vec3& tq = k < nw ? sim.walls()[k].torque : sim.meshes()[k - nw].torque;
      std::fprintf(walls_[k].get(), "%s,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g\n", t.c_str(), f.x, f.y,
                   f.z, tq.x, tq.y, tq.z);
    }
  }
  if (vtk_ && step % vtk_every_ == 0) vtk_->write(sim);
  if (opt_.checkpoint_steps > 0 && step > 0 && step % opt_.checkpoint_steps == 0)
    sim.save_checkpoint(dir_ + "/checkpoint.bin");
  if (energy_ && step % opt_.energy_steps == 0) {
    const Energies e = sim.energies();
    std::fprintf(energy_.get(), "%s,%.15g,%.15g,%.15g,%.15g,%.15g", t.c_str(), e.kinetic,
                 e.rotational, e.elastic, e.potential, e.total());
    // The budget columns stay empty when the run does not book it (energy_budget off).
    if (e.budget)
      std::fprintf(energy_.get(), ",%.15g,%.15g,%.15g,%.15g,%.15g,%.15g,%.15g,%.15g\n",
                   e.normal_damping, e.tangential_damping, e.friction, e.rolling, e.plastic,
                   e.dissipated(), e.wall_work, e.residual());
    else
      std::fprintf(energy_.get(), ",,,,,,,,\n");
  }
}

namespace {
/// The energies and their budget (docs/scenario.md): closure is |residual| relative to the energy
/// the budget moved (dissipated plus the magnitude of the wall work).
nlohmann::json energies_json(const Energies& e) {
  nlohmann::json j = {{"kinetic", e.kinetic}, {"rotational", e.rotational},
                      {"elastic", e.elastic}, {"potential", e.potential},
                      {"total", e.total()},   {"budget", e.budget}};
  if (!e.budget) return j;
  const double moved = e.dissipated() + std::abs(e.wall_work);
  j["initial"] = e.initial;
  j["dissipated"] = {{"normal_damping", e.normal_damping},
                     {"tangential_damping", e.tangential_damping},
                     {"friction", e.friction},
                     {"rolling", e.rolling},
                     {"plastic", e.plastic},
                     {"total", e.dissipated()}};
  j["wall_work"] = e.wall_work;
  j["residual"] = e.residual();
  j["closure"] = moved > 0.0 ? std::abs(e.residual()) / moved : 0.0;
  return j;
}
} // namespace

nlohmann::json summary_json(const Simulation& sim, const RunSummary& run) {
  const TimeStepReport& ts = sim.time_step_report();
  nlohmann::json walls = nlohmann::json::array();
  for (const Wall& w : sim.walls())
    walls.push_back({{"name", w.name},
                     {"force", {w.force.x, w.force.y, w.force.z}},
                     {"torque", {w.torque.x, w.torque.y, w.torque.z}},
                     {"axial_torque", w.axial_torque()}});
  for (const MeshWall& w : sim.meshes())
    walls.push_back({{"name", w.name},
                     {"type", "mesh"},
                     {"triangles", w.grid->mesh().faces.size()},
                     {"force", {w.force.x, w.force.y, w.force.z}},
                     {"torque", {w.torque.x, w.torque.y, w.torque.z}},
                     {"axial_torque", w.axial_torque()}});
  return {{"status", to_string(run.status)},
          {"reason", run.reason},
          {"steps", run.steps},
          {"simulated_time", run.time},
          {"wall_time", run.wall_seconds},
          {"energies", energies_json(run.energies)},
          {"particles", sim.bodies().size()},
          {"spheres", sim.particles().size()},
          {"threads", run.threads},
          {"neighbor_builds", run.neighbor_builds},
          {"time_step",
           {{"dt", ts.dt},
            {"rayleigh_time", ts.rayleigh_time},
            {"rayleigh_fraction", ts.rayleigh_fraction},
            {"contact_time", ts.contact_time},
            {"contact_fraction", ts.contact_fraction},
            {"reference_speed", ts.reference_speed}}},
          {"walls", walls},
          {"demcal_version", version()},
          {"git_revision", git_revision()}};
}

void Recorder::finish(const Simulation& sim) {
  if (!vtk_) return;
  vtk_->write(sim); // the final state (no-op if already written at this step)
  vtk_->finish();
}

void Recorder::set_settle(const SettleResult& s) {
  settle_ = {{"ended_by", s.ended_by},
             {"time", s.time},
             {"kinetic_energy", s.kinetic_energy},
             {"steps", s.run.steps},
             {"wall_time", s.run.wall_seconds}};
}

void Recorder::write_summary(const Simulation& sim, const RunSummary& run,
                             const std::string& file) const {
  std::ofstream out(dir_ + "/" + file);
  if (!out) throw InputError(dir_ + "/" + file + ": cannot open for writing");
  if (opt_.checkpoint_steps > 0) sim.save_checkpoint(dir_ + "/checkpoint.bin");
  nlohmann::json j = summary_json(sim, run);
  if (!settle_.is_null()) j["settle"] = settle_;
  out << j.dump(2) << "\n";
}

} // namespace demcal::engine
