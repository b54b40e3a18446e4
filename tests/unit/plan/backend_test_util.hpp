#pragma once
// Helpers for the henav::plan back-end tests: seeds, random control points, finite-difference
// gradients and small occupancy maps built from boxes or from a simulated World.
#include "test_seed.hpp"
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <random>

#include <Eigen/Core>

#include "henav/map/local_map.hpp"
#include "henav/plan/cost_term.hpp"
#include "henav/sim/world.hpp"
#include "plan_scene.hpp"

namespace henav::plan::test {

// Seed from HENAV_TEST_SEED (tests print it on failure), default 12345.
inline std::uint32_t test_seed() {
  return static_cast<std::uint32_t>(henav_test::seed_from_env(12345u));
}

// A wiggly 3 x n polyline along +x with random offsets of +-jitter.
inline Eigen::MatrixXd random_control_points(std::mt19937& rng, int n, double spacing = 0.4, double jitter = 0.3) {
  std::uniform_real_distribution<double> u(-jitter, jitter);
  Eigen::MatrixXd q(3, n);
  for (int i = 0; i < n; ++i) q.col(i) = Eigen::Vector3d(spacing * i + u(rng), u(rng), 1.0 + u(rng));
  return q;
}

// Cost of a term at q (weighted), gradient discarded.
inline double term_cost(CostTerm& term, const Eigen::MatrixXd& q) {
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(q.rows(), q.cols());
  return term.evaluate(q, g);
}

// Worst relative error between the analytic gradient and central differences, over entries with
// a gradient magnitude above `floor` (absolute error used below it, relative to `floor`).
inline double fd_gradient_error(CostTerm& term, const Eigen::MatrixXd& q, double h = 1e-6, double floor = 1e-3) {
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(q.rows(), q.cols());
  term.evaluate(q, g);
  double worst = 0.0;
  for (Eigen::Index c = 0; c < q.cols(); ++c)
    for (Eigen::Index r = 0; r < q.rows(); ++r) {
      Eigen::MatrixXd qp = q, qm = q;
      qp(r, c) += h;
      qm(r, c) -= h;
      const double fd = (term_cost(term, qp) - term_cost(term, qm)) / (2.0 * h);
      const double err = std::fabs(fd - g(r, c)) / std::max(std::fabs(fd), floor);
      worst = std::max(worst, err);
    }
  return worst;
}

// Map options for tests: a window of `size` centred on `centre`, floor at 0, ceiling 2.5.
inline map::LocalMapOptions test_map_options(const Eigen::Vector3d& size = Eigen::Vector3d(12.8, 12.8, 3.2)) {
  map::LocalMapOptions o;
  o.size = size;
  return o;
}

// Marks every cell of the window Free, then the cells whose centre lies in [lo, hi] Occupied.
inline void fill_free(map::LocalMap& m) {
  const Aabb b = m.bounds();
  const double r = m.resolution();
  for (double z = b.min.z() + 0.5 * r; z < b.max.z(); z += r)
    for (double y = b.min.y() + 0.5 * r; y < b.max.y(); y += r)
      for (double x = b.min.x() + 0.5 * r; x < b.max.x(); x += r) m.set_cell({x, y, z}, map::CellState::Free);
}
inline void add_box(map::LocalMap& m, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const double r = m.resolution();
  for (double z = lo.z() + 0.5 * r; z < hi.z(); z += r)
    for (double y = lo.y() + 0.5 * r; y < hi.y(); y += r)
      for (double x = lo.x() + 0.5 * r; x < hi.x(); x += r) m.set_cell({x, y, z}, map::CellState::Occupied);
}

// The true world into a LocalMap window: the shared rule of plan_scene.hpp.
inline void load_world(map::LocalMap& m, const sim::World& world) { fill_local_map_from_world(m, world); }

}  // namespace henav::plan::test
