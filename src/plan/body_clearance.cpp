// Exact, cached body-fits-here test shared by the front end and the back end (see
// include/henav/plan/detail/body_clearance.hpp).
#include "henav/plan/detail/body_clearance.hpp"

#include <algorithm>
#include <cmath>

#include "henav/core/floor_int.hpp"

namespace henav::plan::detail {
namespace {

constexpr double kCellBias = 1e-6;  // keeps exact cell boundaries (z = ground height) stable

// Query positions covering cells [lo, hi] with inflated queries of half-width c.
int cover(int lo, int hi, int c, int* out) {
  if (hi - lo <= 2 * c) {
    out[0] = lo + (hi - lo) / 2;
    return 1;
  }
  int n = 0;
  for (int q = lo + c; q + c < hi && n < 63; q += 2 * c + 1) out[n++] = q;
  out[n++] = hi - c;
  return n;
}

int cell_floor(double v, double inv_res) { return floor_to_int(v * inv_res + kCellBias); }

// Cells [lo, hi] the box p +- reach meets, from the floor cell up (the floor is handled by the
// z >= ground_z rule). Here rather than only in range_with() so that free() inlines it.
inline void cell_range(const Eigen::Vector3d& p, const Eigen::Vector3d& reach, double inv_res, int floor_cell,
                       Eigen::Vector3i& lo, Eigen::Vector3i& hi) {
  for (int a = 0; a < 3; ++a) {
    lo[a] = floor_to_int((p[a] - reach[a]) * inv_res - 1e-9);
    hi[a] = floor_to_int((p[a] + reach[a]) * inv_res + 1e-9);
  }
  lo.z() = std::max(lo.z(), floor_cell);
  hi.z() = std::max(hi.z(), lo.z());
}

}  // namespace

void BodyClearance::reset(const map::OccupancyQuery& map, const BodyClearanceConfig& config) {
  map_ = &map;
  cfg_ = config;
  res_ = map.resolution() > 0.0 ? map.resolution() : 0.1;
  inv_res_ = 1.0 / res_;
  floor_cell_ = cell_floor(cfg_.floor_height, inv_res_);
  evaluations_ = 0;
  lookups_ = 0;
  unknown_mask_.clear();
  box_has_unknown_ = false;
  const Aabb b = map.bounds();
  if (!b.min.allFinite() || !b.max.allFinite()) {
    dims_.setZero();
    return;
  }
  for (int a = 0; a < 3; ++a) {
    cell_lo_[a] = cell_floor(b.min[a], inv_res_);
    cell_hi_[a] = cell_floor(b.max[a], inv_res_);
    cell_last_[a] = static_cast<int>(std::floor(b.max[a] / res_ - kCellBias));
    const double d = 2.0 * cfg_.reach[a] / res_;
    ext0_[a] = std::max(0, static_cast<int>(std::floor(d - 1e-6)));
  }
  fill_unknown_mask();
  // Lower range corners of centres inside the bounds (and a cell either side).
  const Eigen::Vector3i reach_cells(static_cast<int>(std::ceil(cfg_.reach.x() / res_)) + 2,
                                    static_cast<int>(std::ceil(cfg_.reach.y() / res_)) + 2,
                                    static_cast<int>(std::ceil(cfg_.reach.z() / res_)) + 2);
  base_ = cell_lo_ - reach_cells;
  dims_ = cell_hi_ - base_ + Eigen::Vector3i::Ones();
  const std::size_t need = static_cast<std::size_t>(dims_.x()) * static_cast<std::size_t>(dims_.y()) *
                           static_cast<std::size_t>(dims_.z());
  if (need > (std::size_t{1} << 26)) {  // huge map: no dense cache, compute every query
    dims_.setZero();
    return;
  }
  if (cache_.size() < need) {
    cache_.assign(need, 0u);
    gen_ = 0;
  }
  ++gen_;
  if (gen_ >= 0xFFFFu) {  // stamps wrap: clear
    std::fill(cache_.begin(), cache_.end(), 0u);
    gen_ = 1;
  }
}

bool BodyClearance::range(const Eigen::Vector3d& p, Eigen::Vector3i& lo, Eigen::Vector3i& hi) const {
  range_with(p, cfg_.reach, lo, hi);
  return true;
}

void BodyClearance::range_with(const Eigen::Vector3d& p, const Eigen::Vector3d& reach, Eigen::Vector3i& lo,
                               Eigen::Vector3i& hi) const {
  cell_range(p, reach, inv_res_, floor_cell_, lo, hi);
}

bool BodyClearance::outside(const Eigen::Vector3d& p) const {
  // The cell holding p, floor(y), outside [cell_lo_, cell_hi_], without converting:
  // floor(y) < n <=> y < n and floor(y) > n <=> y >= n + 1 for an integer n.
  for (int a = 0; a < 3; ++a) {
    const double y = p[a] * inv_res_ + kCellBias;
    if (y < cell_lo_[a] || y >= cell_hi_[a] + 1.0) return true;
  }
  return false;
}

bool BodyClearance::free_at_yaw(const Eigen::Vector3d& p, double yaw, bool outside_is_blocked, double yaw_tolerance,
                                double grow) {
  return free(p, outside_is_blocked) || free_turned(p, yaw, outside_is_blocked, yaw_tolerance, grow);
}

bool BodyClearance::free_turned(const Eigen::Vector3d& p, double yaw, bool outside_is_blocked,
                                double yaw_tolerance, double grow) const {
  if (!std::isfinite(yaw) || !(cfg_.yaw_half_extents.array() > 0.0).all()) return false;
  // free(p) failed on the any-yaw box: also for the outside / below-floor / NaN rules, which
  // do not depend on the yaw; those are re-checked here before the narrower box is asked.
  if (map_ == nullptr || !p.allFinite() || p.z() < cfg_.ground_z - 1e-6) return false;
  if (outside_is_blocked && outside(p)) return false;
  const Eigen::Vector2d h = cfg_.yaw_half_extents + Eigen::Vector2d::Constant(grow);
  const Eigen::Vector2d r = yaw_tolerance > 0.0 ? reach_over_yaws(h, yaw, yaw_tolerance) : reach_at_yaw(h, yaw);
  Eigen::Vector3i lo, hi;
  range_with(p, Eigen::Vector3d(r.x(), r.y(), cfg_.reach.z()), lo, hi);
  return compute(lo, hi);
}

bool BodyClearance::compute(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) const {
  ++evaluations_;
  const int c = cfg_.inflation_cells;
  // Only cells inside the map can be occupied; covering queries outside it would see no
  // inflation and miss obstacles in the map's edge cells.
  Eigen::Vector3i a = lo.cwiseMax(cell_lo_), b = hi.cwiseMin(cell_last_);
  if ((a.array() <= b.array()).all()) {
    int qx[64], qy[64], qz[64];
    const int nx = cover(a.x(), b.x(), c, qx), ny = cover(a.y(), b.y(), c, qy), nz = cover(a.z(), b.z(), c, qz);
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          const Eigen::Vector3d q((qx[i] + 0.5) * res_, (qy[j] + 0.5) * res_, (qz[k] + 0.5) * res_);
          if (map_->is_occupied_inflated(q, cfg_.predictions)) return false;
        }
  }
  // Unknown is not inflated by the map, so every covered cell is asked.
  if (cfg_.unknown_is_occupied) return !any_unknown_cell(lo, hi);
  return unknown_mask_.empty() || !any_unknown(lo, hi);
}

