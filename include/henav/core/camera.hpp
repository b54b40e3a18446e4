#pragma once
// Pinhole depth camera model shared by the map (fusion) and the simulator (rendering).
// Defaults are the original HE-Nav / EGO-Planner camera (planner-spec.md §2.0, §5.3).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "henav/core/status.hpp"
#include "henav/core/types.hpp"

namespace henav {

struct CameraIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 387.229248046875;
  double fy = 387.229248046875;
  double cx = 321.04638671875;
  double cy = 243.44969177246094;

  Status validate() const {
    if (width <= 0 || height <= 0) return Status::failure("CameraIntrinsics: width and height must be > 0");
    if (!(fx > 0.0) || !(fy > 0.0)) return Status::failure("CameraIntrinsics: fx and fy must be > 0");
    return Status::ok();
  }
  // Optical-frame ray direction (z = 1) through pixel centre (u, v).
  Eigen::Vector3d ray(double u, double v) const { return {(u - cx) / fx, (v - cy) / fy, 1.0}; }
};

// Depth in metres along the optical axis, row-major, 0 = no return.
struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> depth;

  DepthImage() = default;
  DepthImage(int w, int h) : width(w), height(h), depth(static_cast<std::size_t>(w) * h, 0.0f) {}
  float at(int u, int v) const { return depth[static_cast<std::size_t>(v) * width + u]; }
  float& at(int u, int v) { return depth[static_cast<std::size_t>(v) * width + u]; }
};

// Fixed camera-to-body rotation of the original robot: optical z = body x (forward),
// optical x = -body y, optical y = -body z. Zero translation.
inline Pose camera_to_body() {
  Pose p;
  p.rotation << 0, 0, 1,
               -1, 0, 0,
                0, -1, 0;
  return p;
}

}  // namespace henav
