// Preprocess benchmarks: voxelization (reference vs fast), the VFE MLP and the BEV projection, on a
// synthetic cloud of ~120 k points (about half inside the SemanticKITTI volume, as in
// perf-baselines §2e). Buffers prepared once; inputs not rotated.
#include <benchmark/benchmark.h>

#include <random>

#include "bench_sparse_util.hpp"
#include "henav/ssc/ops/bev_projection.hpp"
#include "henav/ssc/ops/vfe.hpp"

using namespace henav::ssc;

namespace {

std::vector<float> synthetic_cloud() {
  const auto coords = bench::scene_coords(0.02, 11);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 0.2f), r(0.0f, 1.0f), far(-60.0f, 60.0f);
  std::vector<float> pts;
  for (std::size_t i = 0; i < 60000; ++i) {
    const Coord& c = coords[(i * 7919) % coords.size()];
    pts.insert(pts.end(), {0.2f * c.x + u(rng), -25.6f + 0.2f * c.y + u(rng), -2.0f + 0.2f * c.z + u(rng), r(rng)});
  }
  for (int i = 0; i < 60000; ++i) pts.insert(pts.end(), {far(rng) - 60.0f, far(rng), far(rng) * 0.1f, r(rng)});
  return pts;
}

void BM_Voxelize(benchmark::State& state) {
  const auto pts = synthetic_cloud();
  Voxelizer v{VoxelizeParams{}};
  Context ctx;
  ctx.force_reference = state.range(0) != 0;
  v.prepare(ctx, pts.size() / 4);
  for (auto _ : state) benchmark::DoNotOptimize(v.run(pts.data(), pts.size() / 4).kept.data());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(pts.size() / 4));
  state.counters["kept"] = static_cast<double>(v.result().kept.size());
  state.counters["M1"] = static_cast<double>(v.result().scales[1].voxels.size());
  state.SetLabel(ctx.force_reference ? "sort (reference)" : ctx.isa() == Isa::Avx512 ? "one division, bitmap (avx512)" : "one division, bitmap");
}
BENCHMARK(BM_Voxelize)->ArgNames({"ref"})->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_VoxelFeatureEncoder(benchmark::State& state) {
  const auto pts = synthetic_cloud();
  Voxelizer v{VoxelizeParams{}};
  const Voxelization& vox = v.run(pts.data(), pts.size() / 4);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.3f, 0.3f);
  std::vector<std::vector<float>> store;
  auto lin = [&](int out, int in) {
    store.emplace_back(static_cast<std::size_t>(out * in));
    for (float& x : store.back()) x = u(rng);
    const float* w = store.back().data();
    store.emplace_back(static_cast<std::size_t>(out));
    for (float& x : store.back()) x = u(rng);
    return LinearView{w, store.back().data()};
  };
  store.reserve(16);
  VfeWeights w;
  w.linear[0] = lin(16, 10);
  w.weight_linear[0] = lin(16, 6);
  w.linear[1] = lin(16, 10);
  w.weight_linear[1] = lin(16, 6);
  w.mean_proj = lin(32, 6);
  w.proj = lin(32, 64);
  w.fusion = lin(32, 32);
  VoxelFeatureEncoder enc(w);
  Context ctx;
  ctx.force_reference = state.range(0) != 0;
  enc.prepare(ctx, vox.kept.size());
  std::vector<float> out(vox.scales[1].voxels.size() * 32);
  for (auto _ : state) {
    enc.run(pts.data(), vox, v.params(), out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(vox.kept.size()));
  state.SetLabel(ctx.force_reference ? "reference loops" : ctx.isa() == Isa::Avx512 ? "chunked (avx512 linears)" : "chunked (eigen)");
}
BENCHMARK(BM_VoxelFeatureEncoder)->ArgNames({"ref"})->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_BevProjection(benchmark::State& state) {
  const int c = static_cast<int>(state.range(0));
  const auto cs = bench::scene(0.04);
  std::vector<float> f(static_cast<std::size_t>(cs->size()) * c, 0.5f);
  BevProjection bev(BevProjectionParams{c});
  Context ctx;
  ctx.force_reference = state.range(1) != 0;
  bev.prepare(ctx, cs);
  std::vector<float> out(bev.output_size());
  bev.bind(f.data(), out.data());
  for (auto _ : state) {
    bev.run();
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * cs->size());
  state.SetLabel(ctx.force_reference ? "reference" : "grouped columns");
}
BENCHMARK(BM_BevProjection)->ArgNames({"C", "ref"})->Args({32, 0})->Args({32, 1})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
