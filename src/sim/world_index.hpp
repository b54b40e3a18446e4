#pragma once
// Internal acceleration and collision data of a World (FCL stays out of public headers).
#include <cstdint>
#include <memory>
#include <vector>

#include <fcl/geometry/collision_geometry.h>
#include <fcl/math/geometry.h>

#include "henav/core/types.hpp"
#include "henav/sim/world.hpp"

namespace henav::sim::detail {

struct PrimCache {
  double cy = 1.0;  // cos(yaw)
  double sy = 0.0;  // sin(yaw)
  Aabb box;
};

struct FclPiece {
  int primitive = 0;
  std::shared_ptr<fcl::CollisionGeometryd> geometry;
  fcl::Transform3d transform = fcl::Transform3d::Identity();
};

struct WorldIndex {
  std::vector<PrimCache> prims;
  // Uniform xy grid over the union of the bounds and all primitive AABBs; CSR cell lists.
  double gx0 = 0.0, gy0 = 0.0, cell = 0.5;
  int nx = 0, ny = 0;
  std::vector<std::uint32_t> cell_start;  // nx * ny + 1
  std::vector<std::uint32_t> cell_items;
  std::vector<double> cell_top;  // highest AABB top of the cell's primitives (skip rays above it)
  double z_lo = 0.0, z_hi = 0.0;  // vertical extent of all primitives
  std::vector<FclPiece> pieces;
  int ring_segments = 32;
};

}  // namespace henav::sim::detail
