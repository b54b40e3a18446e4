#pragma once
// The one world -> map rule of the henav::plan tests and benchmarks (tests/unit/plan and
// benchmarks/plan include it), so every planning scene is mapped alike: which cells are set,
// the voxel rule (Overlap) and the floor handling. GridMap scenes (plan_test_util.hpp
// grid_from_world) follow the same floor rule.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>

#include <Eigen/Core>

#include "henav/core/types.hpp"
#include "henav/map/local_map.hpp"
#include "henav/sim/world.hpp"

namespace henav::plan::test {

// Region snapped outward to whole cells.
inline Aabb snap_region(const Aabb& r, double res) {
  Aabb s;
  for (int a = 0; a < 3; ++a) {
    s.min[a] = std::floor(r.min[a] / res + 1e-9) * res;
    s.max[a] = std::ceil(r.max[a] / res - 1e-9) * res;
  }
  return s;
}

// THE world -> LocalMap rule of the plan tests and benchmarks (one place, so every scene is
// mapped alike): every cell of the window whose centre lies between the floor and the ceiling
// is set from the world's voxels (Overlap rule): Occupied or observed Free. Cells below the
// floor or above the ceiling are left to the map's own floor/ceiling rule (they read Occupied
// but are not inflated: marking solid floor cells would inflate the floor into the ground
// robot's layer, body centre z = 0.1). Returns the number of occupied cells set.
inline std::size_t fill_local_map_from_world(map::LocalMap& m, const sim::World& world) {
  const map::LocalMapOptions& o = m.options();
  Aabb r = m.bounds();
  r.min.z() = std::max(o.floor_height, r.min.z());
  r.max.z() = std::min(o.ceiling_height, r.max.z());
  if (!(r.max.z() > r.min.z())) return 0;
  const sim::VoxelGrid v = world.voxelize(m.resolution(), snap_region(r, m.resolution()), sim::VoxelRule::Overlap);
  std::size_t occupied = 0;
  for (int k = 0; k < v.nz; ++k)
    for (int j = 0; j < v.ny; ++j)
      for (int i = 0; i < v.nx; ++i) {
        const Eigen::Vector3d c = v.centre(i, j, k);
        if (c.z() < o.floor_height || c.z() > o.ceiling_height) continue;
        const bool occ = v.occupied(i, j, k);
        occupied += occ ? 1 : 0;
        m.set_cell(c, occ ? map::CellState::Occupied : map::CellState::Free);
      }
  return occupied;
}

// A LocalMap (HE-Nav defaults, 0.1 m inflation) whose window is centred on `centre` with `size`
// (default: LocalMapOptions' 12.8 x 12.8 x 3.2 m), filled by fill_local_map_from_world.
inline std::unique_ptr<map::LocalMap> local_map_from_world(const sim::World& world, const Eigen::Vector3d& centre,
                                                           const Eigen::Vector3d& size = map::LocalMapOptions{}.size) {
  map::LocalMapOptions o;
  o.size = size;
  auto m = std::make_unique<map::LocalMap>(o, centre);
  fill_local_map_from_world(*m, world);
  return m;
}

}  // namespace henav::plan::test
