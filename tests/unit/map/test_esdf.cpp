// Esdf: the exact Felzenszwalb-Huttenlocher transform against brute force on seeded random
// grids, the signed convention, building from an OccupancyQuery, and the trilinear distance
// gradient against finite differences.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "henav/core/error.hpp"
#include "henav/map/esdf.hpp"
#include "henav/map/local_map.hpp"
#include "map_test_util.hpp"

namespace henav::map {
namespace {

using V3 = Eigen::Vector3d;

// Brute-force signed distance of cell (i, j, k) with the Esdf's convention.
double brute_signed(const std::vector<std::uint8_t>& occ, const Eigen::Vector3i& n, double res, int i, int j, int k,
                    double cap) {
  const auto at = [&](int x, int y, int z) { return occ[(static_cast<std::size_t>(z) * n.y() + y) * n.x() + x] != 0; };
  const bool self = at(i, j, k);
  double best = std::numeric_limits<double>::infinity();
  for (int z = 0; z < n.z(); ++z)
    for (int y = 0; y < n.y(); ++y)
      for (int x = 0; x < n.x(); ++x) {
        if (at(x, y, z) == self) continue;  // looking for the other kind
        const double d2 = double(x - i) * (x - i) + double(y - j) * (y - j) + double(z - k) * (z - k);
        best = std::min(best, d2);
      }
  if (!std::isfinite(best)) return self ? -cap : cap;
  const double d = std::sqrt(best) * res;
  return self ? -(d - res) : d;
}

TEST(Esdf, OneDimensionalTransformMatchesBruteForce) {
  std::mt19937 rng(map::test::test_seed());
  SCOPED_TRACE(map::test::test_seed());
  std::uniform_int_distribution<int> len(1, 40);
  std::uniform_real_distribution<double> val(0.0, 50.0), coin(0.0, 1.0);
  for (int trial = 0; trial < 300; ++trial) {
    const int n = len(rng);
    std::vector<double> f(static_cast<std::size_t>(n)), d(static_cast<std::size_t>(n)), z(static_cast<std::size_t>(n) + 1);
    std::vector<int> v(static_cast<std::size_t>(n));
    const double p_site = coin(rng);
    for (double& x : f) x = coin(rng) < p_site ? std::floor(val(rng)) : kEdtInfinity;
    squared_distance_transform_1d(f.data(), n, d.data(), v.data(), z.data());
    for (int q = 0; q < n; ++q) {
      double best = kEdtInfinity;
      for (int p = 0; p < n; ++p)
        if (f[static_cast<std::size_t>(p)] < kEdtInfinity) best = std::min(best, double(q - p) * (q - p) + f[static_cast<std::size_t>(p)]);
      ASSERT_DOUBLE_EQ(d[static_cast<std::size_t>(q)], best) << "n " << n << " q " << q << " trial " << trial;
    }
  }
}

TEST(Esdf, ThreeDimensionalTransformMatchesBruteForceOnRandomGrids) {
  const std::uint32_t seed = map::test::test_seed();
  SCOPED_TRACE(seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> dim(1, 14);
  std::uniform_real_distribution<double> coin(0.0, 1.0);
  Esdf esdf;
  int compared = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Eigen::Vector3i n(dim(rng), dim(rng), dim(rng));
    const double density = trial % 4 == 0 ? 0.01 : coin(rng) * 0.5;
    std::vector<std::uint8_t> occ(static_cast<std::size_t>(n.prod()));
    for (auto& o : occ) o = coin(rng) < density ? 1 : 0;
    if (trial == 1) std::fill(occ.begin(), occ.end(), 0);  // no obstacle at all
    if (trial == 2) std::fill(occ.begin(), occ.end(), 1);  // no free cell
    const double res = trial % 2 == 0 ? 0.1 : 0.25;
    ASSERT_TRUE(esdf.build_from_grid(occ, n, res, V3(-1.0, 2.0, 0.5)).is_ok());
    ASSERT_EQ(esdf.dims(), n);
    const double cap = esdf.options().max_distance;
    for (int k = 0; k < n.z(); ++k)
      for (int j = 0; j < n.y(); ++j)
        for (int i = 0; i < n.x(); ++i) {
          const double want = brute_signed(occ, n, res, i, j, k, cap);
          // float storage: relative 1e-6
          ASSERT_NEAR(esdf.cell_distance(i, j, k), want, 1e-6 * std::max(1.0, std::abs(want)))
              << "trial " << trial << " dims " << n.transpose() << " cell " << i << " " << j << " " << k;
          ++compared;
        }
  }
  EXPECT_GT(compared, 10000);
}

TEST(Esdf, SignedConventionOnASlab) {
  // 1 x 1 x 20 column, obstacle cells z = 8..12: free cells get the distance between centres,
  // obstacle cells 0 on the surface layer and -res per layer deeper.
  std::vector<std::uint8_t> occ(20, 0);
  for (int z = 8; z <= 12; ++z) occ[static_cast<std::size_t>(z)] = 1;
  Esdf esdf;
  ASSERT_TRUE(esdf.build_from_grid(occ, Eigen::Vector3i(1, 1, 20), 0.1, V3::Zero()).is_ok());
  EXPECT_NEAR(esdf.cell_distance(0, 0, 7), 0.1, 1e-6);
  EXPECT_NEAR(esdf.cell_distance(0, 0, 0), 0.8, 1e-6);
  EXPECT_NEAR(esdf.cell_distance(0, 0, 13), 0.1, 1e-6);
  EXPECT_NEAR(esdf.cell_distance(0, 0, 8), 0.0, 1e-6);
  EXPECT_NEAR(esdf.cell_distance(0, 0, 9), -0.1, 1e-6);
  EXPECT_NEAR(esdf.cell_distance(0, 0, 10), -0.2, 1e-6);
  // Trilinear between centres 0 (z = 0.05) and 1 (z = 0.15) along z: linear.
  EXPECT_NEAR(esdf.distance(V3(0.05, 0.05, 0.1)), 0.75, 1e-6);
  Eigen::Vector3d g;
  esdf.distance_and_gradient(V3(0.05, 0.05, 0.42), &g);
  EXPECT_NEAR(g.z(), -1.0, 1e-5);
  EXPECT_NEAR(g.x(), 0.0, 1e-12);  // clamped axis (one cell wide)
}

// Minimal OccupancyQuery: a set of occupied cells, LocalMap-aligned, 1-cell cube inflation,
// everything inside [-5, 5]^3 known free otherwise.
class CellSetMap final : public OccupancyQuery {
 public:
  explicit CellSetMap(std::vector<Eigen::Vector3i> cells) : cells_(std::move(cells)) {}
  double resolution() const override { return 0.1; }
  Aabb bounds() const override { return Aabb{V3(-5, -5, -5), V3(5, 5, 5)}; }
  CellState state(const V3& p, Predictions = Predictions::Include) const override {
    if (!bounds().contains(p)) return CellState::Unknown;
    const Eigen::Vector3i c = cell(p);
    for (const auto& o : cells_)
      if (o == c) return CellState::Occupied;
    return CellState::Free;
  }
  bool is_occupied_inflated(const V3& p, Predictions = Predictions::Include) const override {
    const Eigen::Vector3i c = cell(p);
    for (const auto& o : cells_)
      if ((o - c).cwiseAbs().maxCoeff() <= 1) return true;
    return false;
  }
  bool ray_blocked(const V3&, const V3&, bool, Predictions, V3*) const override { return false; }