bool BodyClearance::any_unknown_cell(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) const {
  for (int z = lo.z(); z <= hi.z(); ++z)
    for (int y = lo.y(); y <= hi.y(); ++y)
      for (int x = lo.x(); x <= hi.x(); ++x) {
        const Eigen::Vector3d q((x + 0.5) * res_, (y + 0.5) * res_, (z + 0.5) * res_);
        if (map_->state(q, cfg_.predictions) == map::CellState::Unknown) return true;
      }
  return false;
}

bool BodyClearance::seen(const Eigen::Vector3d& p) const {
  if (map_ == nullptr || !p.allFinite()) return false;
  Eigen::Vector3i lo, hi;
  range(p, lo, hi);
  return !any_unknown_cell(lo, hi);
}

// Whether a cell of [lo, hi] is marked in unknown_mask_ (Unknown, centre in unknown_box, not in
// unknown_exempt).
bool BodyClearance::any_unknown(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) const {
  const Eigen::Vector3i a = (lo - ubox_lo_).cwiseMax(0), b = (hi - ubox_lo_).cwiseMin(ubox_n_ - Eigen::Vector3i::Ones());
  if ((a.array() > b.array()).any()) return false;
  for (int z = a.z(); z <= b.z(); ++z)
    for (int y = a.y(); y <= b.y(); ++y) {
      const std::size_t row = (static_cast<std::size_t>(z) * static_cast<std::size_t>(ubox_n_.y()) +
                               static_cast<std::size_t>(y)) * static_cast<std::size_t>(ubox_n_.x());
      for (int x = a.x(); x <= b.x(); ++x)
        if (unknown_mask_[row + static_cast<std::size_t>(x)]) return true;
    }
  return false;
}

