#pragma once
// The robot's collision body, centred on the body pose. The original code has no body model
// (it inflates the map by 0.1 m); the default is a box the size of a small AGR (rotor guards
// included): 0.4 x 0.4 x 0.2 m. Used by map collision queries and by the simulator.
#include <Eigen/Core>

#include "henav/core/status.hpp"

namespace henav {

struct RobotBody {
  enum class Shape { Box, Cylinder };
  Shape shape = Shape::Box;
  Eigen::Vector3d box_size = Eigen::Vector3d(0.4, 0.4, 0.2);  // full extents x, y, z (body frame)
  double cylinder_radius = 0.2;                               // vertical axis
  double cylinder_height = 0.2;

  Status validate() const {
    if (shape == Shape::Box && !(box_size.array() > 0.0).all())
      return Status::failure("RobotBody.box_size: every extent must be > 0");
    if (shape == Shape::Cylinder && !(cylinder_radius > 0.0 && cylinder_height > 0.0))
      return Status::failure("RobotBody: cylinder_radius and cylinder_height must be > 0");
    return Status::ok();
  }
  // Half of the vertical extent: the body centre height when standing on the floor (z = 0).
  double half_height() const { return shape == Shape::Box ? 0.5 * box_size.z() : 0.5 * cylinder_height; }
  // Radius of the smallest vertical cylinder that contains the body.
  double footprint_radius() const {
    return shape == Shape::Box ? 0.5 * box_size.head<2>().norm() : cylinder_radius;
  }
};

}  // namespace henav
