#pragma once
// A rigid triangle-mesh wall: geometry binned once in its body frame (MeshGrid), moved by the same
// closed-form Motion as the analytic walls. Contacts are found by mapping the sphere centre into
// the body frame, so a moving mesh never misses a particle whatever the cell size (docs/mesh.md).
#include <memory>
#include <string>

#include "demcal/engine/mesh.hpp"
#include "demcal/engine/walls.hpp"

namespace demcal::engine {

struct MeshWall {
  std::string name;
  int material = 0;
  std::shared_ptr<const MeshGrid> grid; // shared: copies of a setup do not copy the mesh
  Motion motion;
  Vec3 torque_point{};
  Vec3 torque_axis{0.0, 0.0, 1.0};

  // Current placement and the last force evaluation's totals (force and torque of particles on
  // the mesh, torque about the moving torque point).
  RigidPose pose;
  Vec3 current_torque_point{};
  double time = 0.0;
  Vec3 force{};
  Vec3 torque{};

  void place(double t) {
    time = t;
    pose = RigidPose::at(motion, t);
    current_torque_point = torque_point + motion.shift(t);
  }
  double axial_torque() const { return dot(torque, torque_axis); }
};

} // namespace demcal::engine