 private:
  static Eigen::Vector3i cell(const V3& p) {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() / 0.1)), static_cast<int>(std::floor(p.y() / 0.1)),
                           static_cast<int>(std::floor(p.z() / 0.1)));
  }
  std::vector<Eigen::Vector3i> cells_;
};

TEST(Esdf, BuildsFromAnOccupancyQueryWithRawOrInflatedObstacles) {
  const CellSetMap m({Eigen::Vector3i(3, 0, 2), Eigen::Vector3i(-4, 5, 1)});
  EsdfOptions raw_opt;
  raw_opt.use_inflated = false;
  Esdf raw(raw_opt), infl;
  EsdfBuildStats st;
  // Region snapped outward to whole cells: [-1.0, 1.0] x [-0.8, 0.8] x [0, 0.5].
  ASSERT_TRUE(raw.build(m, Aabb{V3(-0.95, -0.75, 0.0), V3(0.95, 0.8, 0.45)}, &st).is_ok());
  ASSERT_TRUE(infl.build(m, Aabb{V3(-0.95, -0.75, 0.0), V3(0.95, 0.8, 0.45)}).is_ok());
  EXPECT_EQ(raw.dims(), Eigen::Vector3i(20, 16, 5));
  EXPECT_EQ(st.cells, 20u * 16u * 5u);
  EXPECT_EQ(st.obstacle_cells, 2u);
  EXPECT_NEAR(raw.bounds().min.x(), -1.0, 1e-12);
  EXPECT_NEAR(raw.bounds().max.z(), 0.5, 1e-12);
  // Raw: the cell (3, 0, 2) centre (0.35, 0.05, 0.25) is at 0; a point 0.5 m away along x.
  EXPECT_NEAR(raw.distance(V3(0.35, 0.05, 0.25)), 0.0, 1e-6);
  EXPECT_NEAR(raw.distance(V3(-0.15, 0.05, 0.25)), 0.5, 1e-6);
  // Inflated by one cell: 0.1 closer along an axis.
  EXPECT_NEAR(infl.distance(V3(-0.15, 0.05, 0.25)), 0.4, 1e-6);
  EXPECT_LT(infl.distance(V3(0.35, 0.05, 0.25)), 0.0);
}

