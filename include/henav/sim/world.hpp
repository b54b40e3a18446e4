#pragma once
// A simulated world: a floor at z = 0 (solid below), a set of primitives with semantic classes,
// bounds, and a start and goal. Queries: exact raycasts with occlusion (accelerated by a
// uniform 2D xy grid), robot collision (FCL) and voxelisation. A World is immutable after
// construction and safe to query from several threads; copies share the acceleration data.
#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "henav/core/robot_body.hpp"
#include "henav/core/types.hpp"
#include "henav/export.hpp"
#include "henav/sim/primitive.hpp"
#include "henav/sim/voxel_grid.hpp"

namespace henav::sim {

enum class WorldKind : std::uint8_t { Room = 0, Corridor, Forest, Custom };

HENAV_API std::string_view to_string(WorldKind kind) noexcept;

// Everything a world is made of. Generators fill it in; tests may build one by hand.
struct WorldSpec {
  WorldKind kind = WorldKind::Custom;
  std::uint64_t seed = 0;       // the seed asked for
  std::uint64_t used_seed = 0;  // the seed of the draw that was kept (differs when reseeds > 0)
  int reseeds = 0;              // redraws because the path proof failed
  Aabb bounds;                  // the region the generator filled (z from 0 to the top)
  std::vector<Primitive> obstacles;
  Eigen::Vector3d start = Eigen::Vector3d::Zero();  // body centre on the ground
  Eigen::Vector3d goal = Eigen::Vector3d::Zero();
};

struct RayHit {
  static constexpr int kFloor = -1;
  double distance = 0.0;  // along the normalised direction
  SemanticClass cls = SemanticClass::Empty;
  int primitive = kFloor;  // index into obstacles(), or kFloor
};

namespace detail {
struct WorldIndex;  // acceleration grid and collision shapes (defined in src/sim)
}

class HENAV_API World {
 public:
  World();  // an empty Custom world (floor only), bounds 0
  // Throws henav::Error(InvalidArgument) when a primitive is invalid or a value is not finite.
  explicit World(WorldSpec spec);

  const WorldSpec& spec() const { return spec_; }
  WorldKind kind() const { return spec_.kind; }
  std::uint64_t seed() const { return spec_.seed; }
  std::uint64_t used_seed() const { return spec_.used_seed; }
  int reseeds() const { return spec_.reseeds; }
  const Aabb& bounds() const { return spec_.bounds; }
  const std::vector<Primitive>& obstacles() const { return spec_.obstacles; }
  const Eigen::Vector3d& start() const { return spec_.start; }
  const Eigen::Vector3d& goal() const { return spec_.goal; }
  // The start position, yawed towards the goal.
  Pose start_pose() const;

  // Nearest hit within max_range along `dir` (need not be unit), floor included. No allocation.
  std::optional<RayHit> raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_range) const;
  // Whether the body at `pose` intersects an obstacle (FCL) or goes below the floor (exact).
  // Touching the floor (resting on it) is not a collision.
  bool collides(const RobotBody& body, const Pose& pose) const;
  // Classes of the voxels of `region` (snapped outward to whole voxels from region.min).
  // Where primitives overlap, the lowest index wins; obstacles win over the floor.
  VoxelGrid voxelize(double resolution, const Aabb& region, VoxelRule rule = VoxelRule::Overlap) const;
  // Stable 64-bit FNV-1a hash of kind, seeds, bounds, start, goal and every primitive's fields.
  std::uint64_t hash() const;

 private:
  WorldSpec spec_;
  std::shared_ptr<const detail::WorldIndex> index_;
};

}  // namespace henav::sim
