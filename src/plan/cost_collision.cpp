#include "henav/plan/costs/collision.hpp"

namespace henav::plan {

void CollisionCost::reset(Eigen::Index n) {
  const auto count = static_cast<std::size_t>(n < 0 ? 0 : n);
  if (pairs_.size() < count) pairs_.resize(count);
  for (auto& list : pairs_) list.clear();
  used_ = count;
}

void CollisionCost::clear_pairs() {
  for (auto& list : pairs_) list.clear();
}

void CollisionCost::add_pair(Eigen::Index i, const PvPair& pair) {
  const auto idx = static_cast<std::size_t>(i);
  if (idx >= used_) {  // grow on demand (setup, not the solver's hot loop)
    if (pairs_.size() <= idx) pairs_.resize(idx + 1);
    used_ = idx + 1;
  }
  pairs_[idx].push_back(pair);
}

std::size_t CollisionCost::total_pairs() const {
  std::size_t n = 0;
  for (std::size_t i = 0; i < used_; ++i) n += pairs_[i].size();
  return n;
}

double CollisionCost::penalty(double c, double sf, double* dcost_dc) {
  if (c <= 0.0) {
    *dcost_dc = 0.0;
    return 0.0;
  }
  if (c <= sf) {
    *dcost_dc = 3.0 * c * c;
    return c * c * c;
  }
  *dcost_dc = 6.0 * sf * c - 3.0 * sf * sf;
  return 3.0 * sf * c * c - 3.0 * sf * sf * c + sf * sf * sf;
}

double CollisionCost::accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) {
  double cost = 0.0;
  const auto n = static_cast<std::size_t>(q.cols());
  const std::size_t end = used_ < n ? used_ : n;
  for (std::size_t i = 0; i < end; ++i) {
    const auto col = static_cast<Eigen::Index>(i);
    for (const PvPair& pr : pairs_[i]) {
      const double d = (q.col(col) - pr.p).dot(pr.v);
      double dj = 0.0;
      cost += penalty(clearance_ - d, clearance_, &dj);
      if (dj != 0.0) grad.col(col) -= (scale * dj) * pr.v;  // dc/dQ = -v
    }
  }
  return cost;
}

}  // namespace henav::plan
