// Conv3d (completion-branch ResBlocks) and the binary k7 stride-2 input layer on LBSCNet
// shapes. Same conventions as bench_conv2d.cpp. The binary layer's GFLOPS counts the nominal
// dense MACs (343 per output and channel), so it can exceed peak: it only adds the weights of
// occupied taps.
#include <benchmark/benchmark.h>

#include <random>
#include <string>

#include "henav/ssc/arena.hpp"
#include "henav/ssc/ops/conv3d.hpp"
#include "unit/ssc/shape_tables.hpp"

namespace {

using namespace henav::ssc;

constexpr double kPeakPerCore = 222.0;

void counters(benchmark::State& state, std::int64_t macs, int threads) {
  const double gflop = 2.0 * static_cast<double>(macs) * 1e-9;
  state.counters["GFLOPS"] = benchmark::Counter(gflop, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["pct_peak"] = benchmark::Counter(gflop * 100.0 / (kPeakPerCore * threads),
                                                  benchmark::Counter::kIsIterationInvariantRate);
}

void run_conv3d(benchmark::State& state, henav::ssc::testing::Conv3dCase c, Isa isa, int threads) {
  std::mt19937 rng(1);
  Conv3dParams p;
  p.in_channels = c.cin;
  p.out_channels = c.cout;
  p.kernel = c.kernel;
  p.padding = c.padding;
  p.dilation = c.dilation;
  p.activation = Activation::relu();
  const std::size_t k = static_cast<std::size_t>(c.kernel);
  Conv3d conv = Conv3d::create(p, henav::ssc::testing::random_vector(static_cast<std::size_t>(c.cout) * c.cin * k * k * k, rng, -0.05f, 0.05f),
                               henav::ssc::testing::random_vector(static_cast<std::size_t>(c.cout), rng));
  const Shape is{1, c.cin, c.d, c.h, c.w};
  const Shape os = conv.output_shape(is);
  ArenaPlan plan;
  const auto bi = plan.add_tensor("in", Layout::Nc16dhw, is), bo = plan.add_tensor("out", Layout::Nc16dhw, os);
  Arena arena;
  arena.prepare(plan);
  const TensorView in = arena.tensor(bi, Layout::Nc16dhw, is), out = arena.tensor(bo, Layout::Nc16dhw, os);
  henav::ssc::testing::fill_random(in, rng);
  Context ctx;
  ctx.threads = threads;
  ctx.max_isa = isa;
  conv.prepare(ctx, in, out);
  conv.run();
  for (auto _ : state) {
    conv.run();
    benchmark::ClobberMemory();
  }
  counters(state, conv.macs(is), threads);
  state.SetLabel(std::string(conv.variant()) + " NC16DHW t" + std::to_string(threads));
}

void run_binary(benchmark::State& state, henav::ssc::testing::BinaryConvCase c, int threads) {
  std::mt19937 rng(1);
  Conv3dBinaryInputParams p;
  p.out_channels = c.cout;
  p.kernel = c.kernel;
  p.stride = c.stride;
  p.padding = c.padding;
  const std::size_t taps = static_cast<std::size_t>(c.kernel) * c.kernel * c.kernel;
  Conv3dBinaryInput conv = Conv3dBinaryInput::create(p, henav::ssc::testing::random_vector(c.cout * taps, rng),
                                                     henav::ssc::testing::random_vector(static_cast<std::size_t>(c.cout), rng));
  const Shape is{1, 1, c.d, c.h, c.w};
  const Shape os = conv.output_shape(is);
  ArenaPlan plan;
  const auto bi = plan.add_tensor("in", Layout::Ncdhw, is), bo = plan.add_tensor("out", Layout::Nc16dhw, os);
  const auto bw = plan.add("ws", conv.workspace_bytes(is));
  Arena arena;
  arena.prepare(plan);
  const TensorView in = arena.tensor(bi, Layout::Ncdhw, is), out = arena.tensor(bo, Layout::Nc16dhw, os);
  std::bernoulli_distribution occ(c.occupancy);
  for (std::int64_t i = 0; i < is.numel(); ++i) in.data()[i] = occ(rng) ? 1.0f : 0.0f;
  Context ctx;
  ctx.threads = threads;
  conv.prepare(ctx, in, out, arena.buffer(bw));
  conv.run();
  for (auto _ : state) {
    conv.run();
    benchmark::ClobberMemory();
  }
  counters(state, conv.macs(is), threads);
  state.SetLabel(std::string(conv.variant()) + " occupancy " + std::to_string(c.occupancy) + " t" + std::to_string(threads));
}

const bool registered = [] {
  for (const auto& c : henav::ssc::testing::conv3d_cases()) {
    if (!c.real) continue;
    for (Isa isa : {Isa::Avx512, Isa::Avx2}) {
      if (detect_isa() < isa) continue;
      for (int t : {1, 2}) {
        const std::string name = std::string("Conv3d/") + c.name + "/" + std::string(to_string(isa)) + "/t" + std::to_string(t);
        benchmark::RegisterBenchmark(name.c_str(), run_conv3d, c, isa, t)->UseRealTime()->Unit(benchmark::kMillisecond);
      }
    }
  }
  for (const auto& c : henav::ssc::testing::binary_conv_cases()) {
    if (!c.real) continue;
    for (int t : {1, 2}) {
      const std::string name = std::string("Conv3dBinaryInput/") + c.name + "/t" + std::to_string(t);
      benchmark::RegisterBenchmark(name.c_str(), run_binary, c, t)->UseRealTime()->Unit(benchmark::kMillisecond);
    }
  }
  return true;
}();

}  // namespace
