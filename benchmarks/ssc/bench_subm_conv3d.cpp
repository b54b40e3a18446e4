// Submanifold conv, rulebook builds and the dense comparison at LBSCNet semantic-branch shapes
// (256 x 256 x 32 grid, surface-like occupancy). Caches are warm: the rulebook is built once
// outside the timed loop (as in the network, where the three convs of an SFE share it) and
// buffers are reused; inputs are not rotated.
#define EIGEN_DONT_PARALLELIZE
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <random>

#include "bench_sparse_util.hpp"
#include "henav/ssc/ops/subm_conv3d.hpp"

using namespace henav::ssc;

namespace {

std::vector<float> random_vec(std::size_t n, unsigned seed, float scale) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-scale, scale);
  std::vector<float> v(n);
  for (float& x : v) x = u(rng);
  return v;
}

// args: channels, threads, occupancy in 0.1 %, reference
void BM_SubmConv3d(benchmark::State& state) {
  const int c = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const double occ = static_cast<double>(state.range(2)) / 1000.0;
  const bool reference = state.range(3) != 0;
  const auto cs = bench::scene(occ);
  SubmConv3dParams p;
  p.in_channels = c;
  p.out_channels = c;
  p.has_bias = true;
  p.activation = SubmActivation::LeakyRelu;
  const auto w = random_vec(static_cast<std::size_t>(c) * 27 * c, 1, 0.05f);
  const auto b = random_vec(static_cast<std::size_t>(c), 2, 0.1f);
  const auto in = random_vec(static_cast<std::size_t>(cs->size()) * c, 3, 1.0f);
  std::vector<float> out(in.size());
  SubmConv3d conv(p, w.data(), b.data());
  Context ctx;
  ctx.threads = threads;
  ctx.force_reference = reference;
  RulebookCache cache;
  conv.prepare(ctx, cache, cs);
  conv.bind(in.data(), out.data());
  for (auto _ : state) {
    conv.run();
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  const double pairs = static_cast<double>(conv.rulebook()->total_pairs());
  state.SetItemsProcessed(state.iterations() * cs->size());
  state.counters["rows"] = static_cast<double>(cs->size());
  state.counters["nbrs"] = pairs / static_cast<double>(cs->size());
  state.counters["FLOPS"] = benchmark::Counter(2.0 * pairs * c * c * static_cast<double>(state.iterations()),
                                               benchmark::Counter::kIsRate);
  state.SetLabel(conv.variant());
}
BENCHMARK(BM_SubmConv3d)
    ->ArgNames({"C", "T", "occ_permille", "ref"})
    ->Args({16, 1, 40, 0})
    ->Args({32, 1, 40, 0})
    ->Args({64, 1, 40, 0})
    ->Args({16, 2, 40, 0})
    ->Args({32, 2, 40, 0})
    ->Args({64, 2, 40, 0})
    ->Args({32, 1, 20, 0})
    ->Args({32, 2, 20, 0})
    ->Args({32, 1, 40, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// args: algorithm, key map, threads, occupancy in 0.1 %
void BM_RulebookBuild(benchmark::State& state) {
  const auto algo = static_cast<RulebookAlgorithm>(state.range(0));
  const auto kind = static_cast<KeyMapKind>(state.range(1));
  const int threads = static_cast<int>(state.range(2));
  const auto cs = bench::scene(static_cast<double>(state.range(3)) / 1000.0, kind);
  std::int64_t pairs = 0;
  for (auto _ : state) {
    const Rulebook rb = build_rulebook(*cs, RulebookGeometry{}, algo, threads);
    pairs = rb.total_pairs();
    benchmark::DoNotOptimize(pairs);
  }
  state.SetItemsProcessed(state.iterations() * cs->size());
  state.counters["rows"] = static_cast<double>(cs->size());
  state.counters["pairs"] = static_cast<double>(pairs);
  state.SetLabel(std::string(algo == RulebookAlgorithm::SymmetricInputCentric ? "symmetric" : "output_centric") +
                 (kind == KeyMapKind::OpenAddressing ? "/open_addressing" : "/std_unordered_map"));
}
BENCHMARK(BM_RulebookBuild)
    ->ArgNames({"algo", "map", "T", "occ_permille"})
    ->Args({0, 1, 1, 40})
    ->Args({1, 1, 1, 40})
    ->Args({0, 0, 1, 40})
    ->Args({1, 0, 1, 40})
    ->Args({0, 1, 2, 40})
    ->Args({1, 1, 2, 40})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Dense comparison: the same 3x3x3 C->C layer over the whole 256 x 256 x 32 grid, NDHWC with a
// one-voxel zero halo, im2col in L2-sized tiles (4 y-lines x 32 z = 128 rows x 27C) + Eigen GEMM.
void BM_DenseConv3dIm2col(benchmark::State& state) {
  const int c = static_cast<int>(state.range(0));
  const int X = 256, Y = 256, Z = 32, XP = X + 2, YP = Y + 2, ZP = Z + 2;
  const int kTileY = 4;
  std::vector<float> in(static_cast<std::size_t>(XP) * YP * ZP * c, 0.0f);
  {
    const auto cs = bench::scene(0.04);
    const auto f = random_vec(static_cast<std::size_t>(cs->size()) * c, 3, 1.0f);
    for (std::int64_t r = 0; r < cs->size(); ++r) {
      const Coord& q = cs->coord(r);
      std::copy(f.begin() + r * c, f.begin() + (r + 1) * c,
                in.begin() + static_cast<long>((((static_cast<std::size_t>(q.x) + 1) * YP + q.y + 1) * ZP + q.z + 1) * c));
    }
  }
  using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const auto wv = random_vec(static_cast<std::size_t>(27) * c * c, 1, 0.05f);  // [27C][C]
  const Eigen::Map<const RowMat> w(wv.data(), 27 * c, c);
  std::vector<float> out(static_cast<std::size_t>(X) * Y * Z * c);
  RowMat col(kTileY * Z, 27 * c);
  for (auto _ : state) {
    for (int x = 0; x < X; ++x)
      for (int y0 = 0; y0 < Y; y0 += kTileY) {
        for (int ty = 0; ty < kTileY; ++ty)
          for (int z = 0; z < Z; ++z) {
            float* dst = col.data() + static_cast<std::size_t>(ty * Z + z) * 27 * c;
            for (int kz = 0; kz < 3; ++kz)
              for (int ky = 0; ky < 3; ++ky)
                for (int kx = 0; kx < 3; ++kx) {
                  const float* src = in.data() + ((static_cast<std::size_t>(x + kx) * YP + y0 + ty + ky) * ZP + z + kz) * c;
                  std::copy(src, src + c, dst + ((kz * 3 + ky) * 3 + kx) * c);
                }
          }
        Eigen::Map<RowMat>(out.data() + ((static_cast<std::size_t>(x) * Y + y0) * Z) * c, kTileY * Z, c).noalias() = col * w;
      }
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * X * Y * Z);
  state.counters["FLOPS"] = benchmark::Counter(2.0 * 27 * c * c * X * Y * Z * static_cast<double>(state.iterations()),
                                               benchmark::Counter::kIsRate);
  state.SetLabel("dense im2col+eigen, 1 thread");
}
BENCHMARK(BM_DenseConv3dIm2col)->ArgNames({"C"})->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

}  // namespace
