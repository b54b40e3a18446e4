#pragma once
// GroundDistanceField: a lower bound on how far the robot must drive to reach a goal on the
// floor, around the obstacles (the hybrid A* front end's ground heuristic, ours;
// docs/plan-frontend.md "Ground-distance heuristic").
//
// A Dijkstra over the floor cells of the map's bounds (8-connected, cell centres at ground
// height) from the goal's cell, or, for a goal outside the bounds, from every boundary cell
// with its straight-line distance to the goal. A cell counts as blocked only where the body
// fits nowhere inside it: the caller's BodyClearance is asked at the cell centre with a reach
// half a cell smaller than the search's, so every position the search can stand on lies in a
// free cell. distance() then divides the grid distance by the octile-to-Euclidean worst case
// (1.0824) and subtracts two cells, so it never exceeds the length of a drivable path.
// The cells the Dijkstra reaches are the goal's ground component. flight_distance() is the
// straight-line distance from p to the nearest such cell (a chamfer transform that ignores
// obstacles, less one cell). It is NOT a lower bound on the flight: a robot may drive part of
// the way first; the least flight is only the width of the band it cannot drive through. The
// front end uses it as a deliberate overestimate (docs/plan-frontend.md, measured against that
// strict bound).
// Not thread-safe; the arrays are reused across builds.
#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "henav/core/types.hpp"
#include "henav/export.hpp"
#include "henav/plan/detail/body_clearance.hpp"

namespace henav::plan::detail {

class HENAV_API GroundDistanceField {
 public:
  // The configuration to bind the field's BodyClearance with, from the search's: reach half a
  // cell narrower, every unknown cell free, centres outside the bounds blocked.
  static BodyClearanceConfig config_for(const BodyClearanceConfig& search, double res);
  // `clearance` must be bound to the map with config_for(the search's config); cells are
  // `res`-sized, aligned to multiples of res (LocalMap's convention), inside `bounds`.
  void build(BodyClearance& clearance, const Aabb& bounds, double res, double ground_z, const Eigen::Vector3d& goal);
  // Lower bound (m) on the driving distance from p to the goal; +inf when no free cell path
  // joins p's cell to the goal (the robot must fly); 0 outside the bounds or before build().
  double distance(const Eigen::Vector3d& p) const;
  // Straight-line distance (m, horizontal) from p to the goal's ground component, less one cell:
  // 0 in it, outside the bounds or before build(). Not a lower bound on the flight (see above).
  double flight_distance(const Eigen::Vector3d& p) const;
  bool built() const { return built_; }
  void clear() { built_ = false; }

 private:
  bool free_cell(BodyClearance& c, int ix, int iy);
  // The value of `grid` at p's cell; nullptr outside the bounds or before build().
  const float* at(const std::vector<float>& grid, const Eigen::Vector3d& p) const;
  std::vector<float> dist_;
  std::vector<float> to_component_;  // chamfer distance to the nearest reached cell
  std::vector<std::uint8_t> state_;  // 0 untested, 1 free, 2 blocked
  std::vector<std::pair<float, int>> heap_;
  int x0_ = 0, y0_ = 0, nx_ = 0, ny_ = 0;
  double res_ = 0.1, inv_res_ = 10.0, ground_z_ = 0.0;
  bool built_ = false;
};

}  // namespace henav::plan::detail
