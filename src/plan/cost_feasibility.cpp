#include "henav/plan/costs/feasibility.hpp"

#include <cmath>

namespace henav::plan {
namespace {

// Excess of |x| over the limit (signed like x) or 0.
inline double excess(double x, double limit) {
  if (x > limit) return x - limit;
  if (x < -limit) return x + limit;
  return 0.0;
}

}  // namespace

double FeasibilityCost::accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) {
  const CostContext& ctx = context();
  const double ts = ctx.dt;
  const double inv_ts = 1.0 / ts;
  const double inv_ts2 = inv_ts * inv_ts;
  const Eigen::Index n = q.cols();
  double cost = 0.0;

  // Velocity: EGO scales the squared excess by 1/ts^2.
  for (Eigen::Index i = 0; i + 1 < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      const double e = excess((q(k, i + 1) - q(k, i)) * inv_ts, ctx.max_vel);
      if (e == 0.0) continue;
      cost += e * e * inv_ts2;
      const double g = scale * 2.0 * e * inv_ts * inv_ts2;
      grad(k, i) -= g;
      grad(k, i + 1) += g;
    }
  }
  // Acceleration: unscaled squared excess.
  for (Eigen::Index i = 0; i + 2 < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      const double e = excess((q(k, i + 2) - 2.0 * q(k, i + 1) + q(k, i)) * inv_ts2, ctx.max_acc);
      if (e == 0.0) continue;
      cost += e * e;
      const double g = scale * 2.0 * e * inv_ts2;
      grad(k, i) += g;
      grad(k, i + 1) -= 2.0 * g;
      grad(k, i + 2) += g;
    }
  }
  if (!enable_jerk_) return cost;
  // Jerk (HE-Nav paper J_j): unscaled squared excess, like acceleration.
  const double inv_ts3 = inv_ts2 * inv_ts;
  for (Eigen::Index i = 0; i + 3 < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      const double j = (q(k, i + 3) - 3.0 * q(k, i + 2) + 3.0 * q(k, i + 1) - q(k, i)) * inv_ts3;
      const double e = excess(j, ctx.max_jerk);
      if (e == 0.0) continue;
      cost += e * e;
      const double g = scale * 2.0 * e * inv_ts3;
      grad(k, i) -= g;
      grad(k, i + 1) += 3.0 * g;
      grad(k, i + 2) -= 3.0 * g;
      grad(k, i + 3) += g;
    }
  }
  return cost;
}

}  // namespace henav::plan
