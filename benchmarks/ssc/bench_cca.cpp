// Criss-cross attention on LBSCNet's six CCA shapes (lbscnet-spec 3), per variant and thread
// count, blocked input and output in an Arena. The CCA/speedup benchmarks time the reference
// once and the fused variant per iteration on the same input in the same run, and report
// ref_ms and speedup = reference time / fused time.
// Counters: GFLOPS = 2 * nominal MACs (projections + energies + aggregation) / time.
#include <benchmark/benchmark.h>

#include <chrono>
#include <random>
#include <string>

#include "henav/ssc/arena.hpp"
#include "henav/ssc/ops/criss_cross_attention.hpp"
#include "unit/ssc/shape_tables.hpp"

namespace {

using namespace henav::ssc;

struct CcaBenchCase {
  const char* name;
  int c, h, w;
};

// clang-format off
const CcaBenchCase kCases[] = {
  {"com_cca1_c256_128x128", 256, 128, 128},
  {"com_cca2_c256_64x64",   256,  64,  64},
  {"com_cca3_c256_32x32",   256,  32,  32},
  {"fusion0_c128_128x128",  128, 128, 128},
  {"fusion1_c256_64x64",    256,  64,  64},
  {"fusion2_c512_32x32",    512,  32,  32},
};
// clang-format on

CrissCrossAttention make_op(int c, std::mt19937& rng) {
  using henav::ssc::testing::random_vector;
  const std::size_t cc = static_cast<std::size_t>(c) * c;
  const float s = 1.0f / static_cast<float>(c);
  CrissCrossAttentionWeights w;
  w.query_weight = random_vector(cc, rng, -s, s);
  w.key_weight = random_vector(cc, rng, -s, s);
  w.value_weight = random_vector(cc, rng, -s, s);
  w.query_bias = random_vector(static_cast<std::size_t>(c), rng, -0.1f, 0.1f);
  w.key_bias = w.query_bias;
  w.value_bias = w.query_bias;
  w.gamma = 0.5f;
  return CrissCrossAttention::create({c}, std::move(w));
}

void run_cca(benchmark::State& state, CcaBenchCase c, Isa isa, int threads, bool with_ref) {
  std::mt19937 rng(1);
  CrissCrossAttention op = make_op(c.c, rng);
  const Shape s{1, c.c, 1, c.h, c.w};
  const Layout l = Layout::Nc16hw;
  ArenaPlan plan;
  const auto bi = plan.add_tensor("x", l, s), bo = plan.add_tensor("y", l, s);
  Arena arena;
  arena.prepare(plan);
  const TensorView x = arena.tensor(bi, l, s), y = arena.tensor(bo, l, s);
  henav::ssc::testing::fill_random(x, rng);
  double ref_ms = 0;
  if (with_ref) {
    Context rctx;
    rctx.force_reference = true;
    op.prepare(rctx, x, y);
    const auto t0 = std::chrono::steady_clock::now();
    op.run();
    ref_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  Context ctx;
  ctx.threads = threads;
  ctx.max_isa = isa;
  op.prepare(ctx, x, y);
  op.run();  // warm-up
  double total_ms = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    op.run();
    benchmark::ClobberMemory();
    total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  const double gflop = 2.0 * static_cast<double>(op.macs(s)) * 1e-9;
  state.counters["GFLOPS"] = benchmark::Counter(gflop, benchmark::Counter::kIsIterationInvariantRate);
  if (with_ref && state.iterations() > 0) {
    const double fused_ms = total_ms / static_cast<double>(state.iterations());
    state.counters["ref_ms"] = ref_ms;
    state.counters["speedup"] = ref_ms / fused_ms;
  }
  state.SetLabel(std::string(op.variant()) + " t" + std::to_string(threads));
}

const bool registered = [] {
  for (const auto& c : kCases)
    for (Isa isa : {Isa::Avx512, Isa::Avx2}) {
      if (detect_isa() < isa) continue;
      for (int t : {1, 2}) {
        const std::string name =
            std::string("CCA/") + c.name + "/" + std::string(to_string(isa)) + "/t" + std::to_string(t);
        benchmark::RegisterBenchmark(name.c_str(), run_cca, c, isa, t, false)
            ->UseRealTime()->Unit(benchmark::kMillisecond);
      }
    }
  // Reference vs best fused variant, one thread, in one process: the speedup counter.
  for (const auto& c : kCases) {
    const std::string n(c.name);
    if (n != "com_cca3_c256_32x32" && n != "fusion2_c512_32x32") continue;
    benchmark::RegisterBenchmark(("CCA/speedup/" + n + "/t1").c_str(), run_cca, c, detect_isa(), 1, true)
        ->UseRealTime()->Unit(benchmark::kMillisecond);
  }
  return true;
}();

}  // namespace
