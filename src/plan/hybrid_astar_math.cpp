// OBVP heuristic, quartic roots and the edge-cost rule of the hybrid A* (see
// include/henav/plan/detail/hybrid_astar_math.hpp).
#include <algorithm>
#include <cmath>
#include <limits>

#include "henav/plan/detail/hybrid_astar_math.hpp"

namespace henav::plan::detail {
namespace {

// Real roots of x^2 + b x + c = 0 appended to out[n..].
int quadratic_roots(double b, double c, double* out) {
  const double disc = b * b - 4.0 * c;
  if (disc < 0.0) return 0;
  const double s = std::sqrt(disc);
  out[0] = 0.5 * (-b + s);
  out[1] = 0.5 * (-b - s);
  return 2;
}

double polish(double x, double p, double q, double r) {
  // Two Newton steps on the quartic; the factorisation loses a few digits near double roots.
  for (int i = 0; i < 2; ++i) {
    const double f = ((x * x + p) * x + q) * x + r;
    const double df = (4.0 * x * x + 2.0 * p) * x + q;
    if (std::abs(df) < 1e-300) break;
    const double nx = x - f / df;
    if (!std::isfinite(nx)) break;
    x = nx;
  }
  return x;
}

}  // namespace

int solve_depressed_quartic(double p, double q, double r, double roots[4]) {
  if (!(std::isfinite(p) && std::isfinite(q) && std::isfinite(r))) return 0;
  const double scale = 1.0 + std::abs(p) + std::abs(r);
  int n = 0;
  if (std::abs(q) < 1e-14 * scale) {
    // Biquadratic: y = x^2.
    double y[2];
    const int ny = quadratic_roots(p, r, y);
    for (int i = 0; i < ny; ++i) {
      if (y[i] < 0.0) continue;
      const double s = std::sqrt(y[i]);
      roots[n++] = s;
      roots[n++] = -s;
    }
    return n;
  }
  // Resolvent 8m^3 + 8p m^2 + (2p^2 - 8r) m - q^2 = 0 has a root m > 0 (g(0) = -q^2 < 0).
  // Newton's method kept inside a bracket [lo, hi] with g(lo) < 0 <= g(hi), bisecting where a
  // step would leave it (the search's hot path: plain bisection took ~60 halvings per solve).
  const double c1 = 2.0 * p * p - 8.0 * r;
  auto g = [&](double m) { return ((8.0 * m + 8.0 * p) * m + c1) * m - q * q; };
  auto dg = [&](double m) { return (24.0 * m + 16.0 * p) * m + c1; };
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 400 && g(hi) < 0.0; ++i) hi *= 2.0;
  double m = hi;
  for (int i = 0; i < 200; ++i) {
    const double gm = g(m);
    if (gm == 0.0) break;
    (gm < 0.0 ? lo : hi) = m;
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;  // the bracket is two neighbouring doubles
    const double d = dg(m);
    double next = d > 0.0 ? m - gm / d : mid;
    if (!(next > lo && next < hi)) next = mid;
    const bool converged = std::abs(next - m) <= 4.0 * std::numeric_limits<double>::epsilon() * m;
    m = next;
    if (converged) break;
  }
  if (!(m > 0.0)) return 0;
  const double s = std::sqrt(2.0 * m);
  const double a = 0.5 * p + m;
  const double b = q / (2.0 * s);
  double x[2];
  int k = quadratic_roots(-s, a + b, x);
  for (int i = 0; i < k; ++i) roots[n++] = polish(x[i], p, q, r);
  k = quadratic_roots(s, a - b, x);
  for (int i = 0; i < k; ++i) roots[n++] = polish(x[i], p, q, r);
  return n;
}

ObvpCost obvp_cost(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0, const Eigen::Vector3d& p1,
                   const Eigen::Vector3d& v1, double rho, double max_vel) {
  const Eigen::Vector3d dp = p1 - p0;
  const double c1 = -36.0 * dp.squaredNorm();
  const double c2 = 24.0 * (v0 + v1).dot(dp);
  const double c3 = -4.0 * (v0.squaredNorm() + v0.dot(v1) + v1.squaredNorm());
  auto cost = [&](double T) { return -c1 / (3.0 * T * T * T) - c2 / (2.0 * T * T) - c3 / T + rho * T; };

  const double t_bar = dp.lpNorm<Eigen::Infinity>() / (0.5 * max_vel);
  ObvpCost best{std::numeric_limits<double>::infinity(), t_bar};
  double roots[4];
  const int n = solve_depressed_quartic(c3 / rho, c2 / rho, c1 / rho, roots);
  for (int i = 0; i < n; ++i) {
    const double T = roots[i];
    if (!(T > 0.0) || T < t_bar) continue;
    const double J = cost(T);
    if (J < best.cost) best = {J, T};
  }
  if (t_bar > 0.0) {
    const double J = cost(t_bar);
    if (J < best.cost) best = {J, t_bar};
  }
  if (!std::isfinite(best.cost)) {
    // Same position and no admissible root (e.g. dp = 0): only the velocity change remains.
    const double T = std::max(t_bar, 1e-3);
    best = {std::max(0.0, cost(T)), T};
    if (dp.squaredNorm() == 0.0 && (v1 - v0).squaredNorm() == 0.0) best = {0.0, 0.0};
  }
  return best;
}

EdgeCost edge_cost(const HybridAStarParams& params, double g_parent, double penalty_parent, Mode parent_mode,
                   Mode child_mode, double child_height, double effort, double duration) {
  EdgeCost out;
  const double base = effort + params.w_time * duration;
  if (params.tabv_compat) {
    double pen = 0.0;
    if (child_mode == Mode::Aerial && child_height >= params.ground_judge)
      pen = params.tabv_flying_cost * child_height / params.tabv_barrier_max + params.tabv_flying_cost_base;
    out.penalty = pen;
    out.g = g_parent - penalty_parent + base + pen;
    return out;
  }
  const EnergyModel& e = params.energy;
  // A take-off or landing primitive is flown: it is aerial when either end is.
  const Mode seg_mode = (parent_mode == Mode::Aerial || child_mode == Mode::Aerial) ? Mode::Aerial : Mode::Ground;
  const double energy_j = e.segment_energy(seg_mode, duration) + e.switch_energy(parent_mode, child_mode);
  out.g = g_parent + base + params.w_energy * energy_j / e.drive_power_w;
  return out;
}

}  // namespace henav::plan::detail
