#pragma once
// Helpers for the AgPlanner / Replanner tests: seeded room scenes and a dense body check of a
// Trajectory against the true world.
#include <algorithm>
#include <cmath>
#include <memory>

#include "henav/plan/trajectory.hpp"
#include "henav/sim/world_gen.hpp"
#include "plan_test_util.hpp"

namespace henav::plan::test {

struct AgScene {
  sim::World world;
  std::unique_ptr<GridMap> grid;
  Eigen::Vector3d start, goal;
};

// The first floor spot near p where a 1 m box fits: scanning y (up to 3 m either side) at p's x,
// then at x offsets of 0.1, 0.2, ... 2 m (nearer first, both sides). p itself when none fits
// (callers should check the spot against the world).
inline Eigen::Vector3d free_floor_spot(const sim::World& w, const Eigen::Vector3d& p) {
  RobotBody big;
  big.box_size = Eigen::Vector3d(1.0, 1.0, 0.2);
  for (int ix = 0; ix <= 40; ++ix) {
    const double dx = 0.1 * ((ix + 1) / 2) * (ix % 2 == 1 ? 1.0 : -1.0);
    for (double dy = 0.0; dy < 3.0; dy += 0.1)
      for (double s : {1.0, -1.0}) {
        const Eigen::Vector3d q(p.x() + dx, p.y() + s * dy, 0.1);
        if (!w.collides(big, Pose::from_xyz_yaw(q, 0.0))) return q;
      }
  }
  return p;
}

// Seeded room (or corridor): start and goal on the floor `half` m either side of the barrier
// (room) or 2 * half ahead of the start (corridor); ground-truth grid around them.
inline AgScene make_ag_scene(sim::WorldKind kind, std::uint64_t seed, double half = 3.5, double y = 0.0) {
  AgScene s;
  s.world = sim::generate_world(kind, seed);
  if (kind == sim::WorldKind::Room) {
    s.start = free_floor_spot(s.world, Eigen::Vector3d(-half, y, 0.1));
    s.goal = free_floor_spot(s.world, Eigen::Vector3d(half, s.start.y(), 0.1));
  } else {
    s.start = Eigen::Vector3d(s.world.start().x(), s.world.start().y(), 0.1);
    s.goal = free_floor_spot(s.world, Eigen::Vector3d(s.start.x() + 2.0 * half, 0.0, 0.1));
  }
  const Aabb region{Eigen::Vector3d(std::min(s.start.x(), s.goal.x()) - 2.0, -10.0, 0.0),
                    Eigen::Vector3d(std::max(s.start.x(), s.goal.x()) + 2.0, 10.0, 2.6)};
  s.grid = grid_from_world(s.world, region);
  return s;
}

struct TrajReport {
  bool collision_free = true;
  double first_collision_t = -1.0;
  double max_vel_axis = 0.0, max_acc_axis = 0.0, max_ground_dz = 0.0, max_z = 0.0;
  int switches = 0;
};

inline TrajReport check_trajectory(const Trajectory& tr, const sim::World& world, const RobotBody& body,
                                   double ground_z = 0.1, double dt = 0.01) {
  TrajReport r;
  Mode prev = tr.sample(tr.start_time()).mode;
  for (double t = tr.start_time(); t <= tr.end_time() + 1e-9; t += dt) {
    const Setpoint s = tr.sample(t);
    if (r.collision_free && world.collides(body, Pose::from_xyz_yaw(s.p, s.yaw))) {
      r.collision_free = false;
      r.first_collision_t = t - tr.start_time();
    }
    r.max_vel_axis = std::max(r.max_vel_axis, s.v.cwiseAbs().maxCoeff());
    r.max_acc_axis = std::max(r.max_acc_axis, s.a.cwiseAbs().maxCoeff());
    r.max_z = std::max(r.max_z, s.p.z());
    if (s.mode == Mode::Ground) r.max_ground_dz = std::max(r.max_ground_dz, std::abs(s.p.z() - ground_z));
    if (s.mode != prev) ++r.switches;
    prev = s.mode;
  }
  return r;
}

}  // namespace henav::plan::test
