#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "henav/core/error.hpp"
#include "henav/map/collision.hpp"
#include "map_test_util.hpp"

namespace henav::map {
namespace {

const Eigen::Vector3d kCell(1.05, 0.05, 1.05);  // occupies [1.0, 1.1] x [0.0, 0.1] x [1.0, 1.1]

Pose at(double x, double y, double z, double yaw = 0.0) { return Pose::from_xyz_yaw({x, y, z}, yaw); }

TEST(Collision, BoxNearAndFarFromAnOccupiedCell) {
  LocalMap map;
  map.set_cell(kCell, CellState::Occupied);
  const RobotBody body;  // 0.4 x 0.4 x 0.2 box
  EXPECT_TRUE(body_collides(map, body, at(1.25, 0.05, 1.05)));   // body x in [1.05, 1.45]
  EXPECT_FALSE(body_collides(map, body, at(1.35, 0.05, 1.05)));  // body x from 1.15: 5 cm gap
  EXPECT_FALSE(body_collides(map, body, at(1.05, 0.05, 1.25)));  // body z from 1.15
  // The generic OccupancyQuery path agrees.
  const OccupancyQuery& q = map;
  EXPECT_TRUE(body_collides(q, body, at(1.25, 0.05, 1.05)));
  EXPECT_FALSE(body_collides(q, body, at(1.35, 0.05, 1.05)));
  // Yawed 45 degrees the corner reaches farther.
  EXPECT_TRUE(body_collides(map, body, at(1.35, 0.05, 1.05, M_PI / 4)));
  EXPECT_NEAR(body_distance(map, body, at(1.35, 0.05, 1.05), 1.0), 0.05, 1e-4);
  EXPECT_DOUBLE_EQ(body_distance(map, body, at(1.25, 0.05, 1.05), 1.0), 0.0);
  EXPECT_DOUBLE_EQ(body_distance(map, body, at(-3.0, 0.05, 1.05), 0.5), 0.5);
}

TEST(Collision, FloorAndCeiling) {
  const LocalMap map;
  const RobotBody body;
  EXPECT_FALSE(body_collides(map, body, at(0.0, 0.0, 0.1)));  // resting on the floor
  EXPECT_TRUE(body_collides(map, body, at(0.0, 0.0, 0.09)));
  EXPECT_FALSE(body_collides(map, body, at(0.0, 0.0, 2.4)));
  EXPECT_TRUE(body_collides(map, body, at(0.0, 0.0, 2.45)));
  EXPECT_NEAR(body_distance(map, body, at(0.0, 0.0, 0.3), 1.0), 0.2, 1e-4);
  // Far outside the window the floor still holds.
  EXPECT_TRUE(body_collides(map, body, at(100.0, 0.0, 0.05)));
  const OccupancyQuery& q = map;
  EXPECT_TRUE(body_collides(q, body, at(0.0, 0.0, 0.05)));
  EXPECT_FALSE(body_collides(q, body, at(0.0, 0.0, 1.0)));
}

TEST(Collision, CylinderBody) {
  LocalMap map;
  map.set_cell(kCell, CellState::Occupied);
  RobotBody body;
  body.shape = RobotBody::Shape::Cylinder;
  body.cylinder_radius = 0.2;
  body.cylinder_height = 0.2;
  EXPECT_TRUE(body_collides(map, body, at(1.25, 0.05, 1.05)));
  // Diagonal: a box would touch the cell's corner, the cylinder does not.
  const double d = 0.05 + 0.2 / std::sqrt(2.0) + 0.02;
  EXPECT_FALSE(body_collides(map, body, at(1.1 + d - 0.05, 0.1 + d - 0.05, 1.05)));
  RobotBody box;
  EXPECT_TRUE(body_collides(map, box, at(1.1 + d - 0.05, 0.1 + d - 0.05, 1.05)));
}

TEST(Collision, PredictionsIncludeAndExclude) {
  LocalMap map;
  map.insert_predictions({kCell}, 0.0);
  const RobotBody body;
  EXPECT_TRUE(body_collides(map, body, at(1.25, 0.05, 1.05), Predictions::Include));
  EXPECT_FALSE(body_collides(map, body, at(1.25, 0.05, 1.05), Predictions::Exclude));
}

TEST(Collision, BadInputThrows) {
  const LocalMap map;
  RobotBody body;
  Pose p = at(0, 0, 1);
  p.translation.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(body_collides(map, body, p), Error);
  body.box_size.x() = 0.0;
  EXPECT_THROW(body_collides(map, body, at(0, 0, 1)), Error);
  EXPECT_THROW(body_distance(map, RobotBody{}, at(0, 0, 1), -1.0), Error);
}

}  // namespace
}  // namespace henav::map