void BodyClearance::fill_unknown_mask() {
  unknown_mask_.clear();
  box_has_unknown_ = false;
  const Aabb& box = cfg_.unknown_box;
  if (cfg_.unknown_is_occupied || !(box.min.array() <= box.max.array()).all()) return;
  // Cells whose centres lie in the box, clipped to the map (cells outside it are never Unknown
  // to the checks above; clamped before the cast: max z may be infinite).
  for (int k = 0; k < 3; ++k) {
    const double from = std::max(std::ceil(box.min[k] / res_ - 0.5), static_cast<double>(cell_lo_[k]));
    const double to = std::min(std::floor(box.max[k] / res_ - 0.5), static_cast<double>(cell_last_[k]));
    ubox_lo_[k] = static_cast<int>(from);
    ubox_n_[k] = std::max(0, static_cast<int>(to) - ubox_lo_[k] + 1);
  }
  if ((ubox_n_.array() == 0).any()) return;
  unknown_mask_.assign(static_cast<std::size_t>(ubox_n_.x()) * static_cast<std::size_t>(ubox_n_.y()) *
                           static_cast<std::size_t>(ubox_n_.z()),
                       0);
  std::size_t i = 0;
  for (int z = 0; z < ubox_n_.z(); ++z)
    for (int y = 0; y < ubox_n_.y(); ++y)
      for (int x = 0; x < ubox_n_.x(); ++x, ++i) {
        const Eigen::Vector3d q((ubox_lo_.x() + x + 0.5) * res_, (ubox_lo_.y() + y + 0.5) * res_,
                                (ubox_lo_.z() + z + 0.5) * res_);
        unknown_mask_[i] = !cfg_.unknown_exempt.contains(q) && map_->state(q, cfg_.predictions) == map::CellState::Unknown;
        box_has_unknown_ = box_has_unknown_ || unknown_mask_[i];
      }
  if (!box_has_unknown_) unknown_mask_.clear();  // nothing can block: compute() skips the box
}

bool BodyClearance::free_uncached(const Eigen::Vector3d& p) const {
  if (map_ == nullptr || !p.allFinite() || p.z() < cfg_.ground_z - 1e-6) return false;
  if (cfg_.outside_is_blocked && outside(p)) return false;
  Eigen::Vector3i lo, hi;
  range(p, lo, hi);
  return compute(lo, hi);
}

bool BodyClearance::free(const Eigen::Vector3d& p, bool outside_is_blocked) {
  ++lookups_;
  if (map_ == nullptr || !p.allFinite() || p.z() < cfg_.ground_z - 1e-6) return false;
  if (outside_is_blocked && outside(p)) return false;
  Eigen::Vector3i lo, hi;
  cell_range(p, cfg_.reach, inv_res_, floor_cell_, lo, hi);
  const Eigen::Vector3i rel = lo - base_;
  const Eigen::Vector3i ext = hi - lo - ext0_;
  if (dims_.x() == 0 || (rel.array() < 0).any() || (rel.array() >= dims_.array()).any() ||
      (ext.array() < 0).any() || (ext.array() > 1).any())
    return compute(lo, hi);
  const std::size_t idx = (static_cast<std::size_t>(rel.z()) * static_cast<std::size_t>(dims_.y()) +
                           static_cast<std::size_t>(rel.y())) * static_cast<std::size_t>(dims_.x()) +
                          static_cast<std::size_t>(rel.x());
  std::uint32_t& e = cache_[idx];
  if ((e >> 16) != gen_) e = gen_ << 16;
  const int shift = 2 * (ext.x() | ext.y() << 1 | ext.z() << 2);
  const std::uint32_t v = (e >> shift) & 3u;
  if (v != 0u) return v == 1u;
  const bool f = compute(lo, hi);
  e |= (f ? 1u : 2u) << shift;
  return f;
}

bool BodySpaceMap::ray_blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool inflated,
                               map::Predictions predictions, Eigen::Vector3d* hit) const {
  if (!inflated) return c_->map()->ray_blocked(from, to, false, predictions, hit);
  const double step = 0.25 * resolution();
  const int n = std::max(1, static_cast<int>(std::ceil((to - from).norm() / step)));
  for (int k = 0; k <= n; ++k) {
    const Eigen::Vector3d p = from + (to - from) * (static_cast<double>(k) / n);
    if (!c_->free(p, false)) {
      if (hit) *hit = p;
      return true;
    }
  }
  return false;
}

}  // namespace henav::plan::detail
