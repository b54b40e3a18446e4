#include <gtest/gtest.h>

#include <cmath>

#include "henav/core/error.hpp"
#include "henav/sim/rng.hpp"
#include "henav/sim/world.hpp"
#include "henav/sim/world_gen.hpp"

using Eigen::Vector3d;
using henav::Pose;
using henav::RobotBody;
using namespace henav::sim;

namespace {
World two_boxes() {
  WorldSpec s;
  s.bounds.min = Vector3d(-5, -5, 0);
  s.bounds.max = Vector3d(5, 5, 3);
  s.obstacles.push_back(Primitive::box(SemanticClass::Wall, {3, 0, 1}, {0.1, 2, 1}));
  s.obstacles.push_back(Primitive::box(SemanticClass::Pillar, {1.5, 0, 0.5}, {0.2, 0.2, 0.5}));
  s.start = Vector3d(-4, 0, 0.1);
  s.goal = Vector3d(4, 0, 0.1);
  return World(s);
}
}  // namespace

TEST(World, RaycastFindsNearestPrimitive) {
  const World w = two_boxes();
  auto hit = w.raycast({0, 0, 0.5}, {1, 0, 0}, 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->distance, 1.3, 1e-12);
  EXPECT_EQ(hit->primitive, 1);
  EXPECT_EQ(hit->cls, SemanticClass::Pillar);
  hit = w.raycast({0, 0, 1.5}, {2, 0, 0}, 10);  // above the pillar, unnormalised direction
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->distance, 2.9, 1e-12);
  EXPECT_EQ(hit->cls, SemanticClass::Wall);
  EXPECT_FALSE(w.raycast({0, 0, 1.5}, {1, 0, 0}, 2.8));
  EXPECT_FALSE(w.raycast({0, 0, 1.5}, {0, 0, 1}, 10));
}

TEST(World, RaycastHitsTheFloor) {
  const World w = two_boxes();
  const auto hit = w.raycast({0, 0, 1}, Vector3d(-1, 0, -1), 10);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->distance, std::sqrt(2.0), 1e-12);
  EXPECT_EQ(hit->cls, SemanticClass::Floor);
  EXPECT_EQ(hit->primitive, RayHit::kFloor);
  EXPECT_NEAR(w.raycast({0, 0, -0.5}, {1, 0, 0}, 10)->distance, 0.0, 0.0);  // below the floor is solid
  EXPECT_TRUE(World().raycast({0, 0, 1}, {0, 0, -1}, 5));
}

TEST(World, GridRaycastMatchesBruteForce) {
  const World w = generate_world(WorldKind::Room, 3);
  Rng rng(99);
  for (int i = 0; i < 3000; ++i) {
    const Vector3d o(rng.uniform(-11, 11), rng.uniform(-11, 11), rng.uniform(0.05, 4.0));
    const Vector3d d = Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-0.5, 0.5)).normalized();
    const double range = rng.uniform(0.5, 15.0);
    double best = range;
    int best_i = -2;
    if (d.z() < 0 && -o.z() / d.z() <= best) {
      best = -o.z() / d.z();
      best_i = RayHit::kFloor;
    }
    for (std::size_t k = 0; k < w.obstacles().size(); ++k) {
      const auto t = w.obstacles()[k].intersect(o, d, best);
      if (t && *t < best) {
        best = *t;
        best_i = static_cast<int>(k);
      }
    }
    const auto hit = w.raycast(o, d, range);
    ASSERT_EQ(hit.has_value(), best_i != -2) << i;
    if (hit) {
      ASSERT_NEAR(hit->distance, best, 1e-9) << i;
      if (hit->primitive != best_i) {
        ASSERT_NEAR(hit->distance, best, 1e-12);  // a tie
      }
    }
  }
}

