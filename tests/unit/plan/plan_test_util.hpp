#pragma once
// Shared helpers for the henav::plan tests: a small dense OccupancyQuery grid (GridMap) filled from
// a sim::World, a LocalMap filled from a World, hand-built box worlds, and a path checker that
// verifies a searched path against the true world with World::collides.
#include "test_seed.hpp"
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "henav/core/robot_body.hpp"
#include "henav/core/types.hpp"
#include "henav/map/local_map.hpp"
#include "henav/map/occupancy_query.hpp"
#include "henav/plan/hybrid_astar.hpp"
#include "henav/sim/world.hpp"
#include "plan_scene.hpp"

namespace henav::plan::test {

// Seed from HENAV_TEST_SEED (print it with SCOPED_TRACE), default 12345.
inline std::uint64_t test_seed(std::uint64_t fallback = 12345u) {
  return henav_test::seed_from_env(fallback);
}

// Dense grid over `region` with cells aligned to multiples of the resolution (as LocalMap), cube
// inflation of `inflation_cells`, and LocalMap's floor/ceiling rule (points below the floor or
// above the ceiling are Occupied, not inflated). Cells default to Free; outside the region is
// Unknown.
class GridMap final : public map::OccupancyQuery {
 public:
  GridMap(const Aabb& region, double res = 0.1, int inflation_cells = 1, double floor = 0.0, double ceiling = 2.5)
      : res_(res), infl_(inflation_cells), floor_(floor), ceiling_(ceiling) {
    for (int a = 0; a < 3; ++a) {
      lo_[a] = static_cast<int>(std::floor(region.min[a] / res + 1e-9));
      n_[a] = std::max(1, static_cast<int>(std::ceil(region.max[a] / res - 1e-9)) - lo_[a]);
    }
    const std::size_t cells = static_cast<std::size_t>(n_[0]) * n_[1] * n_[2];
    state_.assign(cells, map::CellState::Free);
    inflated_.assign(cells, 0);
  }

  void set(const Eigen::Vector3i& g, map::CellState s) {
    const std::ptrdiff_t i = index(g);
    if (i >= 0) state_[static_cast<std::size_t>(i)] = s;
  }
  // Marks every cell meeting the open box (min, max).
  void fill_box(const Eigen::Vector3d& min, const Eigen::Vector3d& max, map::CellState s = map::CellState::Occupied) {
    Eigen::Vector3i a, b;
    for (int k = 0; k < 3; ++k) {
      a[k] = static_cast<int>(std::floor(min[k] / res_ + 1e-9));
      b[k] = static_cast<int>(std::ceil(max[k] / res_ - 1e-9)) - 1;
    }
    for (int z = a.z(); z <= b.z(); ++z)
      for (int y = a.y(); y <= b.y(); ++y)
        for (int x = a.x(); x <= b.x(); ++x) set({x, y, z}, s);
  }
  // Recomputes the inflation layer; call after editing.
  void finalize() {
    std::fill(inflated_.begin(), inflated_.end(), 0);
    for (int z = 0; z < n_[2]; ++z)
      for (int y = 0; y < n_[1]; ++y)
        for (int x = 0; x < n_[0]; ++x) {
          if (state_[flat(x, y, z)] != map::CellState::Occupied) continue;
          for (int dz = -infl_; dz <= infl_; ++dz)
            for (int dy = -infl_; dy <= infl_; ++dy)
              for (int dx = -infl_; dx <= infl_; ++dx) {
                const int X = x + dx, Y = y + dy, Z = z + dz;
                if (X < 0 || Y < 0 || Z < 0 || X >= n_[0] || Y >= n_[1] || Z >= n_[2]) continue;
                inflated_[flat(X, Y, Z)] = 1;
              }
        }
  }

