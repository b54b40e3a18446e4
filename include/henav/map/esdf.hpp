#pragma once
// Esdf: an exact 3-D Euclidean signed distance field over a box of any OccupancyQuery, for the
// ESDF-based baseline planner only (DESIGN.md: the map component owns the ESDF; AG-Planner is
// ESDF-free). The TABV / AGRNav / Fast-Planner planners keep such a field (sdf_map) and query
// distance and gradient by trilinear interpolation; this is the same data, built on demand.
//
// Build: every cell of the box (aligned to multiples of the map resolution, as LocalMap) is an
// obstacle when the map says so (inflated occupancy by default, as Fast-Planner's
// updateESDF3d, which reads the inflated buffer), then the squared distance transform of
// Felzenszwalb & Huttenlocher (lower envelope of parabolas, one pass per axis, O(cells)) gives,
// for every cell centre, the exact Euclidean distance to the nearest obstacle cell centre. The
// same transform of the complement gives the depth inside obstacles. As Fast-Planner, the
// signed value is
//   d = dist_to_nearest_obstacle            (free cell)
//   d = -(dist_to_nearest_free - res)       (obstacle cell: 0 on its surface layer, -res deeper)
// Cells outside the box are not part of the field (the floor and ceiling of a LocalMap are
// Occupied outside its z band: give a box inside that band, or they become obstacles).
// A box with no obstacle at all gives +max_distance everywhere; one with no free cell gives
// -max_distance. Distances are capped at +-max_distance (default: no cap in practice).
//
// Queries: distance(p) and gradient(p) are the trilinear interpolation of the cell-centre values
// (and its exact derivative: piecewise, continuous in value, not in gradient, across cell
// centres). Points outside the box of cell centres are clamped onto it (the gradient component
// along a clamped axis is 0). Queries are const, allocation-free and thread-safe against each
// other; build() reuses its buffers (no allocation once sized for the largest box).
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "henav/core/status.hpp"
#include "henav/core/types.hpp"
#include "henav/export.hpp"
#include "henav/map/occupancy_query.hpp"

namespace henav::map {

struct HENAV_API EsdfOptions {
  // true: obstacles are is_occupied_inflated() cells (Fast-Planner / TABV sdf_map reads the
  // inflated buffer); false: raw state() == Occupied cells.
  bool use_inflated = true;
  // Unknown cells count as obstacles (false: free, as EGO / Fast-Planner searches treat them).
  bool unknown_is_occupied = false;
  Predictions predictions = Predictions::Include;
  double max_distance = 1e4;  // m, cap on |d| (and the value of an obstacle-free box)
  std::size_t max_cells = 64u * 1024u * 1024u;  // memory guard: build() refuses larger boxes
  Status validate() const;
};

struct EsdfBuildStats {
  std::size_t cells = 0;
  std::size_t obstacle_cells = 0;
  double occupancy_ms = 0.0;  // reading the map
  double transform_ms = 0.0;  // the distance transforms
  double total_ms() const { return occupancy_ms + transform_ms; }
};

class HENAV_API Esdf {
 public:
  // Throws henav::Error(InvalidArgument) when options.validate() fails.
  explicit Esdf(const EsdfOptions& options = {});

  const EsdfOptions& options() const noexcept { return options_; }

  // Rebuilds over the cells of `region` (snapped outward to whole cells of map.resolution())
  // from `map`. Returns a failure (and leaves the field empty) for a non-finite or empty region,
  // a bad resolution or more than max_cells cells. Never throws for those.
  Status build(const OccupancyQuery& map, const Aabb& region, EsdfBuildStats* stats = nullptr);
  // Same from an explicit grid (x fastest: index = (z * ny + y) * nx + x; nonzero = obstacle)
  // whose cell (0, 0, 0) has its minimum corner at `origin`. For tests and other callers with a
  // grid of their own.
  Status build_from_grid(const std::vector<std::uint8_t>& obstacle, const Eigen::Vector3i& dims, double resolution,
                         const Eigen::Vector3d& origin);

  bool empty() const noexcept { return dist_.empty(); }
  void clear() noexcept;
  double resolution() const noexcept { return res_; }
  Eigen::Vector3i dims() const noexcept { return {n_[0], n_[1], n_[2]}; }
  // The covered box (cell corners).
  Aabb bounds() const;
  // Minimum corner of cell (0, 0, 0).
  const Eigen::Vector3d& origin() const noexcept { return origin_; }

  // Signed distance at the centre of cell (i, j, k) (0 <= index < dims; no check).
  double cell_distance(int i, int j, int k) const {
    return dist_[(static_cast<std::size_t>(k) * static_cast<std::size_t>(n_[1]) + static_cast<std::size_t>(j)) *
                     static_cast<std::size_t>(n_[0]) +
                 static_cast<std::size_t>(i)];
  }
  // Trilinear signed distance at p (clamped into the box of cell centres). 0 when empty().
  double distance(const Eigen::Vector3d& p) const;
  // Trilinear distance and its gradient (d distance / d p) at p.
  double distance_and_gradient(const Eigen::Vector3d& p, Eigen::Vector3d* gradient) const;

 private:
  void transform();

  EsdfOptions options_;
  double res_ = 0.0;
  int n_[3] = {0, 0, 0};
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  std::vector<std::uint8_t> obstacle_;
  std::vector<float> dist_;
  // Scratch for the transforms.
  std::vector<double> sq_pos_, sq_neg_, line_f_, line_d_, line_z_;
  std::vector<int> line_v_;
};

// Squared Euclidean distance transform of one sampled function (Felzenszwalb & Huttenlocher,
// "Distance Transforms of Sampled Functions", 2012): d[q] = min_p ((q - p)^2 + f[p]) over the n
// samples, with f[p] >= kInfinity meaning "no site". v, z are scratch of size >= n and n + 1.
// Exposed for its unit test.
HENAV_API void squared_distance_transform_1d(const double* f, int n, double* d, int* v, double* z);
inline constexpr double kEdtInfinity = 1e20;

}  // namespace henav::map
