#pragma once
// OccupancyQuery: the narrow, read-only map interface the planner uses, so henav::plan never
// depends on the map's internals. Implemented by henav::map::LocalMap and by synthetic test
// grids. Const queries are safe to run concurrently with each other (not with map updates).
#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "henav/core/types.hpp"

namespace henav::map {

enum class CellState : std::uint8_t { Unknown = 0, Free = 1, Occupied = 2 };

// Whether a query also counts voxels predicted occupied by the network (prediction layer).
enum class Predictions : std::uint8_t { Exclude = 0, Include = 1 };

class OccupancyQuery {
 public:
  virtual ~OccupancyQuery() = default;

  // Edge length of one cell in metres.
  virtual double resolution() const = 0;
  // The world-frame box the map currently covers (the sliding window). Outside it every
  // point is Unknown, except below the floor / above the ceiling, which are Occupied.
  virtual Aabb bounds() const = 0;

  // Raw (not inflated) state of the cell containing p. Below the floor and above the ceiling
  // are Occupied; outside the window Unknown. Predicted voxels count as Occupied when
  // `predictions` is Include and the cell is still unobserved.
  virtual CellState state(const Eigen::Vector3d& p,
                          Predictions predictions = Predictions::Include) const = 0;

  // True when the cell containing p is within the inflation radius of an occupied cell (or is
  // below the floor / above the ceiling). Unknown cells are not occupied: the caller decides
  // how to treat them with is_known().
  virtual bool is_occupied_inflated(const Eigen::Vector3d& p,
                                    Predictions predictions = Predictions::Include) const = 0;

  // Walks the cells on the segment from -> to; returns true and the first blocked cell centre
  // in *hit (if non-null) when a cell is occupied (inflated when `inflated` is true).
  virtual bool ray_blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool inflated,
                           Predictions predictions = Predictions::Include,
                           Eigen::Vector3d* hit = nullptr) const = 0;

  bool is_occupied(const Eigen::Vector3d& p, Predictions predictions = Predictions::Include) const {
    return state(p, predictions) == CellState::Occupied;
  }
  bool is_known(const Eigen::Vector3d& p, Predictions predictions = Predictions::Include) const {
    return state(p, predictions) != CellState::Unknown;
  }
};

// Samples the segment from -> to at most `step` apart (both ends included) and returns true at
// the first sample whose cell is occupied (is_occupied_inflated when `inflated`), that sample in
// *hit. For OccupancyQuery views that have no cell walk of their own.
inline bool ray_blocked_by_samples(const OccupancyQuery& m, const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                                   bool inflated, Predictions predictions, double step, Eigen::Vector3d* hit) {
  const int n = std::max(1, static_cast<int>(std::ceil((to - from).norm() / step)));
  for (int k = 0; k <= n; ++k) {
    const Eigen::Vector3d q = from + (to - from) * (static_cast<double>(k) / n);
    if (inflated ? m.is_occupied_inflated(q, predictions) : m.state(q, predictions) == CellState::Occupied) {
      if (hit) *hit = q;
      return true;
    }
  }
  return false;
}

}  // namespace henav::map
