#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "henav/core/error.hpp"
#include "henav/sim/rng.hpp"
#include "henav/sim/world_gen.hpp"

using Eigen::Vector3d;
using namespace henav::sim;

namespace {
int count_class(const World& w, SemanticClass c) {
  return static_cast<int>(std::count_if(w.obstacles().begin(), w.obstacles().end(),
                                        [c](const Primitive& p) { return p.cls == c; }));
}

double xy_distance(const henav::Aabb& b, const Vector3d& p) {
  const double dx = std::max({b.min.x() - p.x(), 0.0, p.x() - b.max.x()});
  const double dy = std::max({b.min.y() - p.y(), 0.0, p.y() - b.max.y()});
  return std::hypot(dx, dy);
}

void expect_common(const World& w, const WorldParams& params) {
  const double hh = params.robot.half_height();
  EXPECT_DOUBLE_EQ(w.start().z(), hh);
  EXPECT_DOUBLE_EQ(w.goal().z(), hh);
  EXPECT_TRUE(w.bounds().contains(w.start()));
  EXPECT_TRUE(w.bounds().contains(w.goal()));
  for (const Primitive& p : w.obstacles()) {
    const henav::Aabb a = p.aabb();
    EXPECT_GE(a.min.x(), w.bounds().min.x() - 1e-9);
    EXPECT_LE(a.max.x(), w.bounds().max.x() + 1e-9);
    EXPECT_GE(a.min.y(), w.bounds().min.y() - 1e-9);
    EXPECT_LE(a.max.y(), w.bounds().max.y() + 1e-9);
    EXPECT_GE(a.min.z(), -1e-9);  // everything stands on the floor
    if (p.cls != SemanticClass::Barrier && !(p.cls == SemanticClass::Wall && a.max.x() - a.min.x() > 20)) {
      EXPECT_GE(xy_distance(a, w.start()), params.clearance);
      EXPECT_GE(xy_distance(a, w.goal()), params.clearance);
    }
  }
  EXPECT_FALSE(w.collides(params.robot, w.start_pose()));
  const PathProof proof = prove_path(w, params.robot, params.ceiling, params.proof_resolution);
  EXPECT_TRUE(proof.found);
  EXPECT_GT(proof.path_cells, 0);
  if (w.reseeds() == 0) {
    EXPECT_EQ(w.used_seed(), w.seed());
  } else {
    EXPECT_EQ(w.used_seed(), derive_seed(w.seed(), static_cast<std::uint64_t>(w.reseeds())));
  }
}
}  // namespace

TEST(WorldGen, RoomHasTheOriginalContents) {
  const WorldParams params;
  const World w = generate_world(WorldKind::Room, 1);
  EXPECT_EQ(w.kind(), WorldKind::Room);
  EXPECT_EQ(count_class(w, SemanticClass::Wall) + count_class(w, SemanticClass::Pillar), 80);
  EXPECT_EQ(count_class(w, SemanticClass::Ring), 20);
  EXPECT_EQ(count_class(w, SemanticClass::Barrier), 1);
  EXPECT_EQ(w.obstacles().size(), 101u);
  EXPECT_NEAR(w.bounds().max.x() - w.bounds().min.x(), 20.0, 1e-12);
  EXPECT_NEAR(w.bounds().max.z(), 5.0, 1e-12);
  EXPECT_DOUBLE_EQ(w.start().x(), -8.0);
  EXPECT_DOUBLE_EQ(w.goal().x(), 8.0);
  int tall = 0;
  for (const Primitive& p : w.obstacles()) {
    if (p.cls == SemanticClass::Ring) {
      EXPECT_NEAR(p.centre.z(), p.radius + p.tube_radius, 1e-12);  // the tube rests on the floor
      EXPECT_LE(std::abs(p.yaw), 0.5);
      EXPECT_GE(p.radius, 0.4);
      EXPECT_LE(p.radius, 1.0);
    }
    if (p.cls == SemanticClass::Barrier) {
      EXPECT_NEAR(p.centre.x(), 0.0, 1e-12);
      EXPECT_NEAR(2 * p.half_size.y(), 20.0, 1e-12);
      EXPECT_NEAR(2 * p.half_size.z(), 1.5, 1e-12);
    }
    if (p.aabb().max.z() > params.ceiling) ++tall;
  }
  EXPECT_GT(tall, 0);
  expect_common(w, params);
}