TEST(Esdf, BadRegionsAreStatusesNotExceptions) {
  const CellSetMap m({});
  Esdf e;
  EXPECT_FALSE(e.build(m, Aabb{V3(0, 0, 0), V3(0, 1, 1)}).is_ok());
  EXPECT_TRUE(e.empty());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(e.build(m, Aabb{V3(nan, 0, 0), V3(1, 1, 1)}).is_ok());
  EsdfOptions small;
  small.max_cells = 100;
  Esdf s(small);
  EXPECT_FALSE(s.build(m, Aabb{V3(0, 0, 0), V3(1, 1, 1)}).is_ok());
  EXPECT_DOUBLE_EQ(s.distance(V3(0.5, 0.5, 0.5)), 0.0);  // empty field
  EsdfOptions bad;
  bad.max_distance = -1.0;
  EXPECT_FALSE(bad.validate().is_ok());
  EXPECT_THROW(Esdf{bad}, Error);
  // A box with no obstacle: +max_distance everywhere.
  ASSERT_TRUE(e.build(m, Aabb{V3(0, 0, 0), V3(1, 1, 1)}).is_ok());
  EXPECT_DOUBLE_EQ(e.distance(V3(0.5, 0.5, 0.5)), e.options().max_distance);
}

TEST(Esdf, TrilinearGradientMatchesFiniteDifferences) {
  const std::uint32_t seed = map::test::test_seed();
  SCOPED_TRACE(seed);
  std::mt19937 rng(seed + 7);
  std::uniform_real_distribution<double> coin(0.0, 1.0);
  const Eigen::Vector3i n(16, 12, 9);
  std::vector<std::uint8_t> occ(static_cast<std::size_t>(n.prod()));
  for (auto& o : occ) o = coin(rng) < 0.05 ? 1 : 0;
  Esdf esdf;
  const double res = 0.1;
  const V3 origin(0.3, -0.7, 0.0);
  ASSERT_TRUE(esdf.build_from_grid(occ, n, res, origin).is_ok());
  std::uniform_real_distribution<double> ux(0.0, 1.0);
  int checked = 0;
  for (int trial = 0; trial < 500; ++trial) {
    // A point strictly inside the box of cell centres and at least 1e-3 cells from a centre
    // plane (the trilinear gradient jumps there).
    V3 u;
    for (int a = 0; a < 3; ++a) u[a] = 0.5 + ux(rng) * (n[a] - 1);
    bool near_plane = false;
    for (int a = 0; a < 3; ++a) {
      const double fr = u[a] - 0.5 - std::floor(u[a] - 0.5);
      near_plane |= fr < 1e-3 || fr > 1.0 - 1e-3;
    }
    if (near_plane) continue;
    const V3 p = origin + u * res;
    Eigen::Vector3d g;
    const double d = esdf.distance_and_gradient(p, &g);
    EXPECT_NEAR(d, esdf.distance(p), 1e-12);
    const double h = 1e-6;
    for (int a = 0; a < 3; ++a) {
      V3 pp = p, pm = p;
      pp[a] += h;
      pm[a] -= h;
      const double fd = (esdf.distance(pp) - esdf.distance(pm)) / (2.0 * h);
      ASSERT_NEAR(g[a], fd, 1e-5 * std::max(1.0, std::abs(fd))) << "axis " << a << " at " << p.transpose();
    }
    ++checked;
  }
  EXPECT_GT(checked, 400);
  // At cell centres the interpolation returns the stored value.
  EXPECT_NEAR(esdf.distance(origin + V3(3.5, 4.5, 2.5) * res), esdf.cell_distance(3, 4, 2), 1e-6);
}

TEST(Esdf, RebuildReusesTheObjectAndFollowsTheMap) {
  LocalMapOptions o = map::test::small_options();
  LocalMap lm(o, V3(0, 0, 0.8));
  Esdf esdf;
  const Aabb box{V3(-1.0, -1.0, 0.0), V3(1.0, 1.0, 1.0)};
  ASSERT_TRUE(esdf.build(lm, box).is_ok());
  const double before = esdf.distance(V3(0.05, 0.05, 0.55));
  ASSERT_TRUE(lm.set_cell(V3(0.55, 0.05, 0.55), CellState::Occupied));
  ASSERT_TRUE(esdf.build(lm, box).is_ok());
  const double after = esdf.distance(V3(0.05, 0.05, 0.55));
  EXPECT_GT(before, 0.5);
  EXPECT_NEAR(after, 0.4, 1e-6);  // inflated by one cell
}

}  // namespace
}  // namespace henav::map
