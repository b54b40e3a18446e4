#pragma once
// LocalMap: the robot-local 3D occupancy grid (log-odds raycasting, sliding window, inflation,
// prediction layer). Implements OccupancyQuery for the planner.
//
// Storage is dense and sized once in the constructor. Hot paths (insert_depth_image,
// insert_point_cloud, every query, move_to) allocate nothing per call after warm-up: the
// projection buffer and the per-frame touched-cell list grow to their largest size in the
// first frames and are reused. insert_predictions may grow the prediction list. Const queries
// may run concurrently with each other, never with an update.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "henav/core/camera.hpp"
#include "henav/core/status.hpp"
#include "henav/core/types.hpp"
#include "henav/export.hpp"
#include "henav/map/occupancy_query.hpp"

namespace henav::map {

// Defaults are HE-Nav's launch values (planner-spec.md §2.0) unless a comment says otherwise.
struct HENAV_API LocalMapOptions {
  double resolution = 0.1;  // m, HE-Nav / EGO
  // Window extent in metres (rounded up to whole bricks of 4 cells). 12.8 x 12.8 m centred on the robot
  // covers the original's 5.5 m local update range and 4.5 m rays with a 0.9 m margin; 3.2 m
  // in z covers the floor..ceiling band (0..2.5 m) with 0.35 m either side. 128 x 128 x 32 cells.
  Eigen::Vector3d size = Eigen::Vector3d(12.8, 12.8, 3.2);
  // When false (default, for an AGR under a fixed ceiling) move_to() ignores the centre's z
  // and keeps the window centred on (floor + ceiling) / 2.
  bool follow_z = false;
  double floor_height = 0.0;    // below is Occupied (HE-Nav's implicit floor at the map origin)
  double ceiling_height = 2.5;  // above is Occupied (HE-Nav virtual ceiling)

  double p_hit = 0.65;
  double p_miss = 0.35;
  double p_min = 0.12;  // clamp
  double p_max = 0.90;  // clamp
  double p_occ = 0.80;  // occupied at or above

  double min_ray_length = 0.1;  // m; shorter rays are skipped
  double max_ray_length = 4.5;  // m; longer rays are truncated and only clear
  double depth_min = 0.2;       // m; closer depths are skipped
  double depth_max = 5.0;       // m; farther depths clear free space up to max_ray_length
  int pixel_skip = 2;           // use every pixel_skip-th pixel in u and v
  int depth_margin = 1;         // px ignored at the image border (EGO depth_filter_margin)
  // A zero depth (no return) clears a full-length ray, as EGO does; false skips the pixel.
  bool clear_on_no_return = true;
  // EGO's shortcut: stop each ray at the first cell an earlier ray of the same frame cleared.
  // Faster, but rays that meet do not share the rest of the way, so seen free space keeps
  // Unknown holes. Off by default: the planner and the metrics distinguish Unknown from Free.
  bool stop_at_cleared = false;
  // Returns this close above the floor are the floor itself (the original simulator had no
  // floor points; a real camera sees it): they clear the ray but mark no obstacle, since the
  // floor is already blocked below floor_height. Obstacles lower than this are not mapped.
  double floor_return_height = 0.05;  // m

  // Cube (Chebyshev) inflation, as EGO: ceil(radius / resolution) cells each way, so the
  // effective radius is rounded UP to whole cells (0.08 -> 1 cell = 0.1 m, 0.11 -> 2 cells).
  // Default 0.1 m = HE-Nav's effective inflation (0.08 configured, 1 cell).
  double inflation_radius = 0.1;
  // Predictions older than this are dropped by expire_predictions(). Not in the original
  // (it re-marks every message); 1 s = 20 map updates at the original 20 Hz, about two
  // network runs.
  double prediction_max_age = 1.0;  // s