TEST(World, CollidesNearAndFarFromABox) {
  const World w = two_boxes();
  RobotBody body;  // 0.4 x 0.4 x 0.2 box
  EXPECT_FALSE(w.collides(body, Pose::from_xyz_yaw({0, 0, 0.1}, 0.0)));    // resting on the floor
  EXPECT_TRUE(w.collides(body, Pose::from_xyz_yaw({1.2, 0, 0.3}, 0.0)));   // 0.1 m into the pillar
  EXPECT_FALSE(w.collides(body, Pose::from_xyz_yaw({1.05, 0, 0.3}, 0.0))); // 0.05 m short of it
  EXPECT_TRUE(w.collides(body, Pose::from_xyz_yaw({1.5, 0, 1.05}, 0.0)));  // body bottom 0.95 < top 1.0
  EXPECT_FALSE(w.collides(body, Pose::from_xyz_yaw({1.5, 0, 1.15}, 0.0))); // hovering over it
  EXPECT_FALSE(w.collides(body, Pose::from_xyz_yaw({-3, 3, 1.0}, 0.7)));
  // Yaw matters: the rotated body's corner reaches the pillar.
  EXPECT_FALSE(w.collides(body, Pose::from_xyz_yaw({1.05, 0, 0.3}, 0.0)));
  EXPECT_TRUE(w.collides(body, Pose::from_xyz_yaw({1.05, 0, 0.3}, 0.785398)));
}

TEST(World, CollidesWithTheFloor) {
  const World w = two_boxes();
  RobotBody body;
  EXPECT_TRUE(w.collides(body, Pose::from_xyz_yaw({0, 0, 0.05}, 0.0)));
  Pose tilted = Pose::from_xyz_yaw({0, 0, 0.12}, 0.0);
  tilted.rotation = Eigen::AngleAxisd(0.5, Vector3d::UnitX()).toRotationMatrix();
  EXPECT_TRUE(w.collides(body, tilted));
  RobotBody cyl;
  cyl.shape = RobotBody::Shape::Cylinder;
  EXPECT_FALSE(w.collides(cyl, Pose::from_xyz_yaw({0, 0, 0.1}, 0.0)));
  EXPECT_TRUE(w.collides(cyl, Pose::from_xyz_yaw({0, 0, 0.09}, 0.0)));
}

TEST(World, CollidesWithRingTubeButNotItsHole) {
  WorldSpec s;
  s.obstacles.push_back(Primitive::ring(SemanticClass::Ring, {0, 0, 1.2}, 1.0, 0.05, 0.0));
  const World w(s);
  RobotBody body;
  EXPECT_FALSE(w.collides(body, Pose::from_xyz_yaw({0, 0, 1.2}, 0.0)));   // centre of the hole
  EXPECT_TRUE(w.collides(body, Pose::from_xyz_yaw({0, 0, 2.2}, 0.0)));    // on the top of the tube
  EXPECT_TRUE(w.collides(body, Pose::from_xyz_yaw({0, 0.95, 1.2}, 0.0))); // on its side
}

TEST(World, HashIsStableAndSensitive) {
  const World a = two_boxes();
  const World b = two_boxes();
  EXPECT_EQ(a.hash(), b.hash());
  WorldSpec s = a.spec();
  s.obstacles[1].centre.x() += 1e-9;
  EXPECT_NE(World(s).hash(), a.hash());
  s = a.spec();
  s.obstacles[0].cls = SemanticClass::Barrier;
  EXPECT_NE(World(s).hash(), a.hash());
}

TEST(World, RejectsInvalidPrimitives) {
  WorldSpec s;
  s.obstacles.push_back(Primitive::box(SemanticClass::Wall, {0, 0, 0}, {-1, 1, 1}));
  EXPECT_THROW(World{s}, henav::Error);
  try {
    World{s};
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), henav::ErrorCode::InvalidArgument);
  }
}

TEST(World, StartPoseFacesTheGoal) {
  WorldSpec s;
  s.start = Vector3d(0, 0, 0.1);
  s.goal = Vector3d(0, 5, 0.1);
  const Pose p = World(s).start_pose();
  EXPECT_NEAR((p.rotation * Vector3d::UnitX() - Vector3d::UnitY()).norm(), 0.0, 1e-12);
}
