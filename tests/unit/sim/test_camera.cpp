#include <gtest/gtest.h>

#include <cmath>

#include "henav/core/error.hpp"
#include "henav/sim/depth_camera.hpp"
#include "henav/sim/world_gen.hpp"

using Eigen::Vector3d;
using henav::CameraIntrinsics;
using henav::Pose;
using namespace henav::sim;

namespace {
// A tall wall whose face is at x = face (perpendicular to the optical axis when yaw = 0).
WorldSpec wall_at(double face) {
  WorldSpec s;
  s.bounds.min = Vector3d(-10, -10, 0);
  s.bounds.max = Vector3d(10, 10, 5);
  s.obstacles.push_back(Primitive::box(SemanticClass::Wall, {face + 0.1, 0, 2.5}, {0.1, 8, 2.5}));
  return s;
}
const Pose kBody = Pose::from_xyz_yaw({0, 0, 1}, 0.0);

// The pixel whose ray is closest to the optical axis.
int cu() { return static_cast<int>(std::lround(CameraIntrinsics{}.cx)); }
int cv() { return static_cast<int>(std::lround(CameraIntrinsics{}.cy)); }
}  // namespace

TEST(Camera, WallDepthIsDistanceAlongTheOpticalAxis) {
  const World w(wall_at(3.0));
  DepthCamera cam;
  const DepthFrame f = cam.render(w, kBody);
  EXPECT_EQ(f.sensing, Sensing::Camera);
  EXPECT_FALSE(f.dropped);
  ASSERT_EQ(f.depth.width, 640);
  ASSERT_EQ(f.depth.height, 480);
  EXPECT_NEAR(f.depth.at(cu(), cv()), 3.0, 1e-5);
  EXPECT_NEAR(f.depth.at(0, 0), 3.0, 1e-5);     // off-centre: depth, not ray length
  EXPECT_NEAR(f.depth.at(639, 100), 3.0, 1e-5);
  // Lower rows see the floor at depth fy / (v - cy) * height.
  const CameraIntrinsics k;
  for (int v : {400, 479}) EXPECT_NEAR(f.depth.at(320, v), 1.0 * k.fy / (v - k.cy), 1e-4) << v;
}

