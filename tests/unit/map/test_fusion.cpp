#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "henav/core/error.hpp"
#include "henav/map/local_map.hpp"
#include "map_test_util.hpp"

namespace henav::map {
namespace {

using test::camera_pose;
using test::flat_depth;
using test::logit;

// Robot at (0, 0, 1) looking along +x at a wall 3.05 m ahead.
class MapFusionWall : public ::testing::Test {
 protected:
  CameraIntrinsics k;
  LocalMap map;
  Pose pose = camera_pose(Eigen::Vector3d(0.0, 0.0, 1.0), 0.0);
};

TEST_F(MapFusionWall, FlatWallOccupiedInFrontFreeBehindUnknown) {
  const DepthImage img = flat_depth(k, 3.05f);
  FusionStats st;
  for (int i = 0; i < 3; ++i) st = map.insert_depth_image(img, k, pose);
  EXPECT_GT(st.points_used, 10000u);
  EXPECT_EQ(st.invalid_depths, 0u);
  EXPECT_GT(st.cells_updated, 1000u);
  for (double y : {-1.0, -0.35, 0.05, 0.55, 1.5})
    for (double z : {0.35, 1.05, 1.75}) {
      EXPECT_EQ(map.state(Eigen::Vector3d(3.05, y, z)), CellState::Occupied) << y << " " << z;
      for (double x = 0.35; x < 2.9; x += 0.1)
        EXPECT_EQ(map.state(Eigen::Vector3d(x, y * x / 3.05, 1.0 + (z - 1.0) * x / 3.05)), CellState::Free)
            << x << " " << y << " " << z;
      EXPECT_EQ(map.state(Eigen::Vector3d(3.35, y, z)), CellState::Unknown);
      EXPECT_EQ(map.state(Eigen::Vector3d(4.5, y, z)), CellState::Unknown);
    }
  // Behind the camera nothing was seen.
  EXPECT_EQ(map.state(Eigen::Vector3d(-1.0, 0.0, 1.0)), CellState::Unknown);
  // Inflated one cell in front of the wall.
  EXPECT_TRUE(map.is_occupied_inflated(Eigen::Vector3d(2.95, 0.05, 1.05)));
  EXPECT_FALSE(map.is_occupied_inflated(Eigen::Vector3d(2.85, 0.05, 1.05)));
}

TEST_F(MapFusionWall, ThreeHitsMakeAnUnknownCellOccupied) {
  const DepthImage img = flat_depth(k, 3.05f);
  const Eigen::Vector3d wall(3.05, 0.05, 1.05), before(2.05, 0.05, 1.05);
  map.insert_depth_image(img, k, pose);
  ASSERT_TRUE(map.log_odds(wall).has_value());
  EXPECT_FLOAT_EQ(*map.log_odds(wall), logit(0.65));
  EXPECT_FLOAT_EQ(*map.log_odds(before), logit(0.35));
  EXPECT_EQ(map.state(wall), CellState::Free);  // 0.62 < logit(0.8) = 1.39
  map.insert_depth_image(img, k, pose);
  EXPECT_EQ(map.state(wall), CellState::Free);
  map.insert_depth_image(img, k, pose);
  EXPECT_EQ(map.state(wall), CellState::Occupied);
}

TEST_F(MapFusionWall, LogOddsAreClamped) {
  const DepthImage img = flat_depth(k, 3.05f);
  for (int i = 0; i < 20; ++i) map.insert_depth_image(img, k, pose);
  EXPECT_FLOAT_EQ(*map.log_odds(Eigen::Vector3d(3.05, 0.05, 1.05)), logit(0.90));
  EXPECT_FLOAT_EQ(*map.log_odds(Eigen::Vector3d(2.05, 0.05, 1.05)), logit(0.12));
  // Saturated occupied needs two misses to become free: 2.20 -> 1.58 -> 0.96.
  const DepthImage far = flat_depth(k, 4.0f);
  map.insert_depth_image(far, k, pose);
  EXPECT_EQ(map.state(Eigen::Vector3d(3.05, 0.05, 1.05)), CellState::Occupied);
  map.insert_depth_image(far, k, pose);
  EXPECT_EQ(map.state(Eigen::Vector3d(3.05, 0.05, 1.05)), CellState::Free);
  EXPECT_FALSE(map.is_occupied_inflated(Eigen::Vector3d(2.95, 0.05, 1.05)));
}

TEST_F(MapFusionWall, BeyondMaxRayOnlyClears) {
  // 4.8 m is inside the depth filter but beyond the 4.5 m rays; 6 m is beyond the filter.
  for (const float d : {4.8f, 6.0f, 0.0f}) {
    LocalMap m;
    FusionStats st;
    for (int i = 0; i < 3; ++i) st = m.insert_depth_image(flat_depth(k, d), k, pose);
    EXPECT_EQ(st.points_truncated, st.points_used) << d;
    EXPECT_EQ(m.state(Eigen::Vector3d(2.05, 0.05, 1.05)), CellState::Free) << d;
    EXPECT_EQ(m.state(Eigen::Vector3d(4.35, 0.05, 1.05)), CellState::Free) << d;
    EXPECT_EQ(m.state(Eigen::Vector3d(4.65, 0.05, 1.05)), CellState::Unknown) << d;
    std::size_t occupied = 0;
    m.for_each_known_cell(Predictions::Include, [&](const Eigen::Vector3i&, CellState s) {
      occupied += s == CellState::Occupied;
    });
    EXPECT_EQ(occupied, 0u) << d;
  }
}

TEST_F(MapFusionWall, NoReturnSkippedWhenClearingIsOff) {
  LocalMapOptions o;
  o.clear_on_no_return = false;
  LocalMap m(o);
  const FusionStats st = m.insert_depth_image(flat_depth(k, 0.0f), k, pose);
  EXPECT_EQ(st.points_used, 0u);
  EXPECT_GT(st.points_skipped, 0u);
  EXPECT_EQ(m.state(Eigen::Vector3d(2.05, 0.05, 1.05)), CellState::Unknown);
}

TEST_F(MapFusionWall, TooCloseDepthsAreSkipped) {
  const FusionStats st = map.insert_depth_image(flat_depth(k, 0.15f), k, pose);
  EXPECT_EQ(st.points_used, 0u);
  EXPECT_EQ(st.points_skipped, static_cast<std::size_t>(((640 - 2 + 1) / 2) * ((480 - 2 + 1) / 2)));
}

TEST_F(MapFusionWall, NonFiniteDepthsAreCountedAndSkipped) {
  DepthImage img = flat_depth(k, 3.05f);
  // Pixels sampled with margin 1 and skip 2 are the odd ones.
  img.at(1, 1) = std::numeric_limits<float>::quiet_NaN();
  img.at(3, 1) = std::numeric_limits<float>::infinity();
  img.at(5, 1) = -1.0f;
  img.at(2, 2) = std::numeric_limits<float>::quiet_NaN();  // not sampled
  const FusionStats st = map.insert_depth_image(img, k, pose);
  EXPECT_EQ(st.invalid_depths, 3u);
  EXPECT_EQ(st.points_used, static_cast<std::size_t>(319 * 239 - 3));
}

TEST_F(MapFusionWall, BadInputThrows) {
  Pose bad = pose;
  bad.translation.x() = std::numeric_limits<double>::quiet_NaN();
  try {
    map.insert_depth_image(flat_depth(k, 3.0f), k, bad);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidInput);
  }
  bad = pose;
  bad.rotation(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(map.insert_depth_image(flat_depth(k, 3.0f), k, bad), Error);
  DepthImage small(320, 240);
  try {
    map.insert_depth_image(small, k, pose);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
  }
}

TEST(MapFusion, PointCloudWall) {
  LocalMap map;
  const Eigen::Vector3d origin(0.0, 0.0, 1.0);
  std::vector<Eigen::Vector3d> pts;
  for (double y = -1.0; y <= 1.0; y += 0.05)
    for (double z = 0.5; z <= 1.5; z += 0.05) pts.emplace_back(2.03, y, z);
  for (int i = 0; i < 3; ++i) map.insert_point_cloud(pts, origin);
  EXPECT_EQ(map.state(Eigen::Vector3d(2.05, 0.02, 1.02)), CellState::Occupied);
  EXPECT_EQ(map.state(Eigen::Vector3d(1.05, 0.02, 1.02)), CellState::Free);
  EXPECT_EQ(map.state(Eigen::Vector3d(2.25, 0.02, 1.02)), CellState::Unknown);
}

TEST(MapFusion, FloorReturnsClearButMarkNothing) {
  LocalMap map;
  const Eigen::Vector3d origin(0.0, 0.0, 0.5);
  std::vector<Eigen::Vector3d> floor_pts, low_box;
  for (double x = 1.0; x <= 3.0; x += 0.05) floor_pts.emplace_back(x, 0.02, 0.01);
  for (double z = 0.06; z <= 0.3; z += 0.05) low_box.emplace_back(2.03, -1.02, z);
  FusionStats stats;
  for (int i = 0; i < 5; ++i) {
    stats = map.insert_point_cloud(floor_pts, origin);
    map.insert_point_cloud(low_box, origin);
  }
  EXPECT_EQ(stats.points_floor, floor_pts.size());
  for (const auto& p : floor_pts) EXPECT_EQ(map.state(p), CellState::Free) << p.transpose();
  EXPECT_EQ(map.state(Eigen::Vector3d(2.05, -1.05, 0.25)), CellState::Occupied);
  EXPECT_TRUE(map.is_occupied(Eigen::Vector3d(2.0, 0.0, -0.05)));  // below the floor stays blocked
}

TEST(MapFusion, NonFinitePointThrowsAndChangesNothing) {
  LocalMap map;
  std::vector<Eigen::Vector3d> pts = {{2.0, 0.0, 1.0}, {std::numeric_limits<double>::quiet_NaN(), 0.0, 1.0}};
  try {
    map.insert_point_cloud(pts, Eigen::Vector3d(0, 0, 1));
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidInput);
  }
  EXPECT_EQ(map.state(Eigen::Vector3d(1.0, 0.0, 1.0)), CellState::Unknown);
  EXPECT_THROW(map.insert_point_cloud({{2.0, 0.0, 1.0}}, Eigen::Vector3d(0, std::nan(""), 1)), Error);
}

TEST(MapFusion, EachCellUpdatedOncePerFrameAndHitWins) {
  LocalMap map;
  const Eigen::Vector3d origin(0.05, 0.05, 1.05);
  // Many identical points, plus a farther point whose ray crosses the first end cell.
  std::vector<Eigen::Vector3d> pts(100, Eigen::Vector3d(2.05, 0.05, 1.05));
  pts.emplace_back(3.05, 0.05, 1.05);
  const FusionStats st = map.insert_point_cloud(pts, origin);
  EXPECT_FLOAT_EQ(*map.log_odds(Eigen::Vector3d(2.05, 0.05, 1.05)), logit(0.65));
  EXPECT_FLOAT_EQ(*map.log_odds(Eigen::Vector3d(3.05, 0.05, 1.05)), logit(0.65));
  EXPECT_FLOAT_EQ(*map.log_odds(Eigen::Vector3d(1.05, 0.05, 1.05)), logit(0.35));
  EXPECT_FLOAT_EQ(*map.log_odds(Eigen::Vector3d(2.55, 0.05, 1.05)), logit(0.35));
  EXPECT_EQ(st.cells_updated, 31u);  // cells 0..30 along x
}

TEST(MapFusion, PointsOutsideWindowAreClippedAndOnlyClear) {
  LocalMapOptions o;
  o.max_ray_length = 20.0;
  LocalMap map(o);
  const FusionStats st = map.insert_point_cloud({{10.0, 0.05, 1.05}}, Eigen::Vector3d(0.05, 0.05, 1.05));
  EXPECT_EQ(st.points_clipped, 1u);
  EXPECT_EQ(map.state(Eigen::Vector3d(6.35, 0.05, 1.05)), CellState::Free);  // last cell in the window
  EXPECT_EQ(map.state(Eigen::Vector3d(6.45, 0.05, 1.05)), CellState::Unknown);
  // Sensor outside the window: the ray is clipped at its entry too.
  LocalMap map2(o);
  map2.insert_point_cloud({{0.05, 0.05, 1.05}}, Eigen::Vector3d(-10.0, 0.05, 1.05));
  EXPECT_EQ(map2.state(Eigen::Vector3d(-6.35, 0.05, 1.05)), CellState::Free);
  EXPECT_EQ(map2.state(Eigen::Vector3d(0.05, 0.05, 1.05)), CellState::Free);  // hit only counts once
  EXPECT_FLOAT_EQ(*map2.log_odds(Eigen::Vector3d(0.05, 0.05, 1.05)), logit(0.65));
}

TEST(MapFusion, ShortRaysAreSkipped) {
  LocalMap map;
  const FusionStats st = map.insert_point_cloud({{0.05, 0.05, 1.05}}, Eigen::Vector3d(0.0, 0.0, 1.0));
  EXPECT_EQ(st.points_used, 0u);
  EXPECT_EQ(st.points_skipped, 1u);
}

}  // namespace
}  // namespace henav::map

namespace henav::map {
namespace {

TEST(MapFusion, EgoEarlyStopStillSeesTheWallButLeavesHoles) {
  const CameraIntrinsics k;
  const Pose pose = test::camera_pose(Eigen::Vector3d(0.0, 0.0, 1.0), 0.0);
  LocalMapOptions o;
  o.stop_at_cleared = true;
  LocalMap fast(o), full;
  const DepthImage img = test::flat_depth(k, 3.05f);
  std::size_t fast_cells = 0, full_cells = 0;
  for (int i = 0; i < 3; ++i) {
    fast_cells = fast.insert_depth_image(img, k, pose).cells_updated;
    full_cells = full.insert_depth_image(img, k, pose).cells_updated;
  }
  EXPECT_EQ(fast.state(Eigen::Vector3d(3.05, 0.05, 1.05)), CellState::Occupied);
  EXPECT_LT(fast_cells, full_cells);
}

}  // namespace
}  // namespace henav::map
