// Conv2d on LBSCNet's BEV U-Net shapes (tests/unit/ssc/shape_tables.hpp), per variant and
// thread count. Buffers live in an Arena prepared (and so faulted in) before timing; the same
// input and output are reused every iteration (warm caches for the small shapes).
// Counters: GFLOPS = 2 * nominal MACs / time; pct_peak against 222 GFLOP/s per core.
#include <benchmark/benchmark.h>

#include <random>
#include <string>

#include "henav/ssc/arena.hpp"
#include "henav/ssc/ops/conv2d.hpp"
#include "unit/ssc/shape_tables.hpp"

namespace {

using namespace henav::ssc;

constexpr double kPeakPerCore = 222.0;

void run_conv2d(benchmark::State& state, henav::ssc::testing::Conv2dCase c, Isa isa, int threads,
                ConvAlgorithm algo = ConvAlgorithm::Auto) {
  std::mt19937 rng(1);
  Conv2dParams p;
  p.in_channels = c.cin;
  p.out_channels = c.cout;
  p.kernel = c.kernel;
  p.padding = c.padding;
  p.dilation = c.dilation;
  p.activation = Activation::leaky_relu(0.01f);
  p.algorithm = algo;
  const std::size_t nw = static_cast<std::size_t>(c.cout) * c.cin * c.kernel * c.kernel;
  Conv2d conv = Conv2d::create(p, henav::ssc::testing::random_vector(nw, rng, -0.05f, 0.05f),
                               henav::ssc::testing::random_vector(static_cast<std::size_t>(c.cout), rng));
  const Shape is{1, c.cin, 1, c.h, c.w};
  const Shape os = conv.output_shape(is);
  const Layout l = isa == Isa::Scalar ? Layout::Nchw : Layout::Nc16hw;
  ArenaPlan plan;
  const auto bi = plan.add_tensor("in", l, is), bo = plan.add_tensor("out", l, os);
  Arena arena;
  arena.prepare(plan);
  const TensorView in = arena.tensor(bi, l, is), out = arena.tensor(bo, l, os);
  henav::ssc::testing::fill_random(in, rng);
  Context ctx;
  ctx.threads = threads;
  ctx.max_isa = isa;
  ctx.force_reference = isa == Isa::Scalar;
  conv.prepare(ctx, in, out);
  conv.run();  // warm-up
  for (auto _ : state) {
    conv.run();
    benchmark::ClobberMemory();
  }
  const double gflop = 2.0 * static_cast<double>(conv.macs(is)) * 1e-9;
  state.counters["GFLOPS"] = benchmark::Counter(gflop, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["pct_peak"] = benchmark::Counter(gflop * 100.0 / (kPeakPerCore * threads),
                                                  benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(std::string(conv.variant()) + " " + to_string(l) + " t" + std::to_string(threads));
}

const bool registered = [] {
  for (const auto& c : henav::ssc::testing::conv2d_cases()) {
    if (!c.real) continue;
    for (Isa isa : {Isa::Avx512, Isa::Avx2}) {
      if (detect_isa() < isa) continue;
      for (int t : {1, 2}) {
        const std::string base = std::string("Conv2d/") + c.name + "/" + std::string(to_string(isa));
        if (c.kernel == 3 && c.dilation == 1) {  // both fast algorithms: Auto picks one of them
          for (ConvAlgorithm a : {ConvAlgorithm::Direct, ConvAlgorithm::Winograd2x2, ConvAlgorithm::Winograd4x4}) {
            const char* an = a == ConvAlgorithm::Direct ? "/direct" : a == ConvAlgorithm::Winograd2x2 ? "/winograd2x2" : "/winograd4x4";
            const std::string name = base + an + "/t" + std::to_string(t);
            benchmark::RegisterBenchmark(name.c_str(), run_conv2d, c, isa, t, a)->UseRealTime()->Unit(benchmark::kMillisecond);
          }
        } else {
          const std::string name = base + "/t" + std::to_string(t);
          benchmark::RegisterBenchmark(name.c_str(), run_conv2d, c, isa, t, ConvAlgorithm::Auto)
              ->UseRealTime()->Unit(benchmark::kMillisecond);
        }
      }
    }
  }
  // The reference on one small real shape, for scale.
  for (const auto& c : henav::ssc::testing::conv2d_cases())
    if (std::string(c.name) == "down4_512to512_16x16")
      benchmark::RegisterBenchmark("Conv2d/down4_512to512_16x16/ref/t1", run_conv2d, c, Isa::Scalar, 1, ConvAlgorithm::Auto)
          ->UseRealTime()->Unit(benchmark::kMillisecond)->Iterations(1);
  return true;
}();

}  // namespace
