#include "henav/map/local_map.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "henav/core/assert.hpp"
#include "henav/core/error.hpp"
#include "henav/core/floor_int.hpp"

namespace henav::map {

namespace {

// Per-frame raycast flags (LocalMap::frame_).
constexpr std::uint8_t kFrameHit = 0x1;
constexpr std::uint8_t kFrameTraversed = 0x2;  // a ray passed through (a miss unless kFrameHit)
constexpr std::uint8_t kFrameRayEnd = 0x4;     // some ray already ended here: skip duplicates

// Storage bricks: kBrick^3 cells, one 64-byte line of per-cell flags.
constexpr int kBrick = 4;
constexpr int kBrickCells = kBrick * kBrick * kBrick;

// Keeps clipped end points strictly inside the window so floor() lands on a window cell.
constexpr double kClipEps = 1e-6;
// Upper bound on the window size, so a typo in the options cannot allocate gigabytes.
constexpr double kMaxCells = 1 << 27;

float logit(double p) { return static_cast<float>(std::log(p / (1.0 - p))); }

int floor_mod(int a, int n) {
  const int m = a % n;
  return m < 0 ? m + n : m;
}

bool finite_pose(const Pose& pose) {
  return pose.rotation.allFinite() && pose.translation.allFinite();
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

bool open_unit(double p) { return p > 0.0 && p < 1.0; }

// floor() to int, saturating far outside any window (and NaN) instead of overflowing.
int to_cell(double x) { return floor_to_int(x); }

}  // namespace

// ---------------------------------------------------------------------------------------------
// Options

int LocalMapOptions::inflation_cells() const {
  if (!(resolution > 0.0) || !(inflation_radius >= 0.0)) return 0;
  return static_cast<int>(std::ceil(inflation_radius / resolution - 1e-9));
}

Status LocalMapOptions::validate() const {
  if (!(resolution > 0.0) || !std::isfinite(resolution))
    return Status::failure("LocalMapOptions.resolution: must be finite and > 0");
  if (!size.allFinite() || !(size.array() >= resolution).all())
    return Status::failure("LocalMapOptions.size: every extent must be finite and >= resolution");
  const double cells = std::ceil(size.x() / resolution - 1e-9) *
                       std::ceil(size.y() / resolution - 1e-9) *
                       std::ceil(size.z() / resolution - 1e-9);
  if (cells > kMaxCells)
    return Status::failure("LocalMapOptions.size: more than 2^27 cells; lower size or raise resolution");
  if (!std::isfinite(floor_height) || !std::isfinite(ceiling_height) ||
      !(floor_height < ceiling_height))
    return Status::failure("LocalMapOptions.floor_height/ceiling_height: must be finite, floor < ceiling");
  if (!open_unit(p_hit) || !(p_hit > 0.5))
    return Status::failure("LocalMapOptions.p_hit: must be in (0.5, 1)");
  if (!open_unit(p_miss) || !(p_miss < 0.5))
    return Status::failure("LocalMapOptions.p_miss: must be in (0, 0.5)");
  if (!open_unit(p_min) || !open_unit(p_max) || !(p_min < p_max))
    return Status::failure("LocalMapOptions.p_min/p_max: must be in (0, 1) with p_min < p_max");
  if (!(p_occ > p_min && p_occ <= p_max))
    return Status::failure("LocalMapOptions.p_occ: must be in (p_min, p_max]");
  if (!(min_ray_length >= 0.0) || !(max_ray_length > min_ray_length) || !std::isfinite(max_ray_length))
    return Status::failure("LocalMapOptions.max_ray_length: must be finite and > min_ray_length >= 0");
  if (!(depth_min >= 0.0) || !(depth_max > depth_min) || !std::isfinite(depth_max))
    return Status::failure("LocalMapOptions.depth_max: must be finite and > depth_min >= 0");
  if (pixel_skip < 1) return Status::failure("LocalMapOptions.pixel_skip: must be >= 1");
  if (depth_margin < 0) return Status::failure("LocalMapOptions.depth_margin: must be >= 0");
  if (!(floor_return_height >= 0.0) || !std::isfinite(floor_return_height))
    return Status::failure("LocalMapOptions.floor_return_height: must be finite and >= 0");
  if (!(inflation_radius >= 0.0) || !std::isfinite(inflation_radius))
    return Status::failure("LocalMapOptions.inflation_radius: must be finite and >= 0");
  if (inflation_cells() > 15)
    return Status::failure("LocalMapOptions.inflation_radius: more than 15 cells is not supported");
  if (!(prediction_max_age >= 0.0))
    return Status::failure("LocalMapOptions.prediction_max_age: must be >= 0");
  return Status::ok();
}

// ---------------------------------------------------------------------------------------------
// Construction and window

LocalMap::LocalMap(const LocalMapOptions& options, const Eigen::Vector3d& centre) : options_(options) {
  const Status st = options.validate();
  if (!st) throw Error(ErrorCode::InvalidArgument, st.message(), "LocalMap");
  if (!centre.allFinite()) throw Error(ErrorCode::InvalidInput, "centre is not finite", "LocalMap");
  res_ = options.resolution;
  inv_res_ = 1.0 / res_;
  for (int a = 0; a < 3; ++a) {
    const int cells = static_cast<int>(std::ceil(options.size[a] / res_ - 1e-9));
    n_[a] = (cells + kBrick - 1) / kBrick * kBrick;
  }
  infl_ = options.inflation_cells();
  l_hit_ = logit(options.p_hit);
  l_miss_ = logit(options.p_miss);
  l_min_ = logit(options.p_min);
  l_max_ = logit(options.p_max);
  l_occ_ = logit(options.p_occ);

  const std::size_t total = static_cast<std::size_t>(n_[0]) * n_[1] * n_[2];
  log_odds_.assign(total, 0.0f);
  cell_.assign(total, 0);
  inflate_.assign(total, 0);
  pred_stamp_.assign(total, 0.0);
  frame_.assign(total, 0);
  touched_.assign(total + 1, 0);  // every cell at most once per frame, plus a scratch slot

  int origin[3];
  for (int a = 0; a < 3; ++a) {
    const double c = (a == 2 && !options.follow_z)
                         ? 0.5 * (options.floor_height + options.ceiling_height)
                         : centre[a];
    origin[a] = to_cell(c * inv_res_) - n_[a] / 2;
  }
  set_origin(origin);
}

void LocalMap::set_origin(const int origin[3]) {
  for (int a = 0; a < 3; ++a) {
    origin_[a] = origin[a];
    ring_[a] = floor_mod(origin[a], n_[a]);
  }
  const int nb1 = n_[1] / kBrick, nb2 = n_[2] / kBrick;
  const std::uint32_t brick_stride[3] = {static_cast<std::uint32_t>(nb1 * nb2 * kBrickCells),
                                         static_cast<std::uint32_t>(nb2 * kBrickCells),
                                         static_cast<std::uint32_t>(kBrickCells)};
  const std::uint32_t inner_stride[3] = {kBrick * kBrick, kBrick, 1};
  for (int a = 0; a < 3; ++a) {
    axis_offset_[a].resize(static_cast<std::size_t>(n_[a]));
    for (int l = 0; l < n_[a]; ++l) {
      const auto sa = static_cast<std::uint32_t>((l + ring_[a]) % n_[a]);
      axis_offset_[a][static_cast<std::size_t>(l)] = (sa / kBrick) * brick_stride[a] + (sa % kBrick) * inner_stride[a];
    }
  }
}

void LocalMap::clear() {
  std::fill(cell_.begin(), cell_.end(), std::uint8_t{0});
  std::fill(inflate_.begin(), inflate_.end(), 0u);
  pred_list_.clear();
  predicted_cells_ = 0;
}

Aabb LocalMap::bounds() const {
  Aabb b;
  for (int a = 0; a < 3; ++a) {
    b.min[a] = origin_[a] * res_;
    b.max[a] = (origin_[a] + n_[a]) * res_;
  }
  return b;
}

void LocalMap::move_to(const Eigen::Vector3d& centre) {
  if (!centre.allFinite()) throw Error(ErrorCode::InvalidInput, "centre is not finite", "LocalMap::move_to");
  for (int a = 0; a < 3; ++a) {
    if (a == 2 && !options_.follow_z) continue;
    const int target = to_cell(centre[a] * inv_res_) - n_[a] / 2;
    const int d = target - origin_[a];
    if (d != 0) shift_axis(a, d);
  }
}

void LocalMap::reset_cell(std::ptrdiff_t idx) {
  const auto i = static_cast<std::size_t>(idx);
  if (cell_[i] & kPredictedBit) --predicted_cells_;
  cell_[i] = 0;
  inflate_[i] = 0;
}

// One-axis shift: cells that leave lose their kernel contributions to the cells that stay,
// and cells that enter (all Unknown) gain the contributions of the occupied cells that stay.
void LocalMap::shift_axis(int axis, int d) {
  const int o = origin_[axis];
  const int n = n_[axis];
  if (d >= n || -d >= n) {
    clear();
    int origin[3] = {origin_[0], origin_[1], origin_[2]};
    origin[axis] = o + d;
    set_origin(origin);
    return;
  }
  const int r = infl_;
  int leave_lo, leave_hi, keep_lo, keep_hi, enter_lo, enter_hi;
  if (d > 0) {
    leave_lo = o;
    leave_hi = o + d;
    keep_lo = o + d;
    keep_hi = o + n;
    enter_lo = o + n;
    enter_hi = o + n + d;
  } else {
    leave_lo = o + n + d;
    leave_hi = o + n;
    keep_lo = o;
    keep_hi = o + n + d;
    enter_lo = o + d;
    enter_hi = o;
  }

  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = origin_[a];
    hi[a] = origin_[a] + n_[a];
  }
  auto contribution = [&](std::size_t i) -> std::uint32_t {
    std::uint32_t delta = 0;
    if ((cell_[i] & kStateMask) == static_cast<std::uint8_t>(CellState::Occupied)) delta += kObsOne;
    if (cell_[i] & kPredictedBit) delta += kPredOne;
    return delta;
  };
  // Visits cells with the shift axis in [a_lo, a_hi) and the other axes over the window.
  auto for_slab = [&](int a_lo, int a_hi, auto&& f) {
    int blo[3] = {lo[0], lo[1], lo[2]}, bhi[3] = {hi[0], hi[1], hi[2]};
    blo[axis] = a_lo;
    bhi[axis] = a_hi;
    for (int gx = blo[0]; gx < bhi[0]; ++gx)
      for (int gy = blo[1]; gy < bhi[1]; ++gy)
        for (int gz = blo[2]; gz < bhi[2]; ++gz) {
          const auto idx = unchecked_index(gx - origin_[0], gy - origin_[1], gz - origin_[2]);
          f(gx, gy, gz, static_cast<std::size_t>(idx));
        }
  };

