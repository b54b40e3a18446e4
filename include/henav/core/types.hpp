#pragma once
// Small geometric types shared by all modules. Public structs use Vector3d / Matrix3d only
// (no fixed-size vectorisable Eigen members), so henav and robot code may be built with
// different SIMD flags without breaking alignment (see docs/architecture.md).
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace henav {

// A rigid transform: world_point = rotation * local_point + translation.
struct Pose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return rotation * p + translation; }
  Pose inverse() const {
    Pose inv;
    inv.rotation = rotation.transpose();
    inv.translation = -(inv.rotation * translation);
    return inv;
  }
  Pose operator*(const Pose& other) const {
    Pose out;
    out.rotation = rotation * other.rotation;
    out.translation = rotation * other.translation + translation;
    return out;
  }
  // Robot body pose from position and yaw (rotation about world z).
  static Pose from_xyz_yaw(const Eigen::Vector3d& position, double yaw) {
    Pose p;
    p.rotation = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    p.translation = position;
    return p;
  }
};

// Axis-aligned box [min, max].
struct Aabb {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  bool contains(const Eigen::Vector3d& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
};

}  // namespace henav
