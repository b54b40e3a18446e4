#pragma once
// Geometric primitives of the simulated worlds. Every primitive has an exact ray intersection,
// an exact signed distance, a point-inside test, an AABB and a voxel-overlap test. The collision
// shapes (FCL) live in the library's sources, not here.
//
// Frames: a box and a ring are rotated about world z by `yaw`; cylinders are vertical; spheres
// have no orientation. A ring is a torus whose centre circle (radius `radius`) lies in the
// vertical plane spanned by (-sin yaw, cos yaw, 0) and z, i.e. its axis points along
// (cos yaw, sin yaw, 0): with yaw = 0 a robot flying along +x passes through it.
#include <cstdint>
#include <optional>
#include <string_view>

#include <Eigen/Core>

#include "henav/core/status.hpp"
#include "henav/core/types.hpp"
#include "henav/export.hpp"
#include "henav/sim/semantic.hpp"

namespace henav::sim {

enum class PrimitiveType : std::uint8_t { Box = 0, Cylinder, Ring, Sphere };

HENAV_API std::string_view to_string(PrimitiveType type) noexcept;

struct HENAV_API Primitive {
  PrimitiveType type = PrimitiveType::Box;
  SemanticClass cls = SemanticClass::Wall;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_size = Eigen::Vector3d::Zero();  // Box: half extents in its own frame
  double radius = 0.0;       // Cylinder radius, Ring centre-circle radius, Sphere radius
  double half_height = 0.0;  // Cylinder
  double tube_radius = 0.0;  // Ring
  double yaw = 0.0;          // Box, Ring: rotation about world z (radians)

  static Primitive box(SemanticClass cls, const Eigen::Vector3d& centre, const Eigen::Vector3d& half_size,
                       double yaw = 0.0);
  static Primitive cylinder(SemanticClass cls, const Eigen::Vector3d& centre, double radius, double half_height);
  static Primitive ring(SemanticClass cls, const Eigen::Vector3d& centre, double radius, double tube_radius,
                        double yaw);
  static Primitive sphere(SemanticClass cls, const Eigen::Vector3d& centre, double radius);

  Status validate() const;

  // Distance along the unit direction `dir` from `origin` to the first surface point, in
  // [0, t_max]; 0 when the origin is inside. Grazing tangents may be reported either way.
  std::optional<double> intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_max) const;
  // Exact Euclidean signed distance (negative inside).
  double signed_distance(const Eigen::Vector3d& p) const;
  bool contains(const Eigen::Vector3d& p) const { return signed_distance(p) <= 0.0; }
  Aabb aabb() const;
  // Whether the primitive's interior meets the open box `box`. Exact for Box, Cylinder and
  // Sphere; for a Ring exact up to a sampling tolerance of 1/64 of the box's size along the
  // centre circle.
  bool overlaps(const Aabb& box) const;
};

}  // namespace henav::sim