TEST(WorldGen, CorridorHasWallsRingsAndEnds) {
  const WorldParams params;
  const World w = generate_world(WorldKind::Corridor, 1);
  EXPECT_EQ(count_class(w, SemanticClass::Wall), 60 + 2);  // + the two side walls
  EXPECT_EQ(count_class(w, SemanticClass::Ring), 10);
  EXPECT_NEAR(w.bounds().max.x() - w.bounds().min.x(), 30.0, 1e-12);
  EXPECT_NEAR(w.bounds().max.y() - w.bounds().min.y(), 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(w.start().x(), -14.0);
  EXPECT_DOUBLE_EQ(w.goal().x(), 14.0);
  expect_common(w, params);
}

TEST(WorldGen, ForestHasTrunksAndCanopies) {
  const WorldParams params;
  const World w = generate_world(WorldKind::Forest, 1);
  EXPECT_EQ(count_class(w, SemanticClass::Trunk), 200);
  EXPECT_EQ(count_class(w, SemanticClass::Canopy), 200);
  for (std::size_t i = 0; i + 1 < w.obstacles().size(); i += 2) {
    const Primitive& trunk = w.obstacles()[i];
    const Primitive& canopy = w.obstacles()[i + 1];
    EXPECT_EQ(trunk.type, PrimitiveType::Cylinder);
    EXPECT_EQ(canopy.type, PrimitiveType::Sphere);
    EXPECT_NEAR(trunk.centre.z() + trunk.half_height, canopy.centre.z(), 1e-12);
  }
  expect_common(w, params);
}

TEST(WorldGen, SeveralSeedsAllPassTheChecks) {
  const WorldParams params;
  for (WorldKind kind : {WorldKind::Room, WorldKind::Corridor, WorldKind::Forest})
    for (std::uint64_t seed : {2u, 3u, 4u}) {
      SCOPED_TRACE(std::string(to_string(kind)) + " seed " + std::to_string(seed));
      expect_common(generate_world(kind, seed), params);
    }
}

TEST(WorldGen, SameSeedSameWorldDifferentSeedDifferent) {
  for (WorldKind kind : {WorldKind::Room, WorldKind::Corridor, WorldKind::Forest}) {
    const World a = generate_world(kind, 17);
    const World b = generate_world(kind, 17);
    const World c = generate_world(kind, 18);
    EXPECT_EQ(a.hash(), b.hash());
    EXPECT_NE(a.hash(), c.hash());
    EXPECT_EQ(a.obstacles().size(), b.obstacles().size());
  }
}

TEST(WorldGen, GoldenHashes) {
  // Pinned: the same seed must give this world on every machine and standard library.
  EXPECT_EQ(generate_world(WorldKind::Room, 42).hash(), 17764669339937333760ull);
  EXPECT_EQ(generate_world(WorldKind::Corridor, 42).hash(), 18142488186612934094ull);
  EXPECT_EQ(generate_world(WorldKind::Forest, 42).hash(), 12052849714886112187ull);
}

TEST(WorldGen, ImpassableParamsRedrawThenThrow) {
  WorldParams params;
  params.room.barrier_height = 3.0;  // above the 2.5 m ceiling: never passable
  params.max_reseeds = 2;
  try {
    generate_world(WorldKind::Room, 5, params);
    FAIL() << "expected henav::Error";
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), henav::ErrorCode::InvalidArgument);
    EXPECT_NE(std::string(e.what()).find("redraws"), std::string::npos);
  }
}

TEST(WorldGen, ReseedsAreCountedAndReproducible) {
  // Dense tall walls make many draws impassable, so redraws happen.
  WorldParams params;
  params.corridor.heights.tall_fraction = 0.35;
  int total = 0;
  for (std::uint64_t seed = 0; seed < 4; ++seed) {
    const World w = generate_world(WorldKind::Corridor, seed, params);
    const World again = generate_world(WorldKind::Corridor, seed, params);
    EXPECT_EQ(w.reseeds(), again.reseeds());
    EXPECT_EQ(w.hash(), again.hash());
    EXPECT_EQ(w.seed(), seed);
    if (w.reseeds() > 0) {
      EXPECT_EQ(w.used_seed(), derive_seed(seed, static_cast<std::uint64_t>(w.reseeds())));
    }
    total += w.reseeds();
  }
  EXPECT_GT(total, 0);
}

TEST(WorldGen, PathProofSeesBlockingWalls) {
  WorldSpec s;
  s.bounds.min = Vector3d(-5, -5, 0);
  s.bounds.max = Vector3d(5, 5, 5);
  s.start = Vector3d(-3, 0, 0.1);
  s.goal = Vector3d(3, 0, 0.1);
  henav::RobotBody body;
  s.obstacles = {Primitive::box(SemanticClass::Barrier, {0, 0, 1.5}, {0.1, 5, 1.5})};  // 3 m: too tall
  EXPECT_FALSE(prove_path(World(s), body).found);
  s.obstacles = {Primitive::box(SemanticClass::Barrier, {0, 0, 0.75}, {0.1, 5, 0.75})};  // fly over
  const PathProof over = prove_path(World(s), body);
  EXPECT_TRUE(over.found);
  EXPECT_GE(over.path_cells, 61 + 2 * 15);  // climbs 15 layers over the 1.5 m wall and back down
  // Tall walls with a gap: 0.8 m passes the 0.57 m footprint diameter, 0.4 m does not.
  s.obstacles = {Primitive::box(SemanticClass::Wall, {0, -2.8, 1.5}, {0.1, 2.4, 1.5}),
                 Primitive::box(SemanticClass::Wall, {0, 2.8, 1.5}, {0.1, 2.4, 1.5})};
  EXPECT_TRUE(prove_path(World(s), body).found);
  s.obstacles = {Primitive::box(SemanticClass::Wall, {0, -2.6, 1.5}, {0.1, 2.4, 1.5}),
                 Primitive::box(SemanticClass::Wall, {0, 2.6, 1.5}, {0.1, 2.4, 1.5})};
  EXPECT_FALSE(prove_path(World(s), body).found);
}

TEST(WorldGen, ValidateNamesTheField) {
  WorldParams p;
  EXPECT_TRUE(p.validate());
  p.room.rings.radius_min = 2.0;
  p.room.rings.radius_max = 1.0;
  const henav::Status s = p.validate();
  EXPECT_FALSE(s);
  EXPECT_NE(s.message().find("RoomParams.rings"), std::string::npos);
  EXPECT_THROW(generate_world(WorldKind::Room, 1, p), henav::Error);
  EXPECT_THROW(generate_world(WorldKind::Custom, 1), henav::Error);
  WorldParams q;
  q.forest.trees = -1;
  EXPECT_FALSE(q.validate());
}