  // Cells of slab [src_lo, src_hi) within r of the adjacent slab [dst_lo, dst_hi) add (or, with
  // remove, take back) their inflation there. src lies below dst when d > 0, above when d < 0.
  auto exchange = [&](int src_lo, int src_hi, int dst_lo, int dst_hi, bool remove) {
    if (r <= 0) return;
    int clip_lo[3] = {lo[0], lo[1], lo[2]}, clip_hi[3] = {hi[0], hi[1], hi[2]};
    clip_lo[axis] = dst_lo;
    clip_hi[axis] = dst_hi;
    const int a_lo = d > 0 ? std::max(src_lo, src_hi - r) : src_lo;
    const int a_hi = d > 0 ? src_hi : std::min(src_hi, src_lo + r);
    for_slab(a_lo, a_hi, [&](int gx, int gy, int gz, std::size_t i) {
      const std::uint32_t delta = contribution(i);
      if (delta) bump_kernel(gx, gy, gz, remove ? 0u - delta : delta, clip_lo, clip_hi);
    });
  };
  // 1. Leaving cells within r of the kept part remove their contribution from it.
  exchange(leave_lo, leave_hi, keep_lo, keep_hi, true);
  // 2. Clear the leaving slab.
  for_slab(leave_lo, leave_hi, [&](int, int, int, std::size_t i) { reset_cell(static_cast<std::ptrdiff_t>(i)); });
  // 3. Move.
  int origin[3] = {origin_[0], origin_[1], origin_[2]};
  origin[axis] = o + d;
  set_origin(origin);
  for (int a = 0; a < 3; ++a) {
    lo[a] = origin_[a];
    hi[a] = origin_[a] + n_[a];
  }
  // 4. Kept cells within r of the entering slab add their contribution to it.
  exchange(keep_lo, keep_hi, enter_lo, enter_hi, false);
}

// ---------------------------------------------------------------------------------------------
// Cell bookkeeping

void LocalMap::bump_kernel(int gx, int gy, int gz, std::uint32_t delta, const int lo[3], const int hi[3]) {
  const int x0 = std::max(gx - infl_, lo[0]), x1 = std::min(gx + infl_ + 1, hi[0]);
  const int y0 = std::max(gy - infl_, lo[1]), y1 = std::min(gy + infl_ + 1, hi[1]);
  const int z0 = std::max(gz - infl_, lo[2]), z1 = std::min(gz + infl_ + 1, hi[2]);
  for (int x = x0; x < x1; ++x)
    for (int y = y0; y < y1; ++y)
      for (int z = z0; z < z1; ++z) {
        const auto i = static_cast<std::size_t>(unchecked_index(x - origin_[0], y - origin_[1], z - origin_[2]));
        inflate_[i] += delta;
      }
}

void LocalMap::bump_kernel(int gx, int gy, int gz, std::uint32_t delta) {
  const int lo[3] = {origin_[0], origin_[1], origin_[2]};
  const int hi[3] = {origin_[0] + n_[0], origin_[1] + n_[1], origin_[2] + n_[2]};
  bump_kernel(gx, gy, gz, delta, lo, hi);
}

void LocalMap::set_occupied_flag(int gx, int gy, int gz, std::ptrdiff_t idx, bool occupied) {
  const auto i = static_cast<std::size_t>(idx);
  const bool was = (cell_[i] & kStateMask) == static_cast<std::uint8_t>(CellState::Occupied);
  if (was == occupied) return;
  bump_kernel(gx, gy, gz, occupied ? kObsOne : 0u - kObsOne);
}

void LocalMap::drop_prediction(int gx, int gy, int gz, std::ptrdiff_t idx) {
  const auto i = static_cast<std::size_t>(idx);
  if (!(cell_[i] & kPredictedBit)) return;
  cell_[i] = static_cast<std::uint8_t>(cell_[i] & ~kPredictedBit);
  --predicted_cells_;
  bump_kernel(gx, gy, gz, 0u - kPredOne);
}

Eigen::Vector3i LocalMap::global_of_storage(std::ptrdiff_t idx) const {
  const int nb1 = n_[1] / kBrick, nb2 = n_[2] / kBrick;
  const int brick = static_cast<int>(idx / kBrickCells), inner = static_cast<int>(idx % kBrickCells);
  const int s[3] = {brick / (nb1 * nb2) * kBrick + inner / (kBrick * kBrick),
                    brick / nb2 % nb1 * kBrick + inner / kBrick % kBrick,
                    brick % nb2 * kBrick + inner % kBrick};
  Eigen::Vector3i g;
  for (int a = 0; a < 3; ++a) g[a] = origin_[a] + floor_mod(s[a] - ring_[a], n_[a]);
  return g;
}

bool LocalMap::set_cell(const Eigen::Vector3d& p, CellState state) {
  const std::ptrdiff_t idx = point_index(p);
  if (idx < 0) return false;
  const Eigen::Vector3i g = cell_index(p);
  const auto i = static_cast<std::size_t>(idx);
  if (state != CellState::Unknown) drop_prediction(g.x(), g.y(), g.z(), idx);
  set_occupied_flag(g.x(), g.y(), g.z(), idx, state == CellState::Occupied);
  log_odds_[i] = state == CellState::Occupied ? l_max_ : l_min_;
  cell_[i] = static_cast<std::uint8_t>((cell_[i] & ~kStateMask) | static_cast<std::uint8_t>(state));
  return true;
}

std::optional<float> LocalMap::log_odds(const Eigen::Vector3d& p) const {
  const std::ptrdiff_t idx = point_index(p);
  if (idx < 0) return std::nullopt;
  const auto i = static_cast<std::size_t>(idx);
  if ((cell_[i] & kStateMask) == static_cast<std::uint8_t>(CellState::Unknown)) return std::nullopt;
  return log_odds_[i];
}

// ---------------------------------------------------------------------------------------------
// Queries

Eigen::Vector3i LocalMap::cell_index(const Eigen::Vector3d& p) const {
  return {to_cell(p.x() * inv_res_), to_cell(p.y() * inv_res_), to_cell(p.z() * inv_res_)};
}

Eigen::Vector3d LocalMap::cell_centre(const Eigen::Vector3i& index) const {
  return (index.cast<double>().array() + 0.5).matrix() * res_;
}

bool LocalMap::in_window(const Eigen::Vector3i& index) const {
  return storage_index(index.x(), index.y(), index.z()) >= 0;
}

CellState LocalMap::cell_state(const Eigen::Vector3i& index, Predictions predictions) const {
  const std::ptrdiff_t idx = storage_index(index.x(), index.y(), index.z());
  if (idx < 0) return CellState::Unknown;
  const std::uint8_t c = cell_[static_cast<std::size_t>(idx)];
  const auto s = static_cast<CellState>(c & kStateMask);
  if (s == CellState::Unknown && predictions == Predictions::Include && (c & kPredictedBit))
    return CellState::Occupied;
  return s;
}

std::ptrdiff_t LocalMap::point_index(const Eigen::Vector3d& p) const {
  // floor_to_int saturates NaN and huge values far outside any window.
  return storage_index(floor_to_int(p.x() * inv_res_), floor_to_int(p.y() * inv_res_),
                       floor_to_int(p.z() * inv_res_));
}

CellState LocalMap::state(const Eigen::Vector3d& p, Predictions predictions) const {
  if (p.z() < options_.floor_height || p.z() > options_.ceiling_height) return CellState::Occupied;
  const std::ptrdiff_t idx = point_index(p);
  if (idx < 0) return CellState::Unknown;
  const std::uint8_t c = cell_[static_cast<std::size_t>(idx)];
  const auto s = static_cast<CellState>(c & kStateMask);
  if (s == CellState::Unknown && predictions == Predictions::Include && (c & kPredictedBit))
    return CellState::Occupied;
  return s;
}

bool LocalMap::is_occupied_inflated(const Eigen::Vector3d& p, Predictions predictions) const {
  if (p.z() < options_.floor_height || p.z() > options_.ceiling_height) return true;
  const std::ptrdiff_t idx = point_index(p);
  if (idx < 0) return false;
  const std::uint32_t v = inflate_[static_cast<std::size_t>(idx)];
  return predictions == Predictions::Include ? v != 0 : (v & 0xFFFFu) != 0;
}

bool LocalMap::cell_blocked(int gx, int gy, int gz, bool inflated, Predictions predictions) const {
  const double zc = (gz + 0.5) * res_;
  if (zc < options_.floor_height || zc > options_.ceiling_height) return true;
  const std::ptrdiff_t idx = storage_index(gx, gy, gz);
  if (idx < 0) return false;
  const auto i = static_cast<std::size_t>(idx);
  if (inflated) {
    const std::uint32_t v = inflate_[i];
    return predictions == Predictions::Include ? v != 0 : (v & 0xFFFFu) != 0;
  }
  const std::uint8_t c = cell_[i];
  if ((c & kStateMask) == static_cast<std::uint8_t>(CellState::Occupied)) return true;
  return predictions == Predictions::Include && (c & kPredictedBit);
}

namespace {

// Amanatides-Woo set-up in cell units: from cell `c` (containing a) towards cell `e`
// (containing b). Only axes with cells left to cross may step, so the walk always ends exactly
// in `e` whatever the rounding.
struct Dda {
  int step[3];
  int rem[3];
  double t_max[3];
  double t_delta[3];

