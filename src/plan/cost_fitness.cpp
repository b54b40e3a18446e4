#include "henav/plan/costs/fitness.hpp"

namespace henav::plan {

double FitnessCost::accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) {
  const int order = context().order;
  const Eigen::Index n = q.cols();
  double cost = 0.0;
  // i = order - 1 .. n - order, needing ref_{i-2} .. ref_i.
  for (Eigen::Index i = order - 1; i <= n - order; ++i) {
    if (i < 2 || i + 1 >= n || static_cast<std::size_t>(i) >= ref_.size()) break;
    const auto ri = static_cast<std::size_t>(i);
    const Eigen::Vector3d x = (q.col(i - 1) + 4.0 * q.col(i) + q.col(i + 1)) / 6.0 - ref_[ri - 1];
    const Eigen::Vector3d dir = ref_[ri] - ref_[ri - 2];
    const double len = dir.norm();
    if (!(len > 1e-12)) continue;
    const Eigen::Vector3d v = dir / len;
    const double xv = x.dot(v);
    const Eigen::Vector3d perp = x - xv * v;  // |x x v|^2 = |perp|^2 for unit v
    cost += xv * xv / a2_ + perp.squaredNorm() / b2_;
    const Eigen::Vector3d df_dx = (2.0 * xv / a2_) * v + (2.0 / b2_) * perp;
    const Eigen::Vector3d g = (scale / 6.0) * df_dx;
    grad.col(i - 1) += g;
    grad.col(i) += 4.0 * g;
    grad.col(i + 1) += g;
  }
  return cost;
}

}  // namespace henav::plan