TEST(Camera, ExtrinsicMapsOpticalZToBodyX) {
  const Pose body = Pose::from_xyz_yaw({1, 2, 1}, 1.2);
  DepthCamera cam;
  const DepthFrame f = cam.render(World(), body);
  EXPECT_NEAR((f.camera_to_world.rotation.col(2) - body.rotation.col(0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((f.camera_to_world.rotation.col(0) + body.rotation.col(1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((f.camera_to_world.rotation.col(1) + body.rotation.col(2)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((f.camera_to_world.translation - body.translation).norm(), 0.0, 1e-12);
}

TEST(Camera, YawedRobotSeesWallAlongY) {
  WorldSpec s;
  s.obstacles.push_back(Primitive::box(SemanticClass::Wall, {0, 2.6, 2.5}, {8, 0.1, 2.5}));
  DepthCamera cam;
  const DepthFrame f = cam.render(World(s), Pose::from_xyz_yaw({0, 0, 1}, 3.14159265358979323846 / 2));
  EXPECT_NEAR(f.depth.at(cu(), cv()), 2.5, 1e-5);
  EXPECT_NEAR(f.depth.at(10, 10), 2.5, 1e-5);
}

TEST(Camera, NearerBoxOccludesAndLabelsFollow) {
  WorldSpec s = wall_at(3.0);
  s.obstacles.push_back(Primitive::box(SemanticClass::Pillar, {2.0, 0, 1}, {0.2, 0.3, 0.3}));
  DepthCameraOptions opt;
  opt.labels = true;
  DepthCamera cam(opt);
  const DepthFrame f = cam.render(World(s), kBody);
  ASSERT_EQ(f.labels.size(), 640u * 480u);
  const std::size_t centre = static_cast<std::size_t>(cv()) * 640 + cu();
  EXPECT_NEAR(f.depth.at(cu(), cv()), 1.8, 1e-5);
  EXPECT_EQ(f.labels[centre], SemanticClass::Pillar);
  EXPECT_NEAR(f.depth.at(0, 0), 3.0, 1e-5);
  EXPECT_EQ(f.labels[0], SemanticClass::Wall);
  EXPECT_EQ(f.labels[479 * 640 + 320], SemanticClass::Floor);
}

TEST(Camera, OutOfRangeGivesZero) {
  DepthCamera cam;
  DepthFrame f = cam.render(World(wall_at(6.0)), kBody);  // beyond 5 m
  EXPECT_EQ(f.depth.at(cu(), cv()), 0.0f);
  EXPECT_EQ(f.depth.at(0, 0), 0.0f);
  WorldSpec s;
  s.obstacles.push_back(Primitive::box(SemanticClass::Wall, {0.2, 0, 1}, {0.05, 3, 3}));  // face at 0.15 m
  f = cam.render(World(s), kBody);
  EXPECT_EQ(f.depth.at(cu(), cv()), 0.0f);
  f = cam.render(World(), Pose::from_xyz_yaw({0, 0, 1}, 0.0));
  EXPECT_EQ(f.depth.at(cu(), 10), 0.0f);  // sky
}

TEST(Camera, NoiseIsSeededAndReproducible) {
  const World w(wall_at(3.0));
  DepthCameraOptions opt;
  opt.noise_stddev = 0.01;
  opt.seed = 5;
  DepthCamera a(opt), b(opt);
  opt.seed = 6;
  DepthCamera c(opt);
  const DepthFrame fa = a.render(w, kBody), fb = b.render(w, kBody), fc = c.render(w, kBody);
  EXPECT_EQ(fa.depth.depth, fb.depth.depth);
  EXPECT_NE(fa.depth.depth, fc.depth.depth);
  // Next frame differs; replaying the frame index reproduces it.
  const DepthFrame fa2 = a.render(w, kBody);
  EXPECT_NE(fa.depth.depth, fa2.depth.depth);
  b.set_next_frame_index(1);
  EXPECT_EQ(b.render(w, kBody).depth.depth, fa2.depth.depth);
  // Depth-proportional spread around the true 3 m on the upper (wall) half.
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int v = 0; v < 200; ++v)
    for (int u = 0; u < 640; ++u) {
      const double d = fa.depth.at(u, v) - 3.0;
      sum += d;
      sum2 += d * d;
      ++n;
    }
  EXPECT_NEAR(sum / n, 0.0, 0.002);
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.03, 0.003);
}

TEST(Camera, DroppedFramesAreSeeded) {
  const World w(wall_at(3.0));
  DepthCameraOptions opt;
  opt.intrinsics.width = 32;
  opt.intrinsics.height = 24;
  opt.intrinsics.cx = 16;
  opt.intrinsics.cy = 12;
  opt.drop_probability = 0.3;
  opt.seed = 9;
  DepthCamera a(opt), b(opt);
  int dropped = 0;
  for (int i = 0; i < 200; ++i) {
    const DepthFrame fa = a.render(w, kBody);
    const DepthFrame fb = b.render(w, kBody);
    EXPECT_EQ(fa.dropped, fb.dropped);
    EXPECT_EQ(fa.frame_index, static_cast<std::uint64_t>(i));
    if (fa.dropped) {
      ++dropped;
      for (float d : fa.depth.depth) ASSERT_EQ(d, 0.0f);
    }
  }
  EXPECT_GT(dropped, 30);
  EXPECT_LT(dropped, 90);
}

TEST(Camera, OptionsValidate) {
  DepthCameraOptions opt;
  EXPECT_TRUE(opt.validate());
  opt.max_depth = 0.1;
  EXPECT_FALSE(opt.validate());
  EXPECT_THROW(DepthCamera{opt}, henav::Error);
  opt = DepthCameraOptions{};
  opt.drop_probability = 1.5;
  EXPECT_FALSE(opt.validate());
  EXPECT_EQ(to_string(Sensing::Camera), "camera");
  EXPECT_EQ(to_string(Sensing::Truth), "truth");
}

TEST(Camera, TruthPointsAreLabelledVoxelsAroundTheRobot) {
  WorldSpec s;
  s.obstacles.push_back(Primitive::box(SemanticClass::Pillar, {2.0, 0.0, 0.5}, {0.25, 0.25, 0.45}));
  s.obstacles.push_back(Primitive::box(SemanticClass::Wall, {9.0, 0, 0.5}, {0.3, 0.3, 0.5}));  // outside the box
  const TruthScan scan = truth_points(World(s), Pose::from_xyz_yaw({0, 0, 0.1}, 0.0), Vector3d(3, 3, 2), 0.1);
  EXPECT_EQ(scan.sensing, Sensing::Truth);
  std::size_t pillar = 0, floor = 0;
  for (const auto& p : scan.points) {
    EXPECT_TRUE(scan.region.contains(p.position));
    EXPECT_NE(p.cls, SemanticClass::Wall);
    if (p.cls == SemanticClass::Pillar) ++pillar;
    if (p.cls == SemanticClass::Floor) {
      ++floor;
      EXPECT_NEAR(p.position.z(), -0.05, 1e-9);  // floor surface layer only
    }
  }
  EXPECT_EQ(pillar, 6u * 6u * 10u);
  EXPECT_EQ(floor, 60u * 60u);
}

// render_pixels (the trial harness renders only the pixels the map reads): the rendered pixels,
// labels, frame index and pose are render()'s; the others are 0 / Empty; with noise, every pixel
// is rendered, exactly as render() does.
TEST(Camera, RenderPixelsMatchesRenderOnTheChosenPixels) {
  const World w = generate_world(WorldKind::Room, 1);
  for (const double noise : {0.0, 0.01}) {
    DepthCameraOptions o;
    o.labels = true;
    o.noise_stddev = noise;
    o.seed = 5;
    DepthCamera full(o), part(o);
    std::vector<bool> cols(static_cast<std::size_t>(o.intrinsics.width)), rows(static_cast<std::size_t>(o.intrinsics.height));
    for (std::size_t u = 0; u < cols.size(); ++u) cols[u] = u % 2 == 1;
    for (std::size_t v = 0; v < rows.size(); ++v) rows[v] = v % 3 != 0;
    DepthFrame a, b;
    std::size_t rendered = 0, returns = 0;
    for (int i = 0; i < 4; ++i) {
      const Pose body = Pose::from_xyz_yaw({-8.0 + 2.5 * i, 0.3 * i, 0.1 + 0.4 * i}, 0.4 * i - 0.3);
      full.render(w, body, a);
      part.render_pixels(w, body, b, cols, rows);
      ASSERT_EQ(a.frame_index, b.frame_index);
      ASSERT_EQ(a.dropped, b.dropped);
      ASSERT_EQ(a.camera_to_world.translation, b.camera_to_world.translation);
      for (int v = 0; v < o.intrinsics.height; ++v)
        for (int u = 0; u < o.intrinsics.width; ++u) {
          const std::size_t k = static_cast<std::size_t>(v) * o.intrinsics.width + u;
          if (noise > 0.0 || (cols[static_cast<std::size_t>(u)] && rows[static_cast<std::size_t>(v)])) {
            ASSERT_EQ(a.depth.depth[k], b.depth.depth[k]) << u << "," << v;
            ASSERT_EQ(a.labels[k], b.labels[k]);
            ++rendered;
            returns += a.depth.depth[k] > 0.0f;
          } else {
            ASSERT_EQ(b.depth.depth[k], 0.0f);
            ASSERT_EQ(b.labels[k], SemanticClass::Empty);
          }
        }
    }
    EXPECT_GT(returns, rendered / 8);  // the room is seen, not empty frames
  }
  DepthCamera cam;
  DepthFrame f;
  EXPECT_THROW(cam.render_pixels(w, kBody, f, std::vector<bool>(3), std::vector<bool>(480)), henav::Error);
}