  double resolution() const override { return res_; }
  Aabb bounds() const override {
    Aabb b;
    for (int a = 0; a < 3; ++a) {
      b.min[a] = lo_[a] * res_;
      b.max[a] = (lo_[a] + n_[a]) * res_;
    }
    return b;
  }
  map::CellState state(const Eigen::Vector3d& p, map::Predictions = map::Predictions::Include) const override {
    if (p.z() < floor_ || p.z() > ceiling_) return map::CellState::Occupied;
    const std::ptrdiff_t i = index(cell(p));
    return i < 0 ? map::CellState::Unknown : state_[static_cast<std::size_t>(i)];
  }
  bool is_occupied_inflated(const Eigen::Vector3d& p, map::Predictions = map::Predictions::Include) const override {
    ++queries;
    if (p.z() < floor_ || p.z() > ceiling_) return true;
    const std::ptrdiff_t i = index(cell(p));
    return i >= 0 && inflated_[static_cast<std::size_t>(i)] != 0;
  }
  bool ray_blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool inflated,
                   map::Predictions pr = map::Predictions::Include, Eigen::Vector3d* hit = nullptr) const override {
    const int n = std::max(1, static_cast<int>(std::ceil((to - from).norm() / (0.25 * res_))));
    for (int k = 0; k <= n; ++k) {
      const Eigen::Vector3d p = from + (to - from) * (static_cast<double>(k) / n);
      const bool b = inflated ? is_occupied_inflated(p, pr) : state(p, pr) == map::CellState::Occupied;
      if (b) {
        if (hit) *hit = (cell(p).cast<double>().array() + 0.5) * res_;
        return true;
      }
    }
    return false;
  }

  mutable std::size_t queries = 0;  // is_occupied_inflated calls (test statistics)

 private:
  Eigen::Vector3i cell(const Eigen::Vector3d& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() / res_)), static_cast<int>(std::floor(p.y() / res_)),
                           static_cast<int>(std::floor(p.z() / res_)));
  }
  std::size_t flat(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * n_[1] + static_cast<std::size_t>(y)) * n_[0] + static_cast<std::size_t>(x);
  }
  std::ptrdiff_t index(const Eigen::Vector3i& g) const {
    const int x = g.x() - lo_[0], y = g.y() - lo_[1], z = g.z() - lo_[2];
    if (x < 0 || y < 0 || z < 0 || x >= n_[0] || y >= n_[1] || z >= n_[2]) return -1;
    return static_cast<std::ptrdiff_t>(flat(x, y, z));
  }

  double res_;
  int infl_;
  double floor_, ceiling_;
  int lo_[3] = {0, 0, 0};
  int n_[3] = {1, 1, 1};
  std::vector<map::CellState> state_;
  std::vector<std::uint8_t> inflated_;
};

// The ground-truth occupancy of `world` over `region` (z from 0), Overlap rule, inflated.
inline std::unique_ptr<GridMap> grid_from_world(const sim::World& world, const Aabb& region, double res = 0.1,
                                                int inflation_cells = 1, double ceiling = 2.5) {
  Aabb r = snap_region(region, res);
  r.min.z() = 0.0;
  auto grid = std::make_unique<GridMap>(r, res, inflation_cells, 0.0, ceiling);
  const sim::VoxelGrid v = world.voxelize(res, r, sim::VoxelRule::Overlap);
  for (int k = 0; k < v.nz; ++k)
    for (int j = 0; j < v.ny; ++j)
      for (int i = 0; i < v.nx; ++i) {
        if (!v.occupied(i, j, k)) continue;
        const Eigen::Vector3d c = v.centre(i, j, k);
        grid->set(Eigen::Vector3i(static_cast<int>(std::floor(c.x() / res)), static_cast<int>(std::floor(c.y() / res)),
                                  static_cast<int>(std::floor(c.z() / res))),
                  map::CellState::Occupied);
      }
  grid->finalize();
  return grid;
}

