#include "test_seed.hpp"
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <iterator>
#include <random>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/voxelize.hpp"

using namespace henav::ssc;

namespace {
unsigned test_seed() {
  return static_cast<unsigned>(henav_test::seed_from_env(20240611u));
}

Voxelization run_once(const VoxelizeParams& p, const std::vector<float>& pts, bool reference) {
  Voxelizer v(p);
  Context ctx;
  ctx.force_reference = reference;
  v.prepare(ctx, pts.size() / 4);
  return v.run(pts.data(), pts.size() / 4);
}
}  // namespace

TEST(Voxelize, HandComputedIndicesAndBoundaries) {
  VoxelizeParams p;  // exact binary extents so boundaries are exactly representable
  p.lim_min = {0.0f, 0.0f, 0.0f};
  p.lim_max = {64.0f, 64.0f, 8.0f};
  p.size = {64, 64, 8};
  p.scales = {0.5f, 1.0f, 2.0f};
  const std::vector<float> pts = {
      3.0f, 5.5f, 1.0f, 0.1f,      // on the x = 3 boundary: belongs to voxel 3 (lower face inclusive)
      2.999f, 5.5f, 1.0f, 0.2f,    // just below: voxel 2
      3.5f, 5.75f, 1.25f, 0.3f,    // same scale-1 voxel as the first point
      63.0f, 63.9f, 7.5f, 0.4f,    // far corner
  };
  for (bool ref : {true, false}) {
    const Voxelization v = run_once(p, pts, ref);
    EXPECT_EQ(v.dropped, 0);
    ASSERT_EQ(v.kept.size(), 4u);
    const VoxelScale& s1 = v.scales[1];
    EXPECT_EQ(s1.extent.x, 64);
    ASSERT_EQ(s1.voxels.size(), 3u);
    EXPECT_EQ(s1.voxels[0], (Coord{0, 2, 5, 1}));
    EXPECT_EQ(s1.voxels[1], (Coord{0, 3, 5, 1}));
    EXPECT_EQ(s1.voxels[2], (Coord{0, 63, 63, 7}));
    EXPECT_EQ(s1.point_voxel, (std::vector<std::int32_t>{1, 0, 1, 2}));
    const VoxelScale& s05 = v.scales[0];  // 128 x 128 x 16
    EXPECT_EQ(s05.extent.z, 16);
    EXPECT_EQ(s05.voxels[s05.point_voxel[0]], (Coord{0, 6, 11, 2}));
    EXPECT_EQ(s05.voxels[s05.point_voxel[2]], (Coord{0, 7, 11, 2}));
    const VoxelScale& s2 = v.scales[2];  // 32 x 32 x 4: points 0..2 share (1, 2, 0)
    EXPECT_EQ(s2.voxels[s2.point_voxel[0]], (Coord{0, 1, 2, 0}));
    EXPECT_EQ(s2.point_voxel[0], s2.point_voxel[1]);
    EXPECT_EQ(s2.point_voxel[1], s2.point_voxel[2]);
  }
}

TEST(Voxelize, OutsidePointsAreDroppedAndCounted) {
  VoxelizeParams p;  // SemanticKITTI defaults
  const std::vector<float> pts = {
      10.0f, 0.0f, 0.0f, 0.0f,     // kept
      -0.5f, 0.0f, 0.0f, 0.0f,     // behind
      51.2f, 0.0f, 0.0f, 0.0f,     // on the far face
      10.0f, 25.6f, 0.0f, 0.0f,    // on the left face
      10.0f, 0.0f, 4.4f, 0.0f,     // on the top face
      0.00005f, 0.0f, 0.0f, 0.0f,  // inside the 1e-4 crop margin
      10.0f, 0.0f, -2.0f, 0.0f,    // on the floor
      0.0002f, -25.5998f, -1.9998f, 1.0f,  // just inside every lower limit: kept, voxel 0
  };
  for (bool ref : {true, false}) {
    const Voxelization v = run_once(p, pts, ref);
    EXPECT_EQ(v.dropped, 6);
    EXPECT_EQ(v.kept, (std::vector<std::int32_t>{0, 7}));
    const VoxelScale& s1 = v.scales[1];
    EXPECT_EQ(s1.voxels[s1.point_voxel[1]], (Coord{0, 0, 0, 0}));
    EXPECT_EQ(s1.voxels[s1.point_voxel[0]], (Coord{0, 50, 128, 10}));  // sensor origin voxel boundary
  }
}

TEST(Voxelize, NonFiniteInputIsRejected) {
  Voxelizer v{VoxelizeParams{}};
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    const std::vector<float> pts = {1, 2, 0, 0, 3, bad, 0, 0};
    try {
      v.run(pts.data(), 2);
      FAIL();
    } catch (const henav::Error& e) {
      EXPECT_EQ(e.code(), henav::ErrorCode::InvalidInput);
      EXPECT_NE(std::string(e.what()).find("point 1"), std::string::npos);
    }
  }
  VoxelizeParams p;
  p.scales = {};
  EXPECT_NE(p.validate().message().find("scales"), std::string::npos);
  p = VoxelizeParams{};
  p.lim_max[1] = -30.0f;
  EXPECT_NE(p.validate().message().find("lim_max[y]"), std::string::npos);
  EXPECT_THROW(Voxelizer{p}, henav::Error);
}