  Dda(const double a[3], const double b[3], const int c[3], const int e[3]) {
    for (int k = 0; k < 3; ++k) {
      const double dir = b[k] - a[k];
      step[k] = e[k] >= c[k] ? 1 : -1;
      rem[k] = std::abs(e[k] - c[k]);
      if (rem[k] == 0) {
        t_max[k] = std::numeric_limits<double>::infinity();
        t_delta[k] = 0.0;
      } else if (dir == 0.0) {
        t_max[k] = 1e300;  // only reachable through rounding: step it last
        t_delta[k] = 0.0;
      } else {
        const double boundary = step[k] > 0 ? c[k] + 1.0 : static_cast<double>(c[k]);
        t_max[k] = (boundary - a[k]) / dir;
        t_delta[k] = 1.0 / std::abs(dir);
      }
    }
  }
  int total() const { return rem[0] + rem[1] + rem[2]; }
  // Axis of the next step; updates the state.
  int next() {
    int k = t_max[1] < t_max[0] ? 1 : 0;  // branch-free selects: the axis order is unpredictable
    k = t_max[2] < t_max[k] ? 2 : k;
    if (--rem[k] == 0)
      t_max[k] = std::numeric_limits<double>::infinity();
    else
      t_max[k] += t_delta[k];
    return k;
  }
};

}  // namespace

bool LocalMap::ray_blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool inflated,
                           Predictions predictions, Eigen::Vector3d* hit) const {
  if (!from.allFinite() || !to.allFinite())
    throw Error(ErrorCode::InvalidInput, "segment end point is not finite", "LocalMap::ray_blocked");
  if ((from - to).cwiseAbs().maxCoeff() * inv_res_ > 1e7)
    throw Error(ErrorCode::InvalidArgument, "segment longer than 1e7 cells", "LocalMap::ray_blocked");
  const double a[3] = {from.x() * inv_res_, from.y() * inv_res_, from.z() * inv_res_};
  const double b[3] = {to.x() * inv_res_, to.y() * inv_res_, to.z() * inv_res_};
  int c[3], e[3];
  for (int k = 0; k < 3; ++k) {
    c[k] = to_cell(a[k]);
    e[k] = to_cell(b[k]);
  }
  Dda dda(a, b, c, e);
  const int total = dda.total();
  for (int i = 0;; ++i) {
    if (cell_blocked(c[0], c[1], c[2], inflated, predictions)) {
      if (hit) *hit = cell_centre(Eigen::Vector3i(c[0], c[1], c[2]));
      return true;
    }
    if (i == total) return false;
    const int k = dda.next();
    c[k] += dda.step[k];
  }
}

