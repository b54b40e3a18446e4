#pragma once
// A pinhole depth camera rendered by exact ray casting with occlusion, and the labelled
// ground-truth sensing mode. Every result says which sensing produced it.
#include <cstdint>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "henav/core/camera.hpp"
#include "henav/core/status.hpp"
#include "henav/core/types.hpp"
#include "henav/export.hpp"
#include "henav/sim/rng.hpp"
#include "henav/sim/semantic.hpp"
#include "henav/sim/world.hpp"

namespace henav::sim {

enum class Sensing : std::uint8_t { Camera = 0, Truth };

HENAV_API std::string_view to_string(Sensing sensing) noexcept;

struct HENAV_API DepthCameraOptions {
  CameraIntrinsics intrinsics{};  // 640 x 480, fx = fy = 387.229 (planner-spec §2.0)
  double min_depth = 0.2;         // depth filter of the original (§2.0): returns outside -> 0
  double max_depth = 5.0;
  double noise_stddev = 0.0;      // Gaussian noise, stddev = noise_stddev * depth (per metre)
  double drop_probability = 0.0;  // chance that a whole frame is dropped
  std::uint64_t seed = 0;         // noise and drops; frame n uses derive_seed(seed, n)
  bool labels = false;            // also fill DepthFrame::labels
  Status validate() const;
};

struct DepthFrame {
  Sensing sensing = Sensing::Camera;
  DepthImage depth;                   // metres along the optical axis, 0 = no return
  std::vector<SemanticClass> labels;  // per pixel when enabled (Empty = no return), else empty
  bool dropped = false;               // a dropped frame has an all-zero depth image
  std::uint64_t frame_index = 0;
  Pose camera_to_world;               // body_pose * camera_to_body()
};

// Rendering reuses the frame's buffers: after the first call with a given frame it allocates
// nothing. Not thread-safe (frame counter); use one camera per thread.
class HENAV_API DepthCamera {
 public:
  // Throws henav::Error(InvalidArgument) when options.validate() fails.
  explicit DepthCamera(const DepthCameraOptions& options = {});

  const DepthCameraOptions& options() const { return options_; }
  DepthFrame render(const World& world, const Pose& body_pose);
  void render(const World& world, const Pose& body_pose, DepthFrame& out);
  // Renders only the pixels (u, v) with use_col[u] and use_row[v] (sizes width and height); the
  // others read 0 ("no return") and label Empty. The rendered pixels, the frame index, the drop
  // draw and the pose are exactly render()'s. With noise (noise_stddev > 0) every pixel is
  // rendered, since the noise draws run in pixel order. For a consumer that reads a known
  // subset (LocalMap reads every pixel_skip-th pixel): the trial harness uses it.
  void render_pixels(const World& world, const Pose& body_pose, DepthFrame& out, const std::vector<bool>& use_col,
                     const std::vector<bool>& use_row);
  // Next frame index (reproducible sequences: same seed and same index give the same noise).
  std::uint64_t next_frame_index() const { return next_frame_; }
  void set_next_frame_index(std::uint64_t index) { next_frame_ = index; }

 private:
  void render_impl(const World& world, const Pose& body_pose, DepthFrame& out, const std::vector<bool>* use_col,
                   const std::vector<bool>* use_row);

  DepthCameraOptions options_;
  std::vector<Eigen::Vector3d> rays_;  // unit directions in the optical frame
  std::uint64_t next_frame_ = 0;
};

struct LabelledPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  SemanticClass cls = SemanticClass::Empty;
};

struct TruthScan {
  Sensing sensing = Sensing::Truth;
  Aabb region;  // the voxelised box (snapped to the world lattice of `resolution`)
  double resolution = 0.1;
  std::vector<LabelledPoint> points;  // world-frame centres of occupied voxels
};

// Labelled ground truth around the robot: centres of occupied voxels (Overlap rule; the floor
// only where the box reaches below z = 0) within body_position +- half_extent. The original
// planner effectively received this (±5.5 x 5.5 x 4.5 m, planner-spec §5.3).
HENAV_API TruthScan truth_points(const World& world, const Pose& body_pose,
                                 const Eigen::Vector3d& half_extent = Eigen::Vector3d(5.5, 5.5, 4.5),
                                 double resolution = 0.1);

}  // namespace henav::sim
