#include "henav/plan/costs/smoothness.hpp"

namespace henav::plan {

double SmoothnessCost::accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) {
  double cost = 0.0;
  const Eigen::Index n = q.cols();
  for (Eigen::Index i = 0; i + 3 < n; ++i) {
    const Eigen::Vector3d jerk = q.col(i + 3) - 3.0 * q.col(i + 2) + 3.0 * q.col(i + 1) - q.col(i);
    cost += jerk.squaredNorm();
    const Eigen::Vector3d g = (2.0 * scale) * jerk;
    grad.col(i) -= g;
    grad.col(i + 1) += 3.0 * g;
    grad.col(i + 2) -= 3.0 * g;
    grad.col(i + 3) += g;
  }
  return cost;
}

}  // namespace henav::plan