// ---------------------------------------------------------------------------------------------
// Fusion

FusionStats LocalMap::insert_depth_image(const DepthImage& depth, const CameraIntrinsics& intrinsics,
                                         const Pose& camera_to_world) {
  if (!finite_pose(camera_to_world))
    throw Error(ErrorCode::InvalidInput, "camera pose is not finite", "LocalMap::insert_depth_image");
  const Status st = intrinsics.validate();
  if (!st) throw Error(ErrorCode::InvalidArgument, st.message(), "LocalMap::insert_depth_image");
  if (depth.width != intrinsics.width || depth.height != intrinsics.height ||
      depth.depth.size() != static_cast<std::size_t>(depth.width) * static_cast<std::size_t>(depth.height))
    throw Error(ErrorCode::InvalidArgument,
                "depth image is " + std::to_string(depth.width) + "x" + std::to_string(depth.height) +
                    " with " + std::to_string(depth.depth.size()) + " values, intrinsics say " +
                    std::to_string(intrinsics.width) + "x" + std::to_string(intrinsics.height),
                "LocalMap::insert_depth_image");

  FusionStats stats;
  using Clock = std::chrono::steady_clock;
  Clock::duration projection{}, raycasting{};
  const Eigen::Matrix3d& rot = camera_to_world.rotation;
  const Eigen::Vector3d& trans = camera_to_world.translation;
  const double inv_fx = 1.0 / intrinsics.fx, inv_fy = 1.0 / intrinsics.fy;
  const float dmin = static_cast<float>(options_.depth_min);
  const float dmax = static_cast<float>(options_.depth_max);
  const double far = options_.max_ray_length + 0.1;
  const int m = options_.depth_margin, skip = options_.pixel_skip;
  // Row by row, so the projected points stay in L1 between the two phases.
  for (int v = m; v < depth.height - m; v += skip) {
    const auto t0 = Clock::now();
    points_.clear();
    // World ray through (u, v) = R (xf, yf, 1): the row part is shared by the whole row.
    const Eigen::Vector3d row_dir = rot.col(1) * ((v - intrinsics.cy) * inv_fy) + rot.col(2);
    const float* row = depth.depth.data() + static_cast<std::size_t>(v) * static_cast<std::size_t>(depth.width);
    for (int u = m; u < depth.width - m; u += skip) {
      const float dv = row[u];
      double d;
      if (!std::isfinite(dv) || dv < 0.0f) {
        ++stats.invalid_depths;
        continue;
      }
      if (dv == 0.0f) {
        if (!options_.clear_on_no_return) {
          ++stats.points_skipped;
          continue;
        }
        d = far;
      } else if (dv < dmin) {
        ++stats.points_skipped;
        continue;
      } else if (dv > dmax) {
        d = far;
      } else {
        d = dv;
      }
      points_.push_back(trans + d * (row_dir + rot.col(0) * ((u - intrinsics.cx) * inv_fx)));
    }
    const auto t1 = Clock::now();
    for (const Eigen::Vector3d& p : points_) raycast(trans, p, stats);
    raycasting += Clock::now() - t1;
    projection += t1 - t0;
  }
  const auto t2 = Clock::now();
  apply_frame(stats);
  raycasting += Clock::now() - t2;
  stats.projection_ms = std::chrono::duration<double, std::milli>(projection).count();
  stats.raycast_ms = std::chrono::duration<double, std::milli>(raycasting).count();
  return stats;
}

