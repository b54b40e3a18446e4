#include "henav/map/collision.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>

#include "henav/core/error.hpp"

namespace henav::map {

namespace {

void check_inputs(const RobotBody& body, const Pose& pose, const char* where) {
  const Status st = body.validate();
  if (!st) throw Error(ErrorCode::InvalidArgument, st.message(), where);
  if (!pose.rotation.allFinite() || !pose.translation.allFinite())
    throw Error(ErrorCode::InvalidInput, "body pose is not finite", where);
}

fcl::Transform3d to_fcl(const Pose& pose) {
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.linear() = pose.rotation;
  tf.translation() = pose.translation;
  return tf;
}

std::shared_ptr<fcl::CollisionGeometryd> body_geometry(const RobotBody& body) {
  if (body.shape == RobotBody::Shape::Box)
    return std::make_shared<fcl::Boxd>(body.box_size.x(), body.box_size.y(), body.box_size.z());
  return std::make_shared<fcl::Cylinderd>(body.cylinder_radius, body.cylinder_height);
}

// World-frame bounding box of the body.
Aabb body_aabb(const RobotBody& body, const Pose& pose) {
  const Eigen::Vector3d half = body.shape == RobotBody::Shape::Box
                                   ? Eigen::Vector3d(0.5 * body.box_size)
                                   : Eigen::Vector3d(body.cylinder_radius, body.cylinder_radius,
                                                     0.5 * body.cylinder_height);
  const Eigen::Vector3d ext = pose.rotation.cwiseAbs() * half;
  return {pose.translation - ext, pose.translation + ext};
}

// Scans the cells of `region` on the lattice anchored at `anchor`, calling visit(centre) for
// each occupied one; visit returns false to stop. Returns false when stopped.
template <class Occupied, class Visit>
bool scan_cells(const Aabb& region, const Eigen::Vector3d& anchor, double res, Occupied&& occupied,
                Visit&& visit) {
  Eigen::Vector3i lo, hi;
  for (int a = 0; a < 3; ++a) {
    lo[a] = static_cast<int>(std::floor((region.min[a] - anchor[a]) / res));
    hi[a] = static_cast<int>(std::floor((region.max[a] - anchor[a]) / res));
  }
  for (int x = lo.x(); x <= hi.x(); ++x)
    for (int y = lo.y(); y <= hi.y(); ++y)
      for (int z = lo.z(); z <= hi.z(); ++z) {
        const Eigen::Vector3d c = anchor + (Eigen::Vector3d(x, y, z).array() + 0.5).matrix() * res;
        if (occupied(c) && !visit(c)) return false;
      }
  return true;
}

struct Slabs {
  bool enabled = false;
  double floor = 0.0;
  double ceiling = 0.0;
};

// Cell boxes and (optionally) the floor and ceiling as thick slabs under / over `region`.
template <class Occupied, class PerObject>
void for_each_obstacle(const Aabb& region, const Eigen::Vector3d& anchor, double res, const Slabs& slabs,
                       Occupied&& occupied, PerObject&& per_object) {
  const double tol = kContactTolerance;
  auto cell_geom = std::make_shared<fcl::Boxd>(res - 2 * tol, res - 2 * tol, res - 2 * tol);
  fcl::CollisionObjectd cell(cell_geom, fcl::Transform3d::Identity());
  if (slabs.enabled) {
    const Eigen::Vector3d extent = region.max - region.min;
    const double thick = std::max(1.0, extent.z());
    auto slab_geom = std::make_shared<fcl::Boxd>(extent.x() + 2 * res, extent.y() + 2 * res, thick);
    const Eigen::Vector3d mid = 0.5 * (region.min + region.max);
    fcl::CollisionObjectd slab(slab_geom, fcl::Transform3d::Identity());
    if (region.min.z() < slabs.floor) {
      slab.setTranslation(Eigen::Vector3d(mid.x(), mid.y(), slabs.floor - tol - 0.5 * thick));
      slab.computeAABB();
      if (!per_object(slab)) return;
    }
    if (region.max.z() > slabs.ceiling) {
      slab.setTranslation(Eigen::Vector3d(mid.x(), mid.y(), slabs.ceiling + tol + 0.5 * thick));
      slab.computeAABB();
      if (!per_object(slab)) return;
    }
  }
  scan_cells(region, anchor, res, occupied, [&](const Eigen::Vector3d& c) {
    cell.setTranslation(c);
    cell.computeAABB();
    return per_object(cell);
  });
}

template <class Occupied>
bool collides_impl(const RobotBody& body, const Pose& pose, const Eigen::Vector3d& anchor, double res,
                   const Slabs& slabs, Occupied&& occupied) {
  fcl::CollisionObjectd body_obj(body_geometry(body), to_fcl(pose));
  Aabb region = body_aabb(body, pose);
  region.min.array() -= res;
  region.max.array() += res;
  bool hit = false;
  for_each_obstacle(region, anchor, res, slabs, occupied, [&](const fcl::CollisionObjectd& obj) {
    fcl::CollisionRequestd request;
    fcl::CollisionResultd result;
    fcl::collide(&body_obj, &obj, request, result);
    hit = result.isCollision();
    return !hit;
  });
  return hit;
}

}  // namespace

bool body_collides(const OccupancyQuery& query, const RobotBody& body, const Pose& body_pose,
                   Predictions predictions) {
  check_inputs(body, body_pose, "body_collides");
  return collides_impl(body, body_pose, query.bounds().min, query.resolution(), Slabs{},
                       [&](const Eigen::Vector3d& c) { return query.state(c, predictions) == CellState::Occupied; });
}

bool body_collides(const LocalMap& map, const RobotBody& body, const Pose& body_pose, Predictions predictions) {
  check_inputs(body, body_pose, "body_collides");
  const Slabs slabs{true, map.options().floor_height, map.options().ceiling_height};
  return collides_impl(body, body_pose, Eigen::Vector3d::Zero(), map.resolution(), slabs,
                       [&](const Eigen::Vector3d& c) {
                         return map.cell_state(map.cell_index(c), predictions) == CellState::Occupied;
                       });
}

double body_distance(const LocalMap& map, const RobotBody& body, const Pose& body_pose, double max_distance,
                     Predictions predictions) {
  check_inputs(body, body_pose, "body_distance");
  if (!(max_distance >= 0.0) || !std::isfinite(max_distance))
    throw Error(ErrorCode::InvalidArgument, "max_distance must be finite and >= 0", "body_distance");
  const double res = map.resolution();
  fcl::CollisionObjectd body_obj(body_geometry(body), to_fcl(body_pose));
  const Aabb box = body_aabb(body, body_pose);
  Aabb region = box;
  region.min.array() -= max_distance + res;
  region.max.array() += max_distance + res;
  const Slabs slabs{true, map.options().floor_height, map.options().ceiling_height};
  double best = max_distance;
  for_each_obstacle(
      region, Eigen::Vector3d::Zero(), res, slabs,
      [&](const Eigen::Vector3d& c) {
        return map.cell_state(map.cell_index(c), predictions) == CellState::Occupied;
      },
      [&](const fcl::CollisionObjectd& obj) {
        // Skip objects whose bounding box is already farther than the best distance.
        const fcl::AABBd& ob = obj.getAABB();
        double gap2 = 0.0;
        for (int a = 0; a < 3; ++a) {
          const double g = std::max({0.0, ob.min_[a] - box.max[a], box.min[a] - ob.max_[a]});
          gap2 += g * g;
        }
        if (gap2 >= best * best) return true;
        fcl::DistanceRequestd request;
        fcl::DistanceResultd result;
        const double d = fcl::distance(&body_obj, &obj, request, result);
        best = std::min(best, std::max(0.0, d));
        return best > 0.0;
      });
  return best;
}

}  // namespace henav::map
