#include "henav/plan/costs/curvature.hpp"

#include <algorithm>
#include <cmath>

namespace henav::plan {

namespace {

// Smoothstep weight of a segment of length l: 0 below l0, 1 above 2 l0, C1 in between; *dw = dw/dl.
double fade(double l, double l0, double* dw) {
  const double u = (l - l0) / l0;
  if (u <= 0.0) {
    *dw = 0.0;
    return 0.0;
  }
  if (u >= 1.0) {
    *dw = 0.0;
    return 1.0;
  }
  *dw = 6.0 * u * (1.0 - u) / l0;
  return u * u * (3.0 - 2.0 * u);
}

}  // namespace

double CurvatureCost::accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) {
  const CostContext& ctx = context();
  const Eigen::Index n = q.cols();
  // Near rest the turn angle of two short segments is noise (a rest-to-rest fit leaves its
  // end points ~1e-4 m apart) and phi / |a| explodes; such runs fade out.
  const double l0 = std::max(kRestSpeedFraction * ctx.max_vel * ctx.dt, 1e-9);
  double cost = 0.0;
  for (Eigen::Index i = 0; i + 2 < n; ++i) {
    if (!ctx.is_ground(i) || !ctx.is_ground(i + 1) || !ctx.is_ground(i + 2)) continue;
    const double ax = q(0, i + 1) - q(0, i), ay = q(1, i + 1) - q(1, i);
    const double bx = q(0, i + 2) - q(0, i + 1), by = q(1, i + 2) - q(1, i + 1);
    const double len_a = std::hypot(ax, ay);
    const double len_b = std::hypot(bx, by);
    double dwa = 0.0, dwb = 0.0;
    const double wa = fade(len_a, l0, &dwa), wb = fade(len_b, l0, &dwb);
    if (wa <= 0.0 || wb <= 0.0) continue;
    const double cr = ax * by - ay * bx;  // a x b (z)
    const double dt = ax * bx + ay * by;  // a . b
    const double theta = std::atan2(cr, dt);
    const double phi = std::fabs(theta);
    const double kappa = phi / len_a;
    if (kappa <= kappa_max_) continue;
    const double e = kappa - kappa_max_;
    const double w = wa * wb;
    cost += w * e * e;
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
    // d(w e^2) = w 2 e dkappa + e^2 (dw/d|a| a/|a| + dw/d|b| b/|b|).
    const double g = scale * 2.0 * e * w;
    const double ga = scale * e * e * dwa * wb / len_a, gb = scale * e * e * wa * dwb / len_b;
    const double dax = g * dk_dax + ga * ax, day = g * dk_day + ga * ay;
    const double dbx = g * dk_dbx + gb * bx, dby = g * dk_dby + gb * by;
    // a = Q1 - Q0, b = Q2 - Q1.
    grad(0, i) -= dax;
    grad(1, i) -= day;
    grad(0, i + 1) += dax - dbx;
    grad(1, i + 1) += day - dby;
    grad(0, i + 2) += dbx;
    grad(1, i + 2) += dby;
  }
  return cost;
}

}  // namespace henav::plan
