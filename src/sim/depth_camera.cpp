#include "henav/sim/depth_camera.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "henav/core/error.hpp"

namespace henav::sim {

std::string_view to_string(Sensing sensing) noexcept {
  switch (sensing) {
    case Sensing::Camera: return "camera";
    case Sensing::Truth: return "truth";
  }
  return "unknown";
}

Status DepthCameraOptions::validate() const {
  if (Status s = intrinsics.validate(); !s) return Status::failure("DepthCameraOptions.intrinsics: " + s.message());
  if (!(min_depth >= 0.0 && max_depth > min_depth && std::isfinite(max_depth)))
    return Status::failure("DepthCameraOptions: need 0 <= min_depth < max_depth (finite)");
  if (!(noise_stddev >= 0.0 && std::isfinite(noise_stddev)))
    return Status::failure("DepthCameraOptions.noise_stddev must be >= 0");
  if (!(drop_probability >= 0.0 && drop_probability <= 1.0))
    return Status::failure("DepthCameraOptions.drop_probability must be in [0, 1]");
  return Status::ok();
}

DepthCamera::DepthCamera(const DepthCameraOptions& options) : options_(options) {
  if (Status s = options_.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "DepthCamera");
  const CameraIntrinsics& k = options_.intrinsics;
  rays_.resize(static_cast<std::size_t>(k.width) * k.height);
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) rays_[static_cast<std::size_t>(v) * k.width + u] = k.ray(u, v).normalized();
}

DepthFrame DepthCamera::render(const World& world, const Pose& body_pose) {
  DepthFrame f;
  render(world, body_pose, f);
  return f;
}

void DepthCamera::render(const World& world, const Pose& body_pose, DepthFrame& out) {
  render_impl(world, body_pose, out, nullptr, nullptr);
}

void DepthCamera::render_pixels(const World& world, const Pose& body_pose, DepthFrame& out,
                                const std::vector<bool>& use_col, const std::vector<bool>& use_row) {
  const CameraIntrinsics& k = options_.intrinsics;
  if (use_col.size() != static_cast<std::size_t>(k.width) || use_row.size() != static_cast<std::size_t>(k.height))
    throw Error(ErrorCode::InvalidArgument, "pixel masks must have the image's width and height", "DepthCamera::render_pixels");
  if (options_.noise_stddev > 0.0)
    render_impl(world, body_pose, out, nullptr, nullptr);
  else
    render_impl(world, body_pose, out, &use_col, &use_row);
}

void DepthCamera::render_impl(const World& world, const Pose& body_pose, DepthFrame& out, const std::vector<bool>* use_col,
                              const std::vector<bool>* use_row) {
  const CameraIntrinsics& k = options_.intrinsics;
  const std::size_t n = rays_.size();
  out.sensing = Sensing::Camera;
  out.frame_index = next_frame_++;
  out.camera_to_world = body_pose * camera_to_body();
  if (out.depth.width != k.width || out.depth.height != k.height || out.depth.depth.size() != n)
    out.depth = DepthImage(k.width, k.height);
  if (options_.labels)
    out.labels.resize(n);
  else
    out.labels.clear();
  Rng rng(derive_seed(options_.seed, out.frame_index));
  out.dropped = options_.drop_probability > 0.0 && rng.bernoulli(options_.drop_probability);
  if (out.dropped) {
    std::fill(out.depth.depth.begin(), out.depth.depth.end(), 0.0f);
    std::fill(out.labels.begin(), out.labels.end(), SemanticClass::Empty);
    return;
  }
  const Eigen::Matrix3d& r = out.camera_to_world.rotation;
  const Eigen::Vector3d& o = out.camera_to_world.translation;
  const bool noisy = options_.noise_stddev > 0.0;
  const std::size_t w = static_cast<std::size_t>(k.width);
  for (std::size_t i = 0; i < n; ++i) {
    if (use_row != nullptr && (!(*use_row)[i / w] || !(*use_col)[i % w])) {
      out.depth.depth[i] = 0.0f;
      if (options_.labels) out.labels[i] = SemanticClass::Empty;
      continue;
    }
    const Eigen::Vector3d& dc = rays_[i];
    const double dz = dc.z();  // cosine to the optical axis
    const auto hit = world.raycast(o, r * dc, options_.max_depth / dz);
    float value = 0.0f;
    SemanticClass cls = SemanticClass::Empty;
    if (hit) {
      double depth = hit->distance * dz;
      if (depth >= options_.min_depth && depth <= options_.max_depth) {
        if (noisy) depth = std::max(0.0, depth + options_.noise_stddev * depth * rng.normal());
        value = static_cast<float>(depth);
        cls = hit->cls;
      }
    }
    out.depth.depth[i] = value;
    if (options_.labels) out.labels[i] = cls;
  }
}

TruthScan truth_points(const World& world, const Pose& body_pose, const Eigen::Vector3d& half_extent,
                       double resolution) {
  if (!(resolution > 0.0) || !(half_extent.array() > 0.0).all() || !half_extent.allFinite() ||
      !body_pose.translation.allFinite())
    throw Error(ErrorCode::InvalidArgument, "need resolution > 0, half_extent > 0 and a finite pose",
                "truth_points");
  TruthScan scan;
  scan.resolution = resolution;
  const Eigen::Vector3d& c = body_pose.translation;
  // Snap to the world lattice so points do not jitter as the robot moves.
  scan.region.min = ((c - half_extent) / resolution).array().floor().matrix() * resolution;
  scan.region.max = ((c + half_extent) / resolution).array().ceil().matrix() * resolution;
  const VoxelGrid g = world.voxelize(resolution, scan.region, VoxelRule::Overlap);
  // Occupied voxels; the solid below z = 0 contributes its top layer only (the floor surface).
  auto for_each_point = [&g](auto&& f) {
    for (int k = 0; k < g.nz; ++k)
      for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i) {
          const SemanticClass cls = g.at(i, j, k);
          if (cls == SemanticClass::Empty) continue;
          if (cls == SemanticClass::Floor && k + 1 < g.nz && g.at(i, j, k + 1) == SemanticClass::Floor) continue;
          f(i, j, k, cls);
        }
  };
  // Count first, so the point list is allocated once (the scan is large: tens of thousands).
  std::size_t count = 0;
  for_each_point([&count](int, int, int, SemanticClass) { ++count; });
  scan.points.reserve(count);
  for_each_point([&](int i, int j, int k, SemanticClass cls) { scan.points.push_back({g.centre(i, j, k), cls}); });
  return scan;
}

}  // namespace henav::sim
