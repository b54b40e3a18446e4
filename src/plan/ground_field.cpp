// The front end's ground-distance lower bound (include/henav/plan/detail/ground_field.hpp).
#include "henav/plan/detail/ground_field.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "henav/core/floor_int.hpp"

namespace henav::plan::detail {
namespace {

constexpr float kUnreached = std::numeric_limits<float>::infinity();
constexpr double kOctileOverEuclid = 1.0824;  // 1 / cos(22.5 deg): an octile path's worst excess
constexpr double kCellBias = 1e-6;

}  // namespace

BodyClearanceConfig GroundDistanceField::config_for(const BodyClearanceConfig& search, double res) {
  BodyClearanceConfig cc = search;
  const double shrink = 0.5 * res + 1e-9;
  cc.reach.x() = std::max(0.0, cc.reach.x() - shrink);
  cc.reach.y() = std::max(0.0, cc.reach.y() - shrink);
  cc.unknown_is_occupied = false;
  cc.unknown_box = cc.unknown_exempt = BodyClearanceConfig{}.unknown_box;
  cc.outside_is_blocked = true;
  return cc;
}

bool GroundDistanceField::free_cell(BodyClearance& c, int ix, int iy) {
  std::uint8_t& s = state_[static_cast<std::size_t>(iy) * nx_ + ix];
  if (s == 0) {
    const Eigen::Vector3d p((x0_ + ix + 0.5) * res_, (y0_ + iy + 0.5) * res_, ground_z_);
    s = c.free(p, true) ? 1 : 2;
  }
  return s == 1;
}

void GroundDistanceField::build(BodyClearance& clearance, const Aabb& bounds, double res, double ground_z,
                                const Eigen::Vector3d& goal) {
  built_ = false;
  if (!(res > 0.0) || !bounds.min.allFinite() || !bounds.max.allFinite() || !goal.allFinite()) return;
  res_ = res;
  inv_res_ = 1.0 / res;
  ground_z_ = ground_z;
  x0_ = floor_to_int(bounds.min.x() * inv_res_ + kCellBias);
  y0_ = floor_to_int(bounds.min.y() * inv_res_ + kCellBias);
  nx_ = floor_to_int(bounds.max.x() * inv_res_ - kCellBias) - x0_ + 1;
  ny_ = floor_to_int(bounds.max.y() * inv_res_ - kCellBias) - y0_ + 1;
  if (nx_ <= 0 || ny_ <= 0) return;
  const std::size_t n = static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_);
  dist_.assign(n, kUnreached);
  state_.assign(n, 0);
  heap_.clear();
  const auto seed = [&](int ix, int iy, double d) {
    if (!free_cell(clearance, ix, iy)) return;
    float& cur = dist_[static_cast<std::size_t>(iy) * nx_ + ix];
    if (static_cast<float>(d) < cur) {
      cur = static_cast<float>(d);
      heap_.emplace_back(cur, iy * nx_ + ix);
    }
  };
  const int gx = floor_to_int(goal.x() * inv_res_ + kCellBias) - x0_;
  const int gy = floor_to_int(goal.y() * inv_res_ + kCellBias) - y0_;
  if (gx >= 0 && gx < nx_ && gy >= 0 && gy < ny_) {
    seed(gx, gy, 0.0);
  } else {  // leave the bounds anywhere, then straight to the goal
    const auto edge = [&](int ix, int iy) {
      const Eigen::Vector2d c((x0_ + ix + 0.5) * res_, (y0_ + iy + 0.5) * res_);
      seed(ix, iy, (c - goal.head<2>()).norm());
    };
    for (int ix = 0; ix < nx_; ++ix) {
      edge(ix, 0);
      edge(ix, ny_ - 1);
    }
    for (int iy = 1; iy + 1 < ny_; ++iy) {
      edge(0, iy);
      edge(nx_ - 1, iy);
    }
  }
  if (heap_.empty()) return;  // no free cell to start from: no bounds (not "unreachable everywhere")
  std::make_heap(heap_.begin(), heap_.end(), std::greater<>());
  const float straight = static_cast<float>(res_), diagonal = static_cast<float>(res_ * std::sqrt(2.0));
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), std::greater<>());
    const auto [d, idx] = heap_.back();
    heap_.pop_back();
    if (d > dist_[static_cast<std::size_t>(idx)]) continue;  // stale entry
    const int ix = idx % nx_, iy = idx / nx_;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int jx = ix + dx, jy = iy + dy;
        if ((dx == 0 && dy == 0) || jx < 0 || jy < 0 || jx >= nx_ || jy >= ny_) continue;
        const float nd = d + (dx != 0 && dy != 0 ? diagonal : straight);
        float& cur = dist_[static_cast<std::size_t>(jy) * nx_ + jx];
        if (nd >= cur || !free_cell(clearance, jx, jy)) continue;
        cur = nd;
        heap_.emplace_back(nd, jy * nx_ + jx);
        std::push_heap(heap_.begin(), heap_.end(), std::greater<>());
      }
  }
  // Chamfer distance (3x3 mask, exact octile distance without obstacles) to the reached cells.
  to_component_.assign(n, kUnreached);
  for (std::size_t i = 0; i < n; ++i)
    if (dist_[i] != kUnreached) to_component_[i] = 0.0f;
  const auto relax = [&](int ix, int iy, int jx, int jy, float step) {
    if (jx < 0 || jy < 0 || jx >= nx_ || jy >= ny_) return;
    float& cur = to_component_[static_cast<std::size_t>(iy) * nx_ + ix];
    cur = std::min(cur, to_component_[static_cast<std::size_t>(jy) * nx_ + jx] + step);
  };
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix) {
      relax(ix, iy, ix - 1, iy, straight);
      relax(ix, iy, ix - 1, iy - 1, diagonal);
      relax(ix, iy, ix, iy - 1, straight);
      relax(ix, iy, ix + 1, iy - 1, diagonal);
    }
  for (int iy = ny_ - 1; iy >= 0; --iy)
    for (int ix = nx_ - 1; ix >= 0; --ix) {
      relax(ix, iy, ix + 1, iy, straight);
      relax(ix, iy, ix + 1, iy + 1, diagonal);
      relax(ix, iy, ix, iy + 1, straight);
      relax(ix, iy, ix - 1, iy + 1, diagonal);
    }
  built_ = true;
}

const float* GroundDistanceField::at(const std::vector<float>& grid, const Eigen::Vector3d& p) const {
  if (!built_) return nullptr;
  const int ix = floor_to_int(p.x() * inv_res_ + kCellBias) - x0_;
  const int iy = floor_to_int(p.y() * inv_res_ + kCellBias) - y0_;
  if (ix < 0 || iy < 0 || ix >= nx_ || iy >= ny_) return nullptr;
  return &grid[static_cast<std::size_t>(iy) * nx_ + ix];
}

double GroundDistanceField::flight_distance(const Eigen::Vector3d& p) const {
  const float* d = at(to_component_, p);
  if (d == nullptr || *d == kUnreached) return 0.0;
  return std::max(0.0, static_cast<double>(*d) / kOctileOverEuclid - res_);
}

double GroundDistanceField::distance(const Eigen::Vector3d& p) const {
  const float* d = at(dist_, p);
  if (d == nullptr) return 0.0;
  if (*d == kUnreached) return std::numeric_limits<double>::infinity();
  return std::max(0.0, static_cast<double>(*d) / kOctileOverEuclid - 2.0 * res_);
}

}  // namespace henav::plan::detail