TEST(Voxelize, MatchesNaiveUniqueOnRandomClouds) {
  std::mt19937 rng(test_seed());
  SCOPED_TRACE("seed " + std::to_string(test_seed()));
  VoxelizeParams p;
  p.scales = {0.5f, 1.0f, 2.0f, 4.0f, 6.0f, 8.0f};
  std::uniform_real_distribution<float> ux(-2.0f, 53.0f), uy(-27.0f, 27.0f), uz(-3.0f, 5.0f), ur(0.0f, 1.0f);
  std::vector<float> pts;
  for (int i = 0; i < 20000; ++i) {
    // clustered points so voxels hold several points
    const float x = ux(rng), y = uy(rng), z = uz(rng);
    for (int j = 0; j < 3; ++j) pts.insert(pts.end(), {x + 0.01f * j, y, z - 0.01f * j, ur(rng)});
  }
  const Voxelization a = run_once(p, pts, true);
  const Voxelization b = run_once(p, pts, false);
  EXPECT_EQ(a.kept, b.kept);
  EXPECT_EQ(a.dropped, b.dropped);
  EXPECT_EQ(a.scales[4].extent.x, 42);
  EXPECT_EQ(a.scales[4].extent.z, 5);
  for (std::size_t s = 0; s < p.scales.size(); ++s) {
    EXPECT_EQ(a.scales[s].voxels, b.scales[s].voxels);
    EXPECT_EQ(a.scales[s].point_voxel, b.scales[s].point_voxel);
    // naive: std::map over (x, y, z) of the float formula
    const GridExtent& e = a.scales[s].extent;
    std::map<std::tuple<int, int, int>, int> uniq;
    std::vector<std::tuple<int, int, int>> per_point;
    for (std::int32_t k : a.kept) {
      const float* q = &pts[static_cast<std::size_t>(k) * 4];
      const int ix = static_cast<int>(((q[0] - 0.0f) / 51.2f) * static_cast<float>(e.x));
      const int iy = static_cast<int>(((q[1] + 25.6f) / (25.6f + 25.6f)) * static_cast<float>(e.y));
      const int iz = static_cast<int>(((q[2] + 2.0f) / (4.4f + 2.0f)) * static_cast<float>(e.z));
      per_point.emplace_back(ix, iy, iz);
      uniq[{ix, iy, iz}] = 0;
    }
    int row = 0;
    for (auto& kv : uniq) kv.second = row++;
    ASSERT_EQ(a.scales[s].voxels.size(), uniq.size());
    for (std::size_t i = 0; i < per_point.size(); ++i) {
      const Coord& c = a.scales[s].voxels[static_cast<std::size_t>(a.scales[s].point_voxel[i])];
      EXPECT_EQ(std::make_tuple(c.x, c.y, c.z), per_point[i]);
      EXPECT_EQ(a.scales[s].point_voxel[i], uniq[per_point[i]]);
    }
  }
  // Running twice on one Voxelizer (bitmap reuse) gives the same result.
  Voxelizer v(p);
  v.prepare(Context{}, 100);
  v.run(pts.data(), pts.size() / 4);
  const Voxelization c = v.run(pts.data(), pts.size() / 4);
  EXPECT_EQ(c.scales[1].voxels, b.scales[1].voxels);
}

namespace {
// One voxelisation with the given context (reference, or the fast path capped at an ISA).
Voxelization run_ctx(const VoxelizeParams& p, const std::vector<float>& pts, const Context& ctx, std::size_t prep) {
  Voxelizer v(p);
  v.prepare(ctx, prep);
  return v.run(pts.data(), pts.size() / 4);
}

void expect_same(const Voxelization& a, const Voxelization& b, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.kept, b.kept);
  EXPECT_EQ(a.dropped, b.dropped);
  ASSERT_EQ(a.scales.size(), b.scales.size());
  for (std::size_t s = 0; s < a.scales.size(); ++s) {
    EXPECT_EQ(a.scales[s].voxels, b.scales[s].voxels) << "scale " << a.scales[s].scale;
    EXPECT_EQ(a.scales[s].point_voxel, b.scales[s].point_voxel) << "scale " << a.scales[s].scale;
  }
}
}  // namespace