  Status validate() const;
  int inflation_cells() const;
};

struct FusionStats {
  std::size_t points_used = 0;       // rays cast
  std::size_t points_truncated = 0;  // longer than max_ray_length or no return: clear only
  std::size_t points_clipped = 0;    // end point outside the window: clipped, clear only
  std::size_t points_skipped = 0;    // too close, beyond depth filter, or ray outside window
  std::size_t points_floor = 0;      // returns within floor_return_height of the floor: clear only
  std::size_t invalid_depths = 0;    // NaN, inf or negative depths
  std::size_t cells_updated = 0;     // distinct cells whose log-odds changed this frame
  double projection_ms = 0.0;
  double raycast_ms = 0.0;  // includes applying the per-cell updates
  double total_ms() const { return projection_ms + raycast_ms; }
};

struct PredictionStats {
  std::size_t inserted = 0;          // newly predicted cells
  std::size_t refreshed = 0;         // already predicted: stamp updated
  std::size_t ignored_observed = 0;  // cell already observed (free or occupied)
  std::size_t skipped_outside = 0;   // outside the window
};

class HENAV_API LocalMap final : public OccupancyQuery {
 public:
  // Throws henav::Error(InvalidArgument) when options.validate() fails. The window starts
  // centred on `centre` (z per follow_z).
  explicit LocalMap(const LocalMapOptions& options = {},
                    const Eigen::Vector3d& centre = Eigen::Vector3d::Zero());

  const LocalMapOptions& options() const { return options_; }
  Eigen::Vector3i dims() const { return {n_[0], n_[1], n_[2]}; }
  std::size_t cell_count() const { return log_odds_.size(); }

  // Recentres the window by whole cells. Cells that leave become Unknown; cells that stay keep
  // their values. O(cells in the shifted slabs), no copy of the grid.
  void move_to(const Eigen::Vector3d& centre);
  // Every cell Unknown, predictions dropped; the window stays where it is.
  void clear();

  // Throws Error(InvalidInput) for a non-finite pose, Error(InvalidArgument) when the image
  // does not match the intrinsics.
  FusionStats insert_depth_image(const DepthImage& depth, const CameraIntrinsics& intrinsics,
                                 const Pose& camera_to_world);
  // Throws Error(InvalidInput) for a non-finite point or origin (nothing is changed then).
  FusionStats insert_point_cloud(const std::vector<Eigen::Vector3d>& world_points,
                                 const Eigen::Vector3d& sensor_origin);

  // Predicted-occupied voxels. Throws Error(InvalidInput) for a non-finite point or stamp.
  PredictionStats insert_predictions(const std::vector<Eigen::Vector3d>& world_points, double stamp);
  // Drops predictions with now - stamp > prediction_max_age; returns how many.
  std::size_t expire_predictions(double now);
  std::size_t prediction_count() const { return predicted_cells_; }

  // Sets one cell's observed state directly (log-odds to the clamp bound, or Unknown); drops a
  // prediction there. Returns false when p is outside the window. For loaders and tests.
  bool set_cell(const Eigen::Vector3d& p, CellState state);
  // Log-odds of the cell containing p; empty when Unknown or outside the window.
  std::optional<float> log_odds(const Eigen::Vector3d& p) const;

  // Global cell index (cell i covers [i * res, (i + 1) * res) on each axis) and its centre.
  Eigen::Vector3i cell_index(const Eigen::Vector3d& p) const;
  Eigen::Vector3d cell_centre(const Eigen::Vector3i& index) const;
  bool in_window(const Eigen::Vector3i& index) const;
  // Observed state of a cell in the window, ignoring floor/ceiling (Unknown outside).
  CellState cell_state(const Eigen::Vector3i& index, Predictions predictions) const;

  // Calls f(index, state) for every in-window cell whose state is not Unknown (predicted cells
  // count as Occupied when predictions is Include). Floor/ceiling are not visited.
  template <class F>
  void for_each_known_cell(Predictions predictions, F&& f) const;

  // OccupancyQuery
  double resolution() const override { return res_; }
  Aabb bounds() const override;
  CellState state(const Eigen::Vector3d& p,
                  Predictions predictions = Predictions::Include) const override;
  bool is_occupied_inflated(const Eigen::Vector3d& p,
                            Predictions predictions = Predictions::Include) const override;
  bool ray_blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool inflated,
                   Predictions predictions = Predictions::Include,
                   Eigen::Vector3d* hit = nullptr) const override;

 private:
  // cell_ bits: low two bits the observed CellState, kPredictedBit a live prediction.
  static constexpr std::uint8_t kStateMask = 0x3;
  static constexpr std::uint8_t kPredictedBit = 0x4;
  // inflate_: low 16 bits count observed occupied cells in the kernel, high 16 predicted.
  static constexpr std::uint32_t kObsOne = 1u;
  static constexpr std::uint32_t kPredOne = 1u << 16;