FusionStats LocalMap::insert_point_cloud(const std::vector<Eigen::Vector3d>& world_points,
                                         const Eigen::Vector3d& sensor_origin) {
  if (!sensor_origin.allFinite())
    throw Error(ErrorCode::InvalidInput, "sensor origin is not finite", "LocalMap::insert_point_cloud");
  for (std::size_t i = 0; i < world_points.size(); ++i)
    if (!world_points[i].allFinite())
      throw Error(ErrorCode::InvalidInput, "point " + std::to_string(i) + " is not finite",
                  "LocalMap::insert_point_cloud");
  FusionStats stats;
  const auto t1 = std::chrono::steady_clock::now();
  for (const Eigen::Vector3d& p : world_points) raycast(sensor_origin, p, stats);
  apply_frame(stats);
  stats.raycast_ms = ms_since(t1);
  return stats;
}

// Walks from the end point back to the sensor. Rays that end in a cell where another ray of
// this frame ended are skipped (OctoMap's discretised insert); a ray that survives is walked in
// full. EGO instead stops every ray at the first cell an earlier ray cleared, which is faster
// but leaves Unknown holes in seen free space (rays that meet do not share the rest of the way).
void LocalMap::raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& point, FusionStats& stats) {
  const Eigen::Vector3d v = point - origin;
  const double len2 = v.squaredNorm();
  if (len2 < options_.min_ray_length * options_.min_ray_length) {
    ++stats.points_skipped;
    return;
  }
  bool hit = true;
  double scale = inv_res_;
  if (len2 > options_.max_ray_length * options_.max_ray_length) {
    scale *= options_.max_ray_length / std::sqrt(len2);
    hit = false;
    ++stats.points_truncated;
  } else if (point.z() < options_.floor_height + options_.floor_return_height) {
    hit = false;
    ++stats.points_floor;
  }
  // Window-local cell units: the window is [0, n) on each axis. a = ray end, b = sensor.
  double a[3], b[3];
  bool inside = true;
  for (int k = 0; k < 3; ++k) {
    b[k] = origin[k] * inv_res_ - origin_[k];
    a[k] = b[k] + v[k] * scale;
    inside &= (a[k] >= 0.0) & (a[k] < n_[k]) & (b[k] >= 0.0) & (b[k] < n_[k]);
  }
  if (!inside) {
    // Liang-Barsky clip of b + t (a - b), t in [0, 1], against the window.
    double t0 = 0.0, t1 = 1.0;
    for (int k = 0; k < 3; ++k) {
      const double dir = a[k] - b[k];
      const double lo = kClipEps, hi = n_[k] - kClipEps;
      if (dir == 0.0) {
        if (b[k] < lo || b[k] > hi) {
          ++stats.points_skipped;
          return;
        }
        continue;
      }
      double ta = (lo - b[k]) / dir, tb = (hi - b[k]) / dir;
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    if (t0 > t1) {
      ++stats.points_skipped;
      return;
    }
    if (t1 < 1.0) {
      if (hit) ++stats.points_clipped;
      hit = false;
    }
    for (int k = 0; k < 3; ++k) {
      const double dir = a[k] - b[k];
      a[k] = b[k] + dir * t1;
      b[k] = b[k] + dir * t0;
    }
  }
  ++stats.points_used;

  int c[3];
  for (int k = 0; k < 3; ++k) c[k] = std::clamp(static_cast<int>(a[k]), 0, n_[k] - 1);  // a >= 0: trunc = floor

  const std::uint32_t* off0 = axis_offset_[0].data();
  const std::uint32_t* off1 = axis_offset_[1].data();
  const std::uint32_t* off2 = axis_offset_[2].data();
  std::uint32_t idx = off0[c[0]] + off1[c[1]] + off2[c[2]];
  std::uint8_t* frame = frame_.data();
  std::uint32_t* touched = touched_.data();
  std::size_t count = touched_count_;
  {
    const std::uint8_t f = frame[idx];
    if (f & kFrameRayEnd) return;  // another ray ended in this cell already
    touched[count] = idx;
    count += f == 0;
    frame[idx] = static_cast<std::uint8_t>(f | kFrameRayEnd | (hit ? kFrameHit : kFrameTraversed));
  }
  int e[3];
  for (int k = 0; k < 3; ++k) e[k] = std::clamp(static_cast<int>(b[k]), 0, n_[k] - 1);
  Dda dda(a, b, c, e);
  const int total = dda.total();
  // Amanatides-Woo with the state in registers and branch-free axis selection: the axis
  // sequence of a ray is unpredictable, so branches would mispredict on most steps.
  double t0 = dda.t_max[0], t1 = dda.t_max[1], t2 = dda.t_max[2];
  const double d0 = dda.t_delta[0], d1 = dda.t_delta[1], d2 = dda.t_delta[2];
  int r0 = dda.rem[0], r1 = dda.rem[1], r2 = dda.rem[2];
  const int s0 = dda.step[0], s1 = dda.step[1], s2 = dda.step[2];
  int l0 = c[0], l1 = c[1], l2 = c[2];
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const bool stop_at_cleared = options_.stop_at_cleared;
  for (int i = 0; i < total; ++i) {
    const bool x = t0 <= t1 && t0 <= t2;
    const bool y = !x && t1 <= t2;
    const bool z = !x && !y;
    l0 += x ? s0 : 0;
    l1 += y ? s1 : 0;
    l2 += z ? s2 : 0;
    r0 -= x;
    r1 -= y;
    r2 -= z;
    t0 = r0 == 0 ? kInf : (x ? t0 + d0 : t0);
    t1 = r1 == 0 ? kInf : (y ? t1 + d1 : t1);
    t2 = r2 == 0 ? kInf : (z ? t2 + d2 : t2);
    idx = off0[l0] + off1[l1] + off2[l2];
    const std::uint8_t f = frame[idx];
    if (stop_at_cleared && (f & kFrameTraversed)) break;
    touched[count] = idx;
    count += f == 0;
    frame[idx] = static_cast<std::uint8_t>(f | kFrameTraversed);
  }
  touched_count_ = count;
}

void LocalMap::apply_frame(FusionStats& stats) {
  const auto occupied = static_cast<std::uint8_t>(CellState::Occupied);
  for (std::size_t t = 0; t < touched_count_; ++t) {
    const std::uint32_t idx = touched_[t];
    const std::size_t i = idx;
    const std::uint8_t f = frame_[i];
    frame_[i] = 0;
    const std::uint8_t c = cell_[i];
    const std::uint8_t old_state = c & kStateMask;
    const float prior = old_state == static_cast<std::uint8_t>(CellState::Unknown) ? 0.0f : log_odds_[i];
    const float l = std::clamp(prior + ((f & kFrameHit) ? l_hit_ : l_miss_), l_min_, l_max_);
    log_odds_[i] = l;
    const std::uint8_t new_state =
        l >= l_occ_ ? occupied : static_cast<std::uint8_t>(CellState::Free);
    ++stats.cells_updated;
    if (new_state != old_state || (c & kPredictedBit)) {
      const Eigen::Vector3i g = global_of_storage(idx);
      drop_prediction(g.x(), g.y(), g.z(), idx);
      if ((new_state == occupied) != (old_state == occupied))
        bump_kernel(g.x(), g.y(), g.z(), new_state == occupied ? kObsOne : 0u - kObsOne);
      cell_[i] = static_cast<std::uint8_t>((cell_[i] & ~kStateMask) | new_state);
    }
  }
  touched_count_ = 0;
}

// ---------------------------------------------------------------------------------------------
// Prediction layer

PredictionStats LocalMap::insert_predictions(const std::vector<Eigen::Vector3d>& world_points, double stamp) {
  if (!std::isfinite(stamp))
    throw Error(ErrorCode::InvalidInput, "stamp is not finite", "LocalMap::insert_predictions");
  for (std::size_t i = 0; i < world_points.size(); ++i)
    if (!world_points[i].allFinite())
      throw Error(ErrorCode::InvalidInput, "point " + std::to_string(i) + " is not finite",
                  "LocalMap::insert_predictions");
  PredictionStats stats;
  for (const Eigen::Vector3d& p : world_points) {
    const std::ptrdiff_t idx = point_index(p);
    if (idx < 0) {
      ++stats.skipped_outside;
      continue;
    }
    const auto i = static_cast<std::size_t>(idx);
    const std::uint8_t c = cell_[i];
    if ((c & kStateMask) != static_cast<std::uint8_t>(CellState::Unknown)) {
      ++stats.ignored_observed;
      continue;
    }
    const Eigen::Vector3i g = cell_index(p);
    if (c & kPredictedBit) {
      ++stats.refreshed;
      if (pred_stamp_[i] == stamp) continue;
    } else {
      ++stats.inserted;
      cell_[i] = static_cast<std::uint8_t>(c | kPredictedBit);
      ++predicted_cells_;
      bump_kernel(g.x(), g.y(), g.z(), kPredOne);
    }
    pred_stamp_[i] = stamp;
    pred_list_.push_back({g.x(), g.y(), g.z(), stamp});
  }
  if (pred_list_.size() > 2 * predicted_cells_ + 4096) compact_predictions();
  return stats;
}

void LocalMap::compact_predictions() {
  std::size_t out = 0;
  for (const PredEntry& e : pred_list_) {
    const std::ptrdiff_t idx = storage_index(e.gx, e.gy, e.gz);
    if (idx < 0) continue;
    const auto i = static_cast<std::size_t>(idx);
    if (!(cell_[i] & kPredictedBit) || pred_stamp_[i] != e.stamp) continue;
    pred_list_[out++] = e;
  }
  pred_list_.resize(out);
}

std::size_t LocalMap::expire_predictions(double now) {
  if (!std::isfinite(now)) throw Error(ErrorCode::InvalidInput, "time is not finite", "LocalMap::expire_predictions");
  std::size_t expired = 0, out = 0;
  for (const PredEntry& e : pred_list_) {
    const std::ptrdiff_t idx = storage_index(e.gx, e.gy, e.gz);
    if (idx < 0) continue;
    const auto i = static_cast<std::size_t>(idx);
    if (!(cell_[i] & kPredictedBit) || pred_stamp_[i] != e.stamp) continue;  // stale entry
    if (now - e.stamp > options_.prediction_max_age) {
      drop_prediction(e.gx, e.gy, e.gz, idx);
      ++expired;
      continue;
    }
    pred_list_[out++] = e;
  }
  pred_list_.resize(out);
  return expired;
}

}  // namespace henav::map
