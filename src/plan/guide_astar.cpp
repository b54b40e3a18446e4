#include "henav/plan/guide_astar.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "henav/core/error.hpp"

namespace henav::plan {
namespace {

constexpr std::uint8_t kSeen = 1;
constexpr std::uint8_t kClosed = 2;
constexpr std::uint8_t kBlocked = 4;
constexpr std::uint8_t kChecked = 8;


}  // namespace

Status GuideAStarParams::validate() const {
  if (!(std::isfinite(step) && step > 0.0)) return Status::failure("GuideAStarParams.step: must be finite and > 0");
  if (!(std::isfinite(tie_breaker) && tie_breaker >= 1.0))
    return Status::failure("GuideAStarParams.tie_breaker: must be finite and >= 1");
  if (!(std::isfinite(aerial_penalty) && aerial_penalty >= 0.0))
    return Status::failure("GuideAStarParams.aerial_penalty: must be finite and >= 0");
  if (!std::isfinite(ground_height)) return Status::failure("GuideAStarParams.ground_height: must be finite");
  if (!(std::isfinite(ground_judge) && ground_judge >= 0.0))
    return Status::failure("GuideAStarParams.ground_judge: must be finite and >= 0");
  if (!(std::isfinite(z_heuristic_weight) && z_heuristic_weight >= 0.0))
    return Status::failure("GuideAStarParams.z_heuristic_weight: must be finite and >= 0");
  if (!(std::isfinite(margin) && margin >= 0.0)) return Status::failure("GuideAStarParams.margin: must be finite and >= 0");
  if (!(max_time > 0.0)) return Status::failure("GuideAStarParams.max_time: must be > 0");
  if (max_nodes < 27 || max_nodes > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    return Status::failure("GuideAStarParams.max_nodes: must be in [27, 2^31)");
  if (!(std::isfinite(max_push) && max_push >= 0.0)) return Status::failure("GuideAStarParams.max_push: must be >= 0");
  return Status::ok();
}

std::string_view to_string(GuideAStarStatus status) noexcept {
  switch (status) {
    case GuideAStarStatus::Found: return "Found";
    case GuideAStarStatus::NoPath: return "NoPath";
    case GuideAStarStatus::Timeout: return "Timeout";
    case GuideAStarStatus::Cancelled: return "Cancelled";
    case GuideAStarStatus::StartBlocked: return "StartBlocked";
    case GuideAStarStatus::EndBlocked: return "EndBlocked";
    case GuideAStarStatus::BoxTooLarge: return "BoxTooLarge";
    case GuideAStarStatus::BudgetSpent: return "BudgetSpent";
    case GuideAStarStatus::InvalidInput: return "InvalidInput";
  }
  return "Unknown";
}

GuideAStar::GuideAStar(const GuideAStarParams& params) : params_(params) {
  const Status s = params_.validate();
  if (!s) throw Error(ErrorCode::InvalidArgument, s.message(), "GuideAStar");
}

bool GuideAStar::push_out(Eigen::Vector3d& p, const Eigen::Vector3d& away_from, const map::OccupancyQuery& map) const {
  if (!map.is_occupied_inflated(p)) return true;
  const Eigen::Vector3d d = p - away_from;
  const double len = d.norm();
  if (!(len > 1e-9)) return false;
  const Eigen::Vector3d dir = d / len;
  const int max_steps = static_cast<int>(std::ceil(params_.max_push / params_.step));
  for (int s = 0; s < max_steps; ++s) {
    p += params_.step * dir;
    if (!map.is_occupied_inflated(p)) return true;
  }
  return false;
}

double GuideAStar::heuristic(int i, int j, int k) const {
  double d[3] = {std::fabs(static_cast<double>(i - gi_)), std::fabs(static_cast<double>(j - gj_)),
                 params_.z_heuristic_weight * std::fabs(static_cast<double>(k - gk_))};
  if (d[0] < d[1]) std::swap(d[0], d[1]);
  if (d[1] < d[2]) std::swap(d[1], d[2]);
  if (d[0] < d[1]) std::swap(d[0], d[1]);
  // Octile 3D: sqrt3 on the smallest, sqrt2 on the middle excess, 1 on the rest.
  const double h = d[0] + (std::sqrt(2.0) - 1.0) * d[1] + (std::sqrt(3.0) - std::sqrt(2.0)) * d[2];
  return params_.tie_breaker * h;
}

const GuideAStarResult& GuideAStar::search(const Eigen::Vector3d& start, const Eigen::Vector3d& end,
                                           const map::OccupancyQuery& map, const Termination& termination,
                                           std::size_t max_expansions) {
  GuideAStarResult& r = result_;
  max_expansions_ = max_expansions;
  r.path.clear();
  r.cost = 0.0;
  r.aerial_steps = 0;
  r.expansions = 0;
  r.pool_nodes = 0;
  r.start = start;
  r.end = end;
  if (!start.allFinite() || !end.allFinite()) {
    r.status = GuideAStarStatus::InvalidInput;
    return r;
  }
  if (termination.cancelled()) {
    r.status = GuideAStarStatus::Cancelled;
    return r;
  }
  // EGO: push a blocked start away from the end, a blocked end away from the start.
  if (!push_out(r.start, end, map)) {
    r.status = GuideAStarStatus::StartBlocked;
    return r;
  }
  if (!push_out(r.end, start, map)) {
    r.status = GuideAStarStatus::EndBlocked;
    return r;
  }
  const Termination limit = termination.tightened(params_.max_time * 1000.0);
  // Box: start/end box plus a margin. When the box was cut by the margin (not by the map
  // window) and holds no path, retry with the margin doubled, up to the whole window.
  double margin = std::max(params_.margin, 0.5 * (r.end - r.start).norm());
  for (int attempt = 0;; ++attempt) {
    bool margin_limited = false;
    r.status = search_box(margin, map, termination, limit, &margin_limited);
    if (r.status != GuideAStarStatus::NoPath || !margin_limited || attempt >= 3) return r;
    margin *= 2.0;
  }
}

GuideAStarStatus GuideAStar::search_box(double m, const map::OccupancyQuery& map, const Termination& termination,
                                        const Termination& limit, bool* margin_limited) {
  GuideAStarResult& r = result_;
  r.path.clear();
  const Eigen::Vector3d s = r.start, e = r.end;
  const double step = params_.step;
  const Aabb b = map.bounds();
  Eigen::Vector3d lo = s.cwiseMin(e).array() - m, hi = s.cwiseMax(e).array() + m;
  *margin_limited = (lo.array() > b.min.array()).any() || (hi.array() < b.max.array()).any();
  lo = lo.cwiseMax(b.min).cwiseMin(s.cwiseMin(e));
  hi = hi.cwiseMin(b.max).cwiseMax(s.cwiseMax(e));
  int below[3], above[3];
  for (int a = 0; a < 3; ++a) {
    below[a] = static_cast<int>(std::floor((s[a] - lo[a]) / step + 1e-9));
    above[a] = static_cast<int>(std::floor((hi[a] - s[a]) / step + 1e-9));
  }
  nx_ = below[0] + above[0] + 1;
  ny_ = below[1] + above[1] + 1;
  nz_ = below[2] + above[2] + 1;
  origin_ = s - step * Eigen::Vector3d(below[0], below[1], below[2]);
  const double total = static_cast<double>(nx_) * ny_ * nz_;
  if (total > static_cast<double>(params_.max_nodes)) {
    r.pool_nodes = static_cast<std::size_t>(total);
    return GuideAStarStatus::BoxTooLarge;
  }
  const auto n = static_cast<std::size_t>(total);
  r.pool_nodes = n;
  if (g_.size() < n) {  // grow only; stamps make clearing unnecessary
    g_.resize(n);
    parent_.resize(n);
    stamp_.resize(n, 0);
    flags_.resize(n);
  }
  if (++generation_ == 0) {  // wrapped: invalidate everything once
    std::fill(stamp_.begin(), stamp_.end(), 0u);
    generation_ = 1;
  }
  const auto clampi = [](int v, int hi_v) { return std::min(std::max(v, 0), hi_v - 1); };
  gi_ = clampi(static_cast<int>(std::lround((e.x() - origin_.x()) / step)), nx_);
  gj_ = clampi(static_cast<int>(std::lround((e.y() - origin_.y()) / step)), ny_);
  gk_ = clampi(static_cast<int>(std::lround((e.z() - origin_.z()) / step)), nz_);
  const auto index = [this](int i, int j, int k) {
    return static_cast<std::int32_t>((static_cast<std::size_t>(k) * ny_ + j) * nx_ + i);
  };
  const std::int32_t start_id = index(below[0], below[1], below[2]);
  const std::int32_t goal_id = index(gi_, gj_, gk_);
  const auto touch = [this](std::int32_t id) {
    const auto u = static_cast<std::size_t>(id);
    if (stamp_[u] != generation_) {
      stamp_[u] = generation_;
      flags_[u] = 0;
      g_[u] = std::numeric_limits<float>::infinity();
    }
  };

  open_.clear();
  touch(start_id);
  g_[static_cast<std::size_t>(start_id)] = 0.0f;
  flags_[static_cast<std::size_t>(start_id)] = kSeen | kChecked;
  parent_[static_cast<std::size_t>(start_id)] = -1;
  touch(goal_id);
  flags_[static_cast<std::size_t>(goal_id)] |= kChecked;  // the end was checked at its exact position
  open_.push_back({static_cast<float>(heuristic(below[0], below[1], below[2])), start_id});

  const auto heap_less = [](const OpenEntry& a, const OpenEntry& b) { return a.f > b.f; };  // min-heap
  static const double kStepLen[4] = {0.0, 1.0, std::sqrt(2.0), std::sqrt(3.0)};
  bool found = false;
  while (!open_.empty()) {
    std::pop_heap(open_.begin(), open_.end(), heap_less);
    const OpenEntry top = open_.back();
    open_.pop_back();
    const auto cu = static_cast<std::size_t>(top.node);
    if (flags_[cu] & kClosed) continue;  // stale duplicate
    flags_[cu] |= kClosed;
    ++r.expansions;
    if (top.node == goal_id) {
      found = true;
      break;
    }
    if ((r.expansions & 127u) == 0 && limit.expired())
      return termination.cancelled() ? GuideAStarStatus::Cancelled : GuideAStarStatus::Timeout;
    if (max_expansions_ > 0 && r.expansions >= max_expansions_) return GuideAStarStatus::BudgetSpent;
    const int ci = static_cast<int>(cu % static_cast<std::size_t>(nx_));
    const int cj = static_cast<int>((cu / static_cast<std::size_t>(nx_)) % static_cast<std::size_t>(ny_));
    const int ck = static_cast<int>(cu / (static_cast<std::size_t>(nx_) * ny_));
    const double gc = g_[cu];
    for (int dk = -1; dk <= 1; ++dk) {
      const int k = ck + dk;
      if (k < 0 || k >= nz_) continue;
      const double z = origin_.z() + k * step;
      const double penalty = is_aerial(z) ? params_.aerial_penalty : 0.0;  // metric z (HE-Nav fix)
      for (int dj = -1; dj <= 1; ++dj) {
        const int j = cj + dj;
        if (j < 0 || j >= ny_) continue;
        for (int di = -1; di <= 1; ++di) {
          const int i = ci + di;
          if (i < 0 || i >= nx_ || (di == 0 && dj == 0 && dk == 0)) continue;
          const std::int32_t id = index(i, j, k);
          touch(id);
          const auto u = static_cast<std::size_t>(id);
          std::uint8_t& fl = flags_[u];
          if (fl & kClosed) continue;
          if (!(fl & kChecked)) {
            fl |= kChecked;
            const Eigen::Vector3d p = origin_ + step * Eigen::Vector3d(i, j, k);
            if (map.is_occupied_inflated(p)) fl |= kBlocked;
          }
          if (fl & kBlocked) continue;
          const double ng = gc + kStepLen[std::abs(di) + std::abs(dj) + std::abs(dk)] + penalty;
          if (ng < g_[u]) {
            g_[u] = static_cast<float>(ng);
            parent_[u] = top.node;
            fl |= kSeen;
            open_.push_back({static_cast<float>(ng + heuristic(i, j, k)), id});
            std::push_heap(open_.begin(), open_.end(), heap_less);
          }
        }
      }
    }
  }
  if (!found) return GuideAStarStatus::NoPath;
  trace_.clear();
  for (std::int32_t id = goal_id; id >= 0; id = parent_[static_cast<std::size_t>(id)]) trace_.push_back(id);
  r.path.reserve(trace_.size());
  for (auto it = trace_.rbegin(); it != trace_.rend(); ++it) {
    const auto u = static_cast<std::size_t>(*it);
    const int i = static_cast<int>(u % static_cast<std::size_t>(nx_));
    const int j = static_cast<int>((u / static_cast<std::size_t>(nx_)) % static_cast<std::size_t>(ny_));
    const int k = static_cast<int>(u / (static_cast<std::size_t>(nx_) * ny_));
    const Eigen::Vector3d p = origin_ + step * Eigen::Vector3d(i, j, k);
    if (!r.path.empty() && is_aerial(p.z())) ++r.aerial_steps;
    r.path.push_back(p);
  }
  r.path.front() = s;
  if (r.path.size() > 1) r.path.back() = e;
  r.cost = g_[static_cast<std::size_t>(goal_id)];
  return GuideAStarStatus::Found;
}

}  // namespace henav::plan