  struct PredEntry {
    int gx, gy, gz;
    double stamp;
  };

  // Storage index of a global cell index, or -1 outside the window.
  std::ptrdiff_t storage_index(int gx, int gy, int gz) const {
    const int l0 = gx - origin_[0], l1 = gy - origin_[1], l2 = gz - origin_[2];
    if (static_cast<unsigned>(l0) >= static_cast<unsigned>(n_[0]) ||
        static_cast<unsigned>(l1) >= static_cast<unsigned>(n_[1]) ||
        static_cast<unsigned>(l2) >= static_cast<unsigned>(n_[2]))
      return -1;
    return unchecked_index(l0, l1, l2);
  }
  // From window-local coordinates (0 <= l < n). Storage is ring-wrapped per axis and laid out
  // in 4x4x4 bricks (one cache line of flags), so rays and neighbourhoods in any direction
  // stay local in memory; the per-axis offset tables make the index a sum of three lookups.
  std::ptrdiff_t unchecked_index(int l0, int l1, int l2) const {
    return static_cast<std::ptrdiff_t>(axis_offset_[0][static_cast<std::size_t>(l0)]) +
           axis_offset_[1][static_cast<std::size_t>(l1)] + axis_offset_[2][static_cast<std::size_t>(l2)];
  }
  // Storage index of the cell containing p, or -1 outside (NaN-safe).
  std::ptrdiff_t point_index(const Eigen::Vector3d& p) const;

  void reset_cell(std::ptrdiff_t idx);
  void bump_kernel(int gx, int gy, int gz, std::uint32_t delta, const int lo[3], const int hi[3]);
  void bump_kernel(int gx, int gy, int gz, std::uint32_t delta);
  void set_occupied_flag(int gx, int gy, int gz, std::ptrdiff_t idx, bool occupied);
  void drop_prediction(int gx, int gy, int gz, std::ptrdiff_t idx);
  void shift_axis(int axis, int d);
  void set_origin(const int origin[3]);
  Eigen::Vector3i global_of_storage(std::ptrdiff_t idx) const;
  bool cell_blocked(int gx, int gy, int gz, bool inflated, Predictions predictions) const;

  void raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& point, FusionStats& stats);
  void apply_frame(FusionStats& stats);
  void compact_predictions();

  LocalMapOptions options_;
  double res_ = 0.1;
  double inv_res_ = 10.0;
  int n_[3] = {0, 0, 0};
  int origin_[3] = {0, 0, 0};  // global index of the window's min corner cell
  int ring_[3] = {0, 0, 0};    // storage offset: storage = (local + ring) mod n
  int infl_ = 1;
  float l_hit_ = 0, l_miss_ = 0, l_min_ = 0, l_max_ = 0, l_occ_ = 0;

  std::vector<float> log_odds_;          // valid only where the observed state is not Unknown
  std::vector<std::uint8_t> cell_;       // state bits
  std::vector<std::uint32_t> inflate_;   // kernel counters
  std::vector<double> pred_stamp_;       // valid where kPredictedBit
  std::vector<std::uint8_t> frame_;      // per-frame raycast flags, zero between frames
  std::vector<std::uint32_t> touched_;   // cells with nonzero frame_ this frame (one slot per cell)
  std::size_t touched_count_ = 0;
  std::vector<std::uint32_t> axis_offset_[3];  // storage offset of each window-local coordinate
  std::vector<Eigen::Vector3d> points_;  // projection buffer
  std::vector<PredEntry> pred_list_;     // for expiry; may hold stale entries
  std::size_t predicted_cells_ = 0;
};

template <class F>
void LocalMap::for_each_known_cell(Predictions predictions, F&& f) const {
  for (int i = 0; i < n_[0]; ++i)
    for (int j = 0; j < n_[1]; ++j)
      for (int k = 0; k < n_[2]; ++k) {
        const std::uint8_t c = cell_[static_cast<std::size_t>(unchecked_index(i, j, k))];
        CellState s = static_cast<CellState>(c & kStateMask);
        if (s == CellState::Unknown && predictions == Predictions::Include && (c & kPredictedBit))
          s = CellState::Occupied;
        if (s != CellState::Unknown)
          f(Eigen::Vector3i(origin_[0] + i, origin_[1] + j, origin_[2] + k), s);
      }
}

}  // namespace henav::map
