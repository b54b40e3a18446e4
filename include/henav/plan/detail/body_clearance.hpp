#pragma once
// BodyClearance: "does the robot body fit at p" against the inflated map, exact and cached.
// Shared by the hybrid A* front end and (through BodySpaceMap) by the back end, so the two see
// the same configuration space.
//
// The body fits at p when every map cell meeting the axis-aligned box p +- reach is free
// (is_occupied_inflated false; and not Unknown where the config says unknown is blocked). With `reach` the
// largest horizontal half-extent of the body over all yaws (its footprint radius) plus a margin,
// the answer holds for every heading. The cell range [lo, hi] of p is exact; ranges are covered
// by inflated queries 2 * inflation_cells + 1 cells apart (the map's inflation fills the gaps).
// Below the floor: a centre lower than `ground_z` never fits; the range's lower z is clamped to
// the floor cell (the map's floor is not an obstacle). Assumes map cells aligned to multiples
// of the resolution (LocalMap's convention).
//
// Cache: a dense array indexed by the range's lower cell, 2 bits (unknown / free / blocked) for
// each of the 8 (ext_x, ext_y, ext_z) combinations a box of this size can span, stamped with a
// generation (reset() is O(1)). It grows to the largest map seen and is reused: after warm-up
// free() allocates nothing. Not thread-safe.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "henav/core/robot_body.hpp"
#include "henav/core/types.hpp"
#include "henav/export.hpp"
#include "henav/map/occupancy_query.hpp"

namespace henav::plan::detail {

struct BodyClearanceConfig {
  Eigen::Vector3d reach = Eigen::Vector3d(0.3, 0.3, 0.12);  // m, half-extents of the checked box
  double ground_z = 0.1;          // m, lowest allowed body-centre z (floor + half height)
  double floor_height = 0.0;      // m, the floor (cells below it are not asked)
  int inflation_cells = 1;        // the map's inflation in whole cells (0 = ask every cell)
  bool unknown_is_occupied = false;
  // Unknown cells whose centres lie in unknown_box count as blocked, except those in
  // unknown_exempt (unknown_is_occupied: everywhere). Empty boxes (min > max): none.
  Aabb unknown_box{Eigen::Vector3d::Ones(), Eigen::Vector3d::Zero()};
  Aabb unknown_exempt{Eigen::Vector3d::Ones(), Eigen::Vector3d::Zero()};
  bool outside_is_blocked = true; // a centre outside the map's bounds does not fit
  map::Predictions predictions = map::Predictions::Include;
  // Half-extents of the grown body in its own frame (x forward, y left). Non-zero: free_at_yaw()
  // can admit a place the any-yaw box blocks, by checking the body's bounding box at that yaw.
  Eigen::Vector2d yaw_half_extents = Eigen::Vector2d::Zero();
};

// Half-extents of the box that holds `body` grown by `margin` on every side, at any yaw: the
// footprint radius of the grown body horizontally, the grown half height vertically. A body
// check with this reach agrees with (is never less conservative than) a yaw-aware check of the
// grown body (Trajectory::check_collision with the body grown by the same margin).
inline Eigen::Vector3d body_reach(const RobotBody& body, double margin) {
  const double r = body.shape == RobotBody::Shape::Box
                       ? (0.5 * body.box_size.head<2>() + Eigen::Vector2d::Constant(margin)).norm()
                       : body.cylinder_radius + margin;
  return Eigen::Vector3d(r, r, body.half_height() + margin);
}

// Half-extents of the grown body in its own frame (0 for a cylinder, which no yaw changes), for
// BodyClearanceConfig::yaw_half_extents.
inline Eigen::Vector2d body_half_extents(const RobotBody& body, double margin) {
  if (body.shape != RobotBody::Shape::Box) return Eigen::Vector2d::Zero();
  return 0.5 * body.box_size.head<2>() + Eigen::Vector2d::Constant(margin);
}

// Half-extents of the world-axis box that holds a box of half-extents h turned by yaw.
inline Eigen::Vector2d reach_at_yaw(const Eigen::Vector2d& h, double yaw) {
  const double c = std::abs(std::cos(yaw)), s = std::abs(std::sin(yaw));
  return {c * h.x() + s * h.y(), s * h.x() + c * h.y()};
}

// The same over every yaw within tol of yaw (the largest extent per axis).
inline Eigen::Vector2d reach_over_yaws(const Eigen::Vector2d& h, double yaw, double tol) {
  Eigen::Vector2d r = reach_at_yaw(h, yaw - tol).cwiseMax(reach_at_yaw(h, yaw + tol));
  // Between the ends an extent peaks (at the half diagonal) where a corner points along its
  // axis: x at +-phi (mod pi), y at +-(pi/2 - phi).
  constexpr double kPi = 3.14159265358979323846;
  const double phi = std::atan2(h.y(), h.x());
  const auto peaks_inside = [&](double a) {
    for (double a0 : {a, -a}) {
      const double k = std::ceil((yaw - tol - a0) / kPi);
      if (a0 + k * kPi <= yaw + tol) return true;
    }
    return false;
  };
  if (peaks_inside(phi)) r.x() = h.norm();
  if (peaks_inside(0.5 * kPi - phi)) r.y() = h.norm();
  return r;
}

class HENAV_API BodyClearance {
 public:
  // Binds the map and the body for the next queries; O(1) except when the cache must grow.
  void reset(const map::OccupancyQuery& map, const BodyClearanceConfig& config);
  // True when the body fits at p (see above). NaN -> false.
  bool free(const Eigen::Vector3d& p) { return free(p, cfg_.outside_is_blocked); }
  // Same, with the window-edge rule given per call (the cached answers do not depend on it), so
  // one cache can serve a user that rejects centres outside the map and one that does not.
  bool free(const Eigen::Vector3d& p, bool outside_is_blocked);
  // The uncached answer (reference for tests and the fallback for unusual ranges).
  bool free_uncached(const Eigen::Vector3d& p) const;
  // Whether the body turned to `yaw` fits at p: free(p), or, where that any-yaw box is blocked
  // and yaw_half_extents is set, the same rules on the box that holds the body at this yaw
  // (uncached: asked only next to obstacles). NaN yaw: free(p).
  // With yaw_tolerance > 0: the body at every yaw within that of yaw (reach_over_yaws); grow
  // (m) is added to yaw_half_extents for this call.
  bool free_at_yaw(const Eigen::Vector3d& p, double yaw, bool outside_is_blocked, double yaw_tolerance = 0.0,
                   double grow = 0.0);
  bool free_at_yaw(const Eigen::Vector3d& p, double yaw) { return free_at_yaw(p, yaw, cfg_.outside_is_blocked); }
  // free_at_yaw's second step alone, for a caller that already found free(p) false.
  bool free_turned(const Eigen::Vector3d& p, double yaw, bool outside_is_blocked, double yaw_tolerance = 0.0,
                   double grow = 0.0) const;

