// Fused outc 1x1 conv + class argmax on LBSCNet's head (128 -> 640 = 20 classes x 32 z at
// 256 x 256, lbscnet-spec 2.4), per variant and thread count; with and without the occupancy
// probability. Baseline in the same binary: the unfused path, the optimised float Conv2d 1x1
// into the 160 MiB logit tensor followed by a plain argmax (labels may differ from the exact
// head on near-ties; it is a time reference only).
// Counters: GMACs = nominal MACs / time.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "henav/ssc/ops/conv2d.hpp"
#include "henav/ssc/ops/head_argmax.hpp"
#include "unit/ssc/shape_tables.hpp"

namespace {

using namespace henav::ssc;
using henav::ssc::testing::DenseBuffer;

struct HeadBenchCase {
  const char* name;
  int cin, classes, depth, h, w;
};

const HeadBenchCase kCases[] = {
  {"outc_128to20x32_256x256", 128, 20, 32, 256, 256},
  {"outc_128to20x32_64x64", 128, 20, 32, 64, 64},
};

std::vector<float> weights(const HeadBenchCase& c, std::mt19937& rng) {
  return henav::ssc::testing::random_vector(static_cast<std::size_t>(c.classes) * c.depth * c.cin, rng, -0.1f, 0.1f);
}

void run_head(benchmark::State& state, HeadBenchCase c, Isa isa, int threads, bool occupancy) {
  std::mt19937 rng(1);
  HeadArgmax head = HeadArgmax::create({c.cin, c.classes, c.depth}, weights(c, rng), {});
  const Shape s{1, c.cin, 1, c.h, c.w};
  DenseBuffer x(Layout::Nc16hw, s);
  henav::ssc::testing::fill_random(x.view, rng);
  const std::size_t cells = static_cast<std::size_t>(c.h) * c.w * c.depth;
  std::vector<std::uint8_t> labels(cells);
  std::vector<float> occ(occupancy ? cells : 0);
  Context ctx;
  ctx.threads = threads;
  ctx.max_isa = isa;
  head.prepare(ctx, x.view, labels.data(), occupancy ? occ.data() : nullptr);
  head.run();
  for (auto _ : state) {
    head.run();
    benchmark::ClobberMemory();
  }
  state.counters["GMACs"] = benchmark::Counter(static_cast<double>(head.macs(s)) * 1e-9,
                                               benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(std::string(head.variant()) + (occupancy ? " +occ" : "") + " t" + std::to_string(threads));
}

void run_unfused(benchmark::State& state, HeadBenchCase c, int threads) {
  std::mt19937 rng(1);
  Conv2dParams p;
  p.in_channels = c.cin;
  p.out_channels = c.classes * c.depth;
  p.kernel = 1;
  p.padding = 0;
  Conv2d conv = Conv2d::create(p, weights(c, rng), {});
  const Shape s{1, c.cin, 1, c.h, c.w}, os{1, c.classes * c.depth, 1, c.h, c.w};
  DenseBuffer x(Layout::Nc16hw, s), logits(Layout::Nc16hw, os);
  henav::ssc::testing::fill_random(x.view, rng);
  std::vector<std::uint8_t> labels(static_cast<std::size_t>(c.h) * c.w * c.depth);
  Context ctx;
  ctx.threads = threads;
  conv.prepare(ctx, x.view, logits.view);
  for (auto _ : state) {
    conv.run();
    for (int y = 0; y < c.h; ++y)
      for (int xx = 0; xx < c.w; ++xx)
        for (int z = 0; z < c.depth; ++z) {
          int best = 0;
          float bv = logits.view.at(0, z, 0, y, xx);
          for (int k = 1; k < c.classes; ++k) {
            const float v = logits.view.at(0, k * c.depth + z, 0, y, xx);
            if (v > bv) {
              bv = v;
              best = k;
            }
          }
          labels[(static_cast<std::size_t>(xx) * c.h + y) * c.depth + z] = static_cast<std::uint8_t>(best);
        }
    benchmark::DoNotOptimize(labels.data());
    benchmark::ClobberMemory();
  }
  state.counters["GMACs"] = benchmark::Counter(static_cast<double>(conv.macs(s)) * 1e-9,
                                               benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(std::string(conv.variant()) + " + argmax t" + std::to_string(threads));
}

const bool registered = [] {
  for (const auto& c : kCases) {
    for (Isa isa : {Isa::Avx512, Isa::Scalar}) {
      if (detect_isa() < isa) continue;
      for (int t : {1, 2}) {
        const std::string base = std::string("HeadArgmax/") + c.name + "/" + std::string(to_string(isa)) + "/t" + std::to_string(t);
        benchmark::RegisterBenchmark(base.c_str(), run_head, c, isa, t, false)->UseRealTime()->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark((base + "/occ").c_str(), run_head, c, isa, t, true)->UseRealTime()->Unit(benchmark::kMillisecond);
      }
    }
    for (int t : {1, 2})
      benchmark::RegisterBenchmark((std::string("HeadArgmax/") + c.name + "/unfused_conv2d/t" + std::to_string(t)).c_str(),
                                   run_unfused, c, t)->UseRealTime()->Unit(benchmark::kMillisecond);
  }
  return true;
}();

}  // namespace
