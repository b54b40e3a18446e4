#include "henav/plan/costs/curvature.hpp"

#include <cmath>

namespace henav::plan {

double CurvatureCost::accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) {
  const CostContext& ctx = context();
  const Eigen::Index n = q.cols();
  constexpr double kMinLength = 1e-6;
  double cost = 0.0;
  for (Eigen::Index i = 0; i + 2 < n; ++i) {
    if (!ctx.is_ground(i) || !ctx.is_ground(i + 1) || !ctx.is_ground(i + 2)) continue;
    const double ax = q(0, i + 1) - q(0, i), ay = q(1, i + 1) - q(1, i);
    const double bx = q(0, i + 2) - q(0, i + 1), by = q(1, i + 2) - q(1, i + 1);
    const double len_a = std::hypot(ax, ay);
    const double len_b = std::hypot(bx, by);
    if (len_a < kMinLength || len_b < kMinLength) continue;
    const double cr = ax * by - ay * bx;  // a x b (z)
    const double dt = ax * bx + ay * by;  // a . b
    const double theta = std::atan2(cr, dt);
    const double phi = std::fabs(theta);
    const double kappa = phi / len_a;
    if (kappa <= kappa_max_) continue;
    const double e = kappa - kappa_max_;
    cost += e * e;
    // d theta = (dt * d cr - cr * d dt) / (cr^2 + dt^2) = (d cr * dt - cr * d dt) / (|a|^2 |b|^2).
    const double inv_r2 = 1.0 / (cr * cr + dt * dt);
    const double sgn = theta >= 0.0 ? 1.0 : -1.0;
    // d cr / d a = (by, -bx), d cr / d b = (-ay, ax); d dt / d a = b, d dt / d b = a.
    const double dphi_dax = sgn * (dt * by - cr * bx) * inv_r2;
    const double dphi_day = sgn * (-dt * bx - cr * by) * inv_r2;
    const double dphi_dbx = sgn * (-dt * ay - cr * ax) * inv_r2;
    const double dphi_dby = sgn * (dt * ax - cr * ay) * inv_r2;
    // kappa = phi / |a|.
    const double inv_la = 1.0 / len_a;
    const double dk_dax = dphi_dax * inv_la - phi * ax * inv_la * inv_la * inv_la;
    const double dk_day = dphi_day * inv_la - phi * ay * inv_la * inv_la * inv_la;
    const double dk_dbx = dphi_dbx * inv_la;
    const double dk_dby = dphi_dby * inv_la;
    const double g = scale * 2.0 * e;
    // a = Q1 - Q0, b = Q2 - Q1.
    grad(0, i) -= g * dk_dax;
    grad(1, i) -= g * dk_day;
    grad(0, i + 1) += g * (dk_dax - dk_dbx);
    grad(1, i + 1) += g * (dk_day - dk_dby);
    grad(0, i + 2) += g * dk_dbx;
    grad(1, i + 2) += g * dk_dby;
  }
  return cost;
}

}  // namespace henav::plan
