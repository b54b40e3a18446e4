#include <gtest/gtest.h>

#include <cmath>

#include "henav/core/error.hpp"
#include "henav/sim/world.hpp"

using Eigen::Vector3d;
using henav::Aabb;
using namespace henav::sim;

namespace {
World single(const Primitive& p) {
  WorldSpec s;
  s.obstacles.push_back(p);
  return World(s);
}
Aabb box(const Vector3d& lo, const Vector3d& hi) {
  Aabb a;
  a.min = lo;
  a.max = hi;
  return a;
}
constexpr double kPi = 3.14159265358979323846;
}  // namespace

TEST(Voxel, SingleBoxCellCounts) {
  // Box [0.07, 0.93]^2 x [0.07, 0.93] in a 1 m cube of 0.1 m voxels.
  const World w = single(Primitive::box(SemanticClass::Pillar, {0.5, 0.5, 0.5}, {0.43, 0.43, 0.43}));
  const VoxelGrid centre = w.voxelize(0.1, box({0, 0, 0}, {1, 1, 1}), VoxelRule::Centre);
  EXPECT_EQ(centre.nx, 10);
  EXPECT_EQ(centre.nz, 10);
  EXPECT_EQ(centre.count_occupied(), 8u * 8u * 8u);  // centres 0.15 .. 0.85
  const VoxelGrid overlap = w.voxelize(0.1, box({0, 0, 0}, {1, 1, 1}), VoxelRule::Overlap);
  EXPECT_EQ(overlap.count_occupied(), 1000u);  // every voxel meets the box
  EXPECT_EQ(overlap.count(SemanticClass::Pillar), 1000u);
  EXPECT_FALSE(centre.occupied(0, 0, 0));
  EXPECT_TRUE(centre.occupied(1, 1, 1));
  // Larger region: nothing outside the box's voxels.
  const VoxelGrid big = w.voxelize(0.1, box({-1, -1, 0}, {2, 2, 2}), VoxelRule::Overlap);
  EXPECT_EQ(big.count_occupied(), 1000u);
}

TEST(Voxel, RotatedBoxOverlapIsExact) {
  // A 45-degree square: the overlap count must match a dense point-sampled estimate from above.
  const auto p = Primitive::box(SemanticClass::Wall, {0, 0, 0.5}, {0.5, 0.5, 0.5}, kPi / 4);
  const VoxelGrid g = single(p).voxelize(0.1, box({-1, -1, 0}, {1, 1, 1}), VoxelRule::Overlap);
  int sampled = 0, unsampled = 0;
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) {
      bool hit = false;
      for (int a = 1; a < 40 && !hit; ++a)
        for (int b = 1; b < 40 && !hit; ++b)
          hit = p.signed_distance(g.voxel_box(i, j, 0).min + Vector3d(0.1 * a / 40, 0.1 * b / 40, 0.05)) < 0;
      if (hit) {
        ++sampled;
        ASSERT_TRUE(g.occupied(i, j, 0)) << i << ' ' << j;
      } else if (g.occupied(i, j, 0)) {
        ++unsampled;  // a sliver smaller than the sampling step
      }
    }
  EXPECT_GT(sampled, 100);  // the square's area is 100 voxels
  EXPECT_LE(unsampled, 8);
}

TEST(Voxel, FloorBelowZeroAndObstaclesWin) {
  const World w = single(Primitive::box(SemanticClass::Pillar, {0.5, 0.5, 0.5}, {0.5, 0.5, 0.5}));
  const VoxelGrid g = w.voxelize(0.1, box({0, 0, -0.3}, {1, 1, 0.5}), VoxelRule::Overlap);
  EXPECT_EQ(g.nz, 8);
  EXPECT_EQ(g.count(SemanticClass::Floor), 3u * 100u);
  EXPECT_EQ(g.count(SemanticClass::Pillar), 5u * 100u);
  EXPECT_EQ(g.at(0, 0, 0), SemanticClass::Floor);
  EXPECT_EQ(g.at(0, 0, 3), SemanticClass::Pillar);
  const VoxelGrid empty = World().voxelize(0.1, box({0, 0, 0}, {1, 1, 1}));
  EXPECT_EQ(empty.count_occupied(), 0u);
}

TEST(Voxel, LowestIndexWinsWhereShapesOverlap) {
  WorldSpec s;
  s.obstacles.push_back(Primitive::box(SemanticClass::Wall, {0.5, 0.5, 0.5}, {0.5, 0.5, 0.5}));
  s.obstacles.push_back(Primitive::sphere(SemanticClass::Canopy, {1.0, 0.5, 0.5}, 0.3));
  const VoxelGrid g = World(s).voxelize(0.1, box({0, 0, 0}, {2, 1, 1}));
  EXPECT_EQ(g.at(9, 5, 5), SemanticClass::Wall);
  EXPECT_EQ(g.at(11, 5, 5), SemanticClass::Canopy);
}

TEST(Voxel, ThinRingIsWatertight) {
  // Tube (0.05 m) thinner than a voxel: every centre-circle point must fall in an occupied voxel.
  const auto ring = Primitive::ring(SemanticClass::Ring, {0.03, 0.01, 0.8}, 0.8, 0.05, 0.3);
  const VoxelGrid g = single(ring).voxelize(0.1, box({-1.5, -1.5, 0}, {1.5, 1.5, 2}));
  EXPECT_GT(g.count(SemanticClass::Ring), 100u);
  const Vector3d u(-std::sin(0.3), std::cos(0.3), 0);
  for (int i = 0; i < 2000; ++i) {
    const double phi = 2 * kPi * i / 2000;
    const Vector3d q = ring.centre + ring.radius * (std::cos(phi) * u + Vector3d(0, 0, std::sin(phi)));
    const Vector3d f = (q - g.origin) / g.resolution;
    ASSERT_TRUE(g.occupied(static_cast<int>(f.x()), static_cast<int>(f.y()), static_cast<int>(f.z()))) << phi;
  }
  // And the hole stays free.
  const Vector3d hole = (ring.centre - g.origin) / g.resolution;
  EXPECT_FALSE(g.occupied(static_cast<int>(hole.x()), static_cast<int>(hole.y()), static_cast<int>(hole.z())));
}

TEST(Voxel, RejectsBadArguments) {
  const World w;
  EXPECT_THROW(w.voxelize(0.0, box({0, 0, 0}, {1, 1, 1})), henav::Error);
  EXPECT_THROW(w.voxelize(0.1, box({0, 0, 0}, {0, 1, 1})), henav::Error);
}
