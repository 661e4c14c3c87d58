#pragma once
// Writers of a scenario run's outputs (contracts, docs/scenario.md):
//   DIR/summary.json             status, reason, steps, simulated time, wall time, final energies
//                                and their budget (dissipation per mechanism, wall work, residual)
//   DIR/particles.csv            t,id,x,y,z,vx,vy,vz,wx,wy,wz (SI, 12 significant digits)
//   DIR/geometry_<name>.csv      t,fx,fy,fz,tx,ty,tz per wall (force and torque on the wall)
//   DIR/energy.csv               t,kinetic,rotational,elastic,potential,total,normal_damping,
//                                tangential_damping,friction,rolling,plastic,dissipated,wall_work,
//                                residual (when asked)
//   DIR/vtk/snapshot*.vtp, snapshot.pvd  VTK snapshots for ParaView (when asked, docs/vtk.md)
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "demcal/engine/scenario.hpp"

namespace demcal::engine {

class Recorder {
public:
  /// Creates DIR (and parents) and opens the CSV files; InputError if DIR cannot be written.
  Recorder(const std::string& dir, const Scenario& sc, double dt);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Writes whatever is due at the simulation's current step (call after every step and once
  /// before the first).
  void observe(const Simulation& sim);
  void write_summary(const Simulation& sim, const RunSummary& run, const std::string& file) const;
  /// Writes the final VTK snapshot and closes the series (no-op without VTK output).
  void finish(const Simulation& sim);
  /// Records the settle phase's outcome for summary.json ("settle": ended_by, time,
  /// kinetic_energy).
  void set_settle(const SettleResult& s);

private:
  struct FileCloser {
    void operator()(std::FILE* f) const {
      if (f) std::fclose(f);
    }
  };
  using File = std::unique_ptr<std::FILE, FileCloser>;
  std::string dir_;
  OutputOptions opt_;
  long history_every_ = 0;
  File particles_, energy_;
  std::vector<File> walls_;
  std::vector<std::int64_t> ids_; // sorted ids written to particles.csv
  nlohmann::json settle_;
  long vtk_every_ = 0;
  std::unique_ptr<VtkSeries> vtk_;
};

/// A run summary as JSON (what summary.json holds).
nlohmann::json summary_json(const Simulation& sim, const RunSummary& run);

} // namespace demcal::engine