// A hand-built world of axis-aligned walls (boxes given by min/max corners).
struct BoxSpec {
  Eigen::Vector3d min, max;
};
inline sim::World box_world(const std::vector<BoxSpec>& boxes, const Aabb& bounds) {
  sim::WorldSpec spec;
  spec.kind = sim::WorldKind::Custom;
  spec.bounds = bounds;
  for (const BoxSpec& b : boxes)
    spec.obstacles.push_back(sim::Primitive::box(sim::SemanticClass::Wall, 0.5 * (b.min + b.max), 0.5 * (b.max - b.min)));
  return sim::World(spec);
}

struct PathReport {
  bool collision_free = true;
  double first_collision_t = -1.0;
  Eigen::Vector3d first_collision_p = Eigen::Vector3d::Zero();
  double max_vel_axis = 0.0;      // max |v_i| over samples
  double max_acc_axis = 0.0;      // max |a_i| over samples
  double max_ground_dz = 0.0;     // max |z - ground| over ground samples
  double max_ground_vz = 0.0;
  double worst_heading_excess = 0.0;  // rad beyond the allowed heading change on the ground
  double max_z = 0.0;
  double aerial_time = 0.0;
  double ground_time = 0.0;
  double max_pos_jump = 0.0;      // max |p_i+1 - p_i| between consecutive dense samples
  int switches = 0;
  std::vector<PathSample> samples;
};

// Densely samples `r` (dt) and checks the body against the true world, the limits, the floor
// confinement and the heading continuity of ground motion (heading changes at most
// max(max_yaw_rate, turn_in_place_rate) * dt while moving faster than stopped_speed).
inline PathReport check_path(const SearchResult& r, const sim::World& world, const RobotBody& body,
                             const HybridAStarParams& params, double dt = 0.01) {
  PathReport rep;
  rep.samples = r.sample(dt);
  const double ground = params.floor_height + body.half_height();
  const double rate = std::max(params.max_yaw_rate, params.turn_in_place_rate);
  double last_yaw = std::nan(""), last_t = 0.0;
  for (std::size_t i = 0; i < rep.samples.size(); ++i) {
    const PathSample& s = rep.samples[i];
    if (rep.collision_free && world.collides(body, Pose::from_xyz_yaw(s.p, s.yaw))) {
      rep.collision_free = false;
      rep.first_collision_t = s.t;
      rep.first_collision_p = s.p;
    }
    rep.max_vel_axis = std::max(rep.max_vel_axis, s.v.cwiseAbs().maxCoeff());
    rep.max_acc_axis = std::max(rep.max_acc_axis, s.a.cwiseAbs().maxCoeff());
    rep.max_z = std::max(rep.max_z, s.p.z());
    if (i > 0) {
      const double d = s.t - rep.samples[i - 1].t;
      (rep.samples[i - 1].mode == Mode::Aerial ? rep.aerial_time : rep.ground_time) += d;
      if (s.mode != rep.samples[i - 1].mode) ++rep.switches;
      rep.max_pos_jump = std::max(rep.max_pos_jump, (s.p - rep.samples[i - 1].p).norm());
    }
    if (s.mode == Mode::Ground) {
      rep.max_ground_dz = std::max(rep.max_ground_dz, std::abs(s.p.z() - ground));
      rep.max_ground_vz = std::max(rep.max_ground_vz, std::abs(s.v.z()));
      if (s.v.head<2>().norm() > params.stopped_speed) {
        const double y = std::atan2(s.v.y(), s.v.x());
        if (std::isfinite(last_yaw)) {
          double dyaw = std::remainder(y - last_yaw, 2.0 * 3.14159265358979323846);
          rep.worst_heading_excess = std::max(rep.worst_heading_excess, std::abs(dyaw) - rate * (s.t - last_t) - 0.06);
        }
        last_yaw = y;
        last_t = s.t;
      }
    } else {
      last_yaw = std::nan("");  // heading is free in the air
    }
  }
  return rep;
}

}  // namespace henav::plan::test