  std::size_t evaluations() const { return evaluations_; }  // ranges computed on the map since reset()
  std::size_t lookups() const { return lookups_; }
  const BodyClearanceConfig& config() const { return cfg_; }
  // Whether some cell of unknown_box is Unknown (and not exempt), i.e. the box can block.
  bool box_has_unknown() const { return box_has_unknown_; }
  // Whether no cell the body at p covers (its range, from the floor up) is Unknown, whatever the
  // unknown rules say: the body's box there has been seen.
  bool seen(const Eigen::Vector3d& p) const;
  const map::OccupancyQuery* map() const { return map_; }

 private:
  bool range(const Eigen::Vector3d& p, Eigen::Vector3i& lo, Eigen::Vector3i& hi) const;
  void range_with(const Eigen::Vector3d& p, const Eigen::Vector3d& reach, Eigen::Vector3i& lo, Eigen::Vector3i& hi) const;
  bool outside(const Eigen::Vector3d& p) const;  // the cell holding p is outside the map's bounds
  bool compute(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) const;
  bool any_unknown(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) const;
  bool any_unknown_cell(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) const;  // asks the map
  void fill_unknown_mask();

  const map::OccupancyQuery* map_ = nullptr;
  BodyClearanceConfig cfg_{};
  double res_ = 0.1;
  double inv_res_ = 10.0;  // 1 / res_: the hot queries multiply (a division per axis cost ~10 % of a search)
  int floor_cell_ = 0;
  Eigen::Vector3i cell_lo_ = Eigen::Vector3i::Zero(), cell_hi_ = Eigen::Vector3i::Zero();
  Eigen::Vector3i cell_last_ = Eigen::Vector3i::Zero();  // last cell inside the bounds
  Eigen::Vector3i base_ = Eigen::Vector3i::Zero(), dims_ = Eigen::Vector3i::Zero();
  Eigen::Vector3i ext0_ = Eigen::Vector3i::Zero();  // smallest ext per axis; ext0 and ext0 + 1 are cached
  // Unknown-and-blocked per cell of unknown_box (clipped to the map), filled by reset(): one
  // state() call per cell once, instead of one per cell of every range computed there.
  Eigen::Vector3i ubox_lo_ = Eigen::Vector3i::Zero(), ubox_n_ = Eigen::Vector3i::Zero();
  std::vector<std::uint8_t> unknown_mask_;
  bool box_has_unknown_ = false;
  std::vector<std::uint32_t> cache_;  // (generation << 16) | 8 x 2 bits
  std::uint32_t gen_ = 0;
  mutable std::size_t evaluations_ = 0;
  std::size_t lookups_ = 0;
};

// The configuration space of the body as an OccupancyQuery: is_occupied_inflated(p) is true
// where the body does not fit at p (BodyClearance with outside_is_blocked false, so the window
// edge behaves as the plain map's). The back end runs on it unchanged: its point checks, guide
// A* and {p, v} pairs then keep the whole body, not only its centre, out of obstacles.
// state() and ray_blocked() answer for the centre point, like the wrapped map, except that
// ray_blocked(inflated = true) walks the configuration space at a quarter cell.
class HENAV_API BodySpaceMap final : public map::OccupancyQuery {
 public:
  explicit BodySpaceMap(BodyClearance* clearance) : c_(clearance) {}
  // Rebinds to another clearance (e.g. the front end's, to reuse its cache).
  void bind(BodyClearance* clearance) { c_ = clearance; }
  double resolution() const override { return c_->map()->resolution(); }
  Aabb bounds() const override { return c_->map()->bounds(); }
  map::CellState state(const Eigen::Vector3d& p, map::Predictions predictions = map::Predictions::Include) const override {
    return c_->map()->state(p, predictions);
  }
  bool is_occupied_inflated(const Eigen::Vector3d& p, map::Predictions = map::Predictions::Include) const override {
    return !c_->free(p, false);
  }
  bool ray_blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool inflated,
                   map::Predictions predictions = map::Predictions::Include,
                   Eigen::Vector3d* hit = nullptr) const override;

 private:
  BodyClearance* c_;
};

}  // namespace henav::plan::detail
