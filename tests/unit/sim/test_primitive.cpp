// Suite WorldPrimitive: ray, distance and overlap queries of single primitives.
#include <gtest/gtest.h>

#include <cmath>

#include "henav/sim/primitive.hpp"
#include "henav/sim/rng.hpp"

using Eigen::Vector3d;
using henav::Aabb;
using henav::sim::Primitive;
using henav::sim::Rng;
using henav::sim::SemanticClass;

namespace {
constexpr double kPi = 3.14159265358979323846;

Vector3d random_unit(Rng& rng) {
  for (;;) {
    Vector3d v(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    if (v.squaredNorm() > 1e-3 && v.squaredNorm() <= 1.0) return v.normalized();
  }
}

std::vector<Primitive> samples() {
  return {Primitive::box(SemanticClass::Wall, {0.3, -0.2, 0.8}, {0.6, 0.2, 0.8}, 0.7),
          Primitive::cylinder(SemanticClass::Trunk, {-0.1, 0.2, 1.0}, 0.3, 1.0),
          Primitive::sphere(SemanticClass::Canopy, {0.2, 0.1, 1.5}, 0.9),
          Primitive::ring(SemanticClass::Ring, {0.0, 0.1, 0.8}, 0.8, 0.06, -0.4)};
}
}  // namespace

TEST(WorldPrimitive, BoxRayDistances) {
  const auto b = Primitive::box(SemanticClass::Wall, {0, 0, 0.5}, {1, 1, 0.5});
  EXPECT_DOUBLE_EQ(*b.intersect({-5, 0, 0.5}, {1, 0, 0}, 100), 4.0);
  EXPECT_DOUBLE_EQ(*b.intersect({0, 0, 5}, {0, 0, -1}, 100), 4.0);
  EXPECT_FALSE(b.intersect({-5, 0, 0.5}, {-1, 0, 0}, 100));  // behind
  EXPECT_FALSE(b.intersect({-5, 0, 0.5}, {1, 0, 0}, 3.9));   // beyond t_max
  EXPECT_DOUBLE_EQ(*b.intersect({0.2, 0.1, 0.3}, {1, 0, 0}, 100), 0.0);  // inside
  const auto r = Primitive::box(SemanticClass::Wall, {0, 0, 0.5}, {1, 1, 0.5}, kPi / 4);
  EXPECT_NEAR(*r.intersect({-5, 0, 0.5}, {1, 0, 0}, 100), 5.0 - std::sqrt(2.0), 1e-12);
}

TEST(WorldPrimitive, CylinderRayDistances) {
  const auto c = Primitive::cylinder(SemanticClass::Pillar, {0, 0, 1}, 0.5, 1.0);
  EXPECT_NEAR(*c.intersect({-3, 0, 1}, {1, 0, 0}, 100), 2.5, 1e-12);
  EXPECT_NEAR(*c.intersect({-3, 0.3, 1}, {1, 0, 0}, 100), 3.0 - 0.4, 1e-12);
  EXPECT_NEAR(*c.intersect({0.1, 0, 5}, {0, 0, -1}, 100), 3.0, 1e-12);  // top cap at z = 2
  EXPECT_FALSE(c.intersect({-3, 0.6, 1}, {1, 0, 0}, 100));
  EXPECT_FALSE(c.intersect({-3, 0, 2.1}, {1, 0, 0}, 100));
}

TEST(WorldPrimitive, SphereRayDistances) {
  const auto s = Primitive::sphere(SemanticClass::Canopy, {1, 2, 3}, 1.0);
  EXPECT_NEAR(*s.intersect({1, 2, 0}, {0, 0, 1}, 100), 2.0, 1e-12);
  EXPECT_NEAR(*s.intersect({1, 2.6, -1}, {0, 0, 1}, 100), 4.0 - 0.8, 1e-12);
  EXPECT_FALSE(s.intersect({2.1, 2, 0}, {0, 0, 1}, 100));
}

TEST(WorldPrimitive, RingRayDistancesAreExact) {
  const auto ring = Primitive::ring(SemanticClass::Ring, {0, 0, 1}, 1.0, 0.1, 0.0);
  EXPECT_NEAR(*ring.intersect({-5, 0, 2}, {1, 0, 0}, 100), 4.9, 1e-9);  // top of the tube
  EXPECT_NEAR(*ring.intersect({0, -5, 1}, {0, 1, 0}, 100), 3.9, 1e-9);  // outer side
  EXPECT_NEAR(*ring.intersect({0, 0, 1}, {0, 1, 0}, 100), 0.9, 1e-9);   // from the centre, inner side
  EXPECT_FALSE(ring.intersect({-5, 0, 1}, {1, 0, 0}, 100));             // through the hole
  EXPECT_NEAR(*ring.intersect({0, 1, 1}, {1, 0, 0}, 100), 0.0, 1e-12);  // inside the tube
  const auto turned = Primitive::ring(SemanticClass::Ring, {0, 0, 1}, 1.0, 0.1, kPi / 2);
  EXPECT_NEAR(*turned.intersect({0, -5, 2}, {0, 1, 0}, 100), 4.9, 1e-9);
  EXPECT_FALSE(turned.intersect({0, -5, 1}, {0, 1, 0}, 100));
  // Oblique: hit point must lie on the surface.
  const Vector3d o(-3, 0.5, 1.2);
  const Vector3d d = (Vector3d(0, 0.6, 1.8) - o).normalized();  // aims at the centre circle
  const auto t = ring.intersect(o, d, 100);
  ASSERT_TRUE(t);
  EXPECT_NEAR(ring.signed_distance(o + *t * d), 0.0, 1e-9);
}

TEST(WorldPrimitive, SignedDistanceAndContains) {
  const auto b = Primitive::box(SemanticClass::Wall, {0, 0, 0.5}, {1, 1, 0.5});
  EXPECT_NEAR(b.signed_distance({3, 0, 0.5}), 2.0, 1e-12);
  EXPECT_NEAR(b.signed_distance({0, 0, 0.5}), -0.5, 1e-12);
  EXPECT_NEAR(b.signed_distance({2, 2, 0.5}), std::sqrt(2.0), 1e-12);
  EXPECT_TRUE(b.contains({0.9, 0.9, 0.9}));
  EXPECT_FALSE(b.contains({1.1, 0, 0.5}));
  const auto ring = Primitive::ring(SemanticClass::Ring, {0, 0, 1}, 1.0, 0.1, 0.0);
  EXPECT_NEAR(ring.signed_distance({0, 0, 1}), 0.9, 1e-12);
  EXPECT_NEAR(ring.signed_distance({0.3, 1, 1}), 0.2, 1e-12);
}

TEST(WorldPrimitive, HitPointsLieOnTheSurface) {
  Rng rng(11);
  for (const auto& p : samples()) {
    int hits = 0;
    for (int i = 0; i < 2000; ++i) {
      const Vector3d target = p.centre + 0.8 * Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
      const Vector3d o = target - 4.0 * random_unit(rng);
      const Vector3d d = (target - o).normalized();
      if (p.contains(o)) continue;
      const auto t = p.intersect(o, d, 10.0);
      if (!t) {
        // A miss: the segment must stay outside (sampled).
        for (int k = 0; k <= 200; ++k) ASSERT_GT(p.signed_distance(o + (10.0 * k / 200) * d), -1e-9);
        continue;
      }
      ++hits;
      ASSERT_NEAR(p.signed_distance(o + *t * d), 0.0, 1e-7) << to_string(p.type);
      // Nothing inside before the hit.
      for (int k = 0; k < 50; ++k) ASSERT_GT(p.signed_distance(o + (*t * k / 50) * d), -1e-9);
    }
    EXPECT_GT(hits, 100) << to_string(p.type);
  }
}

TEST(WorldPrimitive, AabbHoldsTheShape) {
  Rng rng(12);
  for (const auto& p : samples()) {
    const Aabb a = p.aabb();
    for (int i = 0; i < 20000; ++i) {
      const Vector3d q = p.centre + 2.0 * Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
      if (p.contains(q)) {
        ASSERT_TRUE(a.contains(q)) << to_string(p.type);
      }
    }
  }
}

TEST(WorldPrimitive, OverlapAgreesWithSampling) {
  Rng rng(13);
  for (const auto& p : samples()) {
    int both = 0;
    for (int i = 0; i < 3000; ++i) {
      Aabb box;
      box.min = p.centre + 1.5 * Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
      box.max = box.min + Vector3d::Constant(0.1);
      bool inside = false;
      for (int s = 0; s < 400 && !inside; ++s)
        inside = p.signed_distance(box.min + 0.1 * Vector3d(rng.uniform(), rng.uniform(), rng.uniform())) < 0.0;
      const bool ov = p.overlaps(box);
      if (inside) {
        ASSERT_TRUE(ov) << to_string(p.type);
        ++both;
      }
      // No overlap claimed far from the shape.
      if (ov) {
        ASSERT_LT(p.signed_distance(0.5 * (box.min + box.max)), 0.0866) << to_string(p.type);
      }
    }
    EXPECT_GT(both, 20) << to_string(p.type);
  }
}

TEST(WorldPrimitive, ValidateRejectsBadShapes) {
  EXPECT_FALSE(Primitive::box(SemanticClass::Wall, {0, 0, 0}, {0, 1, 1}).validate());
  EXPECT_FALSE(Primitive::ring(SemanticClass::Ring, {0, 0, 0}, 0.1, 0.2, 0).validate());
  EXPECT_FALSE(Primitive::sphere(SemanticClass::Floor, {0, 0, 0}, 1).validate());
  EXPECT_FALSE(Primitive::cylinder(SemanticClass::Trunk, {NAN, 0, 0}, 1, 1).validate());
  EXPECT_TRUE(Primitive::cylinder(SemanticClass::Trunk, {0, 0, 1}, 0.2, 1).validate());
}