// The fast paths (AVX-512 where the CPU has it, and the portable one) against the reference on
// many seeded shapes: grids, limits that are not binary fractions, scale lists, crop margins,
// cloud sizes around the 16-point step (0, 1, 15, 16, 17, ...), points on voxel faces, on and just
// inside the limits, and far outside.
TEST(Voxelize, FastPathsMatchReferenceOnSeededShapes) {
  const unsigned seed = test_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  const std::vector<std::vector<float>> scale_sets = {
      {0.5f, 1.0f, 2.0f, 4.0f, 8.0f}, {1.0f}, {0.5f, 1.0f, 2.0f, 4.0f, 6.0f, 8.0f}, {8.0f, 1.0f, 0.5f}, {3.0f, 1.5f}};
  const std::size_t sizes[] = {0, 1, 15, 16, 17, 31, 100, 1000, 5003};
  Context ref;
  ref.force_reference = true;
  Context fast;  // best ISA of this CPU
  Context portable;
  portable.max_isa = Isa::Scalar;
  for (int shape = 0; shape < 40; ++shape) {
    VoxelizeParams p;
    std::uniform_int_distribution<int> dim(1, 90);
    std::uniform_real_distribution<float> lo(-30.0f, 10.0f), vs(0.02f, 0.4f);
    for (std::size_t a = 0; a < 3; ++a) {
      p.size[a] = shape % 7 == 0 && a == 2 ? 1 : dim(rng);
      p.lim_min[a] = shape % 5 == 0 ? 0.0f : lo(rng);
      p.lim_max[a] = p.lim_min[a] + vs(rng) * static_cast<float>(p.size[a]);
    }
    p.crop_margin = shape % 4 == 0 ? 0.0f : shape % 4 == 1 ? 1e-4f : 0.05f;
    p.scales = scale_sets[static_cast<std::size_t>(shape) % scale_sets.size()];
    if (!p.validate()) continue;  // a scale too coarse for this grid
    const std::size_t n = sizes[static_cast<std::size_t>(shape) % std::size(sizes)] + static_cast<std::size_t>(shape);
    std::vector<float> pts;
    std::uniform_real_distribution<float> u(-0.1f, 1.1f), r(0.0f, 1.0f);
    for (std::size_t i = 0; i < n; ++i) {
      float q[3];
      for (std::size_t a = 0; a < 3; ++a) {
        const float span = p.lim_max[a] - p.lim_min[a];
        switch ((i + a) % 9) {
          case 0:  // on a scale-1 voxel face
            q[a] = p.lim_min[a] + span * static_cast<float>(rng() % static_cast<unsigned>(p.size[a] + 1)) /
                                      static_cast<float>(p.size[a]);
            break;
          case 1: q[a] = (i & 1) ? p.lim_min[a] : p.lim_max[a]; break;         // on a limit
          case 2: q[a] = std::nextafter(p.lim_max[a], -1e30f); break;          // just inside the top
          case 3: q[a] = (i & 2) ? 1e30f : -3e29f; break;                      // far outside
          default: q[a] = p.lim_min[a] + span * u(rng);
        }
      }
      if (i % 13 == 5)  // clusters: several points per voxel
        for (std::size_t a = 0; a < 3; ++a) q[a] = pts.size() >= 4 ? pts[pts.size() - 4 + a] : q[a];
      pts.insert(pts.end(), {q[0], q[1], q[2], r(rng)});
    }
    const std::string what = "shape " + std::to_string(shape) + ", " + std::to_string(n) + " points";
    const Voxelization a = run_ctx(p, pts, ref, n);
    expect_same(a, run_ctx(p, pts, fast, n), what + ", fast");
    expect_same(a, run_ctx(p, pts, portable, n), what + ", portable");
    expect_same(a, run_ctx(p, pts, fast, 0), what + ", fast, unprepared");
  }
}

// One Voxelizer over a sequence of different clouds (bitmaps, keys and buffers reused) gives
// what a fresh reference run gives for each.
TEST(Voxelize, FastPathReusedAcrossFramesMatchesReference) {
  std::mt19937 rng(test_seed() + 1);
  VoxelizeParams p;
  p.lim_min = {0.0f, -4.8f, -0.2f};  // the robot-local volume
  p.lim_max = {6.4f, 4.8f, 3.0f};
  p.size = {64, 96, 32};
  Context ctx;
  Voxelizer v(p);
  v.prepare(ctx, 4000);
  Context ref;
  ref.force_reference = true;
  for (int frame = 0; frame < 6; ++frame) {
    std::uniform_real_distribution<float> ux(-1.0f, 7.0f), uy(-5.0f, 5.0f), uz(-0.5f, 3.5f);
    std::vector<float> pts;
    const std::size_t n = 1000 + 2000 * static_cast<std::size_t>(frame % 3);  // 5000 exceeds the prepared size
    for (std::size_t i = 0; i < n; ++i) pts.insert(pts.end(), {ux(rng), uy(rng), uz(rng), 0.5f});
    const Voxelization& b = v.run(pts.data(), n);
    expect_same(run_ctx(p, pts, ref, n), b, "frame " + std::to_string(frame));
  }
}
