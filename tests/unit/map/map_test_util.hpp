#pragma once
// Shared helpers for the henav::map tests.
#include "test_seed.hpp"
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <random>
#include <tuple>

#include <Eigen/Core>

#include "henav/core/camera.hpp"
#include "henav/core/types.hpp"
#include "henav/map/local_map.hpp"

namespace henav::map::test {

// Seed from HENAV_TEST_SEED (printed by the tests on failure), default 12345.
inline std::uint32_t test_seed() {
  return static_cast<std::uint32_t>(henav_test::seed_from_env(12345u));
}

inline float logit(double p) { return static_cast<float>(std::log(p / (1.0 - p))); }

// Camera pose of a robot at `position` with `yaw`, using the original camera mounting.
inline Pose camera_pose(const Eigen::Vector3d& position, double yaw) {
  return Pose::from_xyz_yaw(position, yaw) * camera_to_body();
}

// A depth image where every pixel sees `depth` (a wall perpendicular to the optical axis).
inline DepthImage flat_depth(const CameraIntrinsics& k, float depth) {
  DepthImage img(k.width, k.height);
  for (float& d : img.depth) d = depth;
  return img;
}

// Small map for exhaustive checks: 3.2 x 3.2 x 1.6 m, z following the centre.
inline LocalMapOptions small_options(double inflation = 0.1) {
  LocalMapOptions o;
  o.size = Eigen::Vector3d(3.2, 3.2, 1.6);
  o.follow_z = true;
  o.floor_height = -100.0;
  o.ceiling_height = 100.0;
  o.inflation_radius = inflation;
  return o;
}

using Key = std::tuple<int, int, int>;
inline Key key(const Eigen::Vector3i& g) { return {g.x(), g.y(), g.z()}; }

// Naive reference: is any occupied cell within Chebyshev distance r of g?
inline bool naive_inflated(const std::map<Key, CellState>& cells, const Eigen::Vector3i& g, int r) {
  for (int dx = -r; dx <= r; ++dx)
    for (int dy = -r; dy <= r; ++dy)
      for (int dz = -r; dz <= r; ++dz) {
        auto it = cells.find({g.x() + dx, g.y() + dy, g.z() + dz});
        if (it != cells.end() && it->second == CellState::Occupied) return true;
      }
  return false;
}

}  // namespace henav::map::test
