// henav_lbscnet_bench: the whole LBSCNet frame (voxelise + network + head) as a Google Benchmark
// program, plus a serve mode that tools/bench_vs_torch.py drives for the side-by-side numbers.
//
//   henav_lbscnet_bench [--lbscnet_weights=W.hnw --lbscnet_scene=S.hnw] [benchmark flags]
//       Benchmarks BM_LbscnetFrame/threads:{1,2} on that weight file and scene (a fixture-style
//       .hnw with input.points [N, 4] and optionally input.occupancy). Without them it uses the
//       committed tiny fixture (tests/data/lbscnet/robot_local_tiny), which is what the smoke test runs.
//   henav_lbscnet_bench --profile W.hnw S.hnw THREADS FRAMES
//       Median wall time of every op (LbscnetOptions::profile_ops) over FRAMES frames.
//   henav_lbscnet_bench --serve W.hnw S.hnw THREADS
//       Loads once, then per stdin line "run" runs one frame and prints
//       "total_ms voxelize_ms network_ms head_ms occupied"; "quit" (or EOF) ends.
#include <benchmark/benchmark.h>

#include <algorithm>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <iostream>
#include <string>
#include <vector>

#include "henav/ssc/lbscnet.hpp"
#include "henav/ssc/ops/sgfe.hpp"
#include "henav/ssc/weights.hpp"

using namespace henav::ssc;

namespace {

std::string g_weights = HENAV_LBSCNET_BENCH_DATA "/robot_local_tiny/weights.hnw";
std::string g_scene = HENAV_LBSCNET_BENCH_DATA "/robot_local_tiny/fixture.hnw";

struct Scene {
  std::vector<float> points;
  std::vector<std::uint8_t> occupancy;  // empty: from the points
};

Scene read_scene(const std::string& path) {
  const WeightFile f = WeightFile::open(path);
  Scene s;
  const auto p = f.f32("input.points");
  s.points.assign(p.begin(), p.end());
  if (const TensorInfo* o = f.find("input.occupancy")) {
    const auto b = f.bytes(*o);
    s.occupancy.assign(b.begin(), b.end());
  }
  return s;
}

void run_frame(Lbscnet& net, const Scene& s) {
  if (s.occupancy.empty())
    net.run_points(s.points.data(), s.points.size() / 4);
  else
    net.run_points(s.points.data(), s.points.size() / 4, 4, s.occupancy.data());
}

void BM_LbscnetFrame(benchmark::State& state) {
  LbscnetOptions opt;
  opt.context.threads = static_cast<int>(state.range(0));
  Lbscnet net = Lbscnet::load(g_weights, opt);
  const Scene s = read_scene(g_scene);
  run_frame(net, s);  // warm-up: first touch of the sparse buffers
  double vox = 0, netw = 0, head = 0;
  for (auto _ : state) {
    run_frame(net, s);
    vox += net.timings().voxelize_ms;
    netw += net.timings().network_ms;
    head += net.timings().head_ms;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["voxelize_ms"] = vox / n;
  state.counters["network_ms"] = netw / n;
  state.counters["head_ms"] = head / n;
  state.counters["GMAC_dense"] = static_cast<double>(net.dense_macs()) * 1e-9;
  state.counters["FPS"] = benchmark::Counter(n, benchmark::Counter::kIsRate);
  state.SetLabel(net.config().name);
}
BENCHMARK(BM_LbscnetFrame)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// SGFE alone on a random surface-like set (N voxels at scale 1 of the SemanticKITTI grid).
void BM_Sgfe(benchmark::State& state) {
  const int c = static_cast<int>(state.range(0));
  const auto n = static_cast<std::size_t>(state.range(1));
  std::vector<Coord> coords;
  std::uint64_t h = 88172645463325252ull;
  auto rnd = [&] { h ^= h << 13; h ^= h >> 7; h ^= h << 17; return h; };
  std::vector<char> used(256 * 256 * 32, 0);
  while (coords.size() < n) {
    const int x = static_cast<int>(rnd() % 256), y = static_cast<int>(rnd() % 256), z = static_cast<int>(rnd() % 8);
    if (used[static_cast<std::size_t>((x * 256 + y) * 32 + z)]++) continue;
    coords.push_back({0, x, y, z});
  }
  const auto cs = CoordSet::create({1, 256, 256, 32}, coords);
  SgfeParams p;
  p.in_channels = p.reduce_channels = c;
  p.out_channels = 2 * c;
  auto vec = [&](std::size_t k) {
    std::vector<float> v(k);
    for (float& x : v) x = static_cast<float>(static_cast<double>(rnd() % 2001) / 1000.0 - 1.0) * 0.2f;
    return v;
  };
  const std::size_t cr = static_cast<std::size_t>(c), hh = cr / 2;
  SgfeWeights w;
  w.reduce_w = vec(cr * cr);
  w.reduce_b = vec(cr);
  for (int i = 0; i < 4; ++i) {
    w.ctx_w.push_back(vec(hh * cr));
    w.ctx_b.push_back(vec(hh));
    w.gate_w.push_back(vec(hh * hh));
    w.gate_b.push_back(vec(hh));
  }
  w.fc_w = vec(hh * hh);
  w.out_fc_w = vec(cr * hh);
  w.lin0_w = vec(cr * 2 * cr);
  w.lin2_w = vec(2 * cr * cr);
  w.lin2_b = vec(2 * cr);
  Sgfe op = Sgfe::create(p, w);
  Context ctx;
  const auto x = vec(n * cr);
  std::vector<float> y(n * 2 * cr);
  for (auto _ : state) {
    op.prepare(ctx, cs);
    op.bind(x.data(), y.data());
    op.run();
  }
  state.counters["GFLOPs"] = benchmark::Counter(2.0 * static_cast<double>(op.macs()) * static_cast<double>(state.iterations()),
                                                benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Sgfe)->ArgNames({"C", "N"})->Args({32, 35000})->Args({16, 12000})->Unit(benchmark::kMillisecond);

int serve(const char* weights, const char* scene, int threads) {
  LbscnetOptions opt;
  opt.context.threads = threads;
  Lbscnet net = Lbscnet::load(weights, opt);
  const Scene s = read_scene(scene);
  std::vector<std::array<float, 3>> centres;
  std::printf("ready %s %d %d %d %.3f\n", net.config().name.c_str(), net.geometry().dims[0], net.geometry().dims[1],
              net.geometry().dims[2], static_cast<double>(net.dense_macs()) * 1e-9);
  std::fflush(stdout);
  std::string line;
  while (std::getline(std::cin, line)) {
    if (line == "quit") break;
    if (line != "run") {
      std::printf("error unknown command\n");
      std::fflush(stdout);
      continue;
    }
    run_frame(net, s);
    net.occupied_centres(centres);
    const LbscnetTimings& t = net.timings();
    std::printf("%.4f %.4f %.4f %.4f %zu\n", t.total_ms, t.voxelize_ms, t.network_ms, t.head_ms, centres.size());
    std::fflush(stdout);
  }
  return 0;
}

// Median wall ms per op over `reps` frames (after one warm-up), in execution order.
int profile(const char* weights, const char* scene, int threads, int reps) {
  LbscnetOptions opt;
  opt.context.threads = threads;
  opt.profile_ops = true;
  Lbscnet net = Lbscnet::load(weights, opt);
  const Scene s = read_scene(scene);
  run_frame(net, s);
  std::vector<std::vector<double>> ms;
  std::vector<std::string> names;
  std::vector<double> totals, cpu;
  for (int r = 0; r < reps; ++r) {
    const std::clock_t c0 = std::clock();  // process CPU time: all threads
    run_frame(net, s);
    cpu.push_back(1e3 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC);
    const auto& t = net.op_timings();
    if (names.empty())
      for (const auto& o : t) names.emplace_back(o.op);
    ms.resize(t.size());
    for (std::size_t i = 0; i < t.size(); ++i) ms[i].push_back(t[i].ms);
    totals.push_back(net.timings().total_ms);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  std::printf("%s, %d threads, %d frames: median total %.2f ms; arena %.1f MiB, dense %.2f GMAC; "
              "median CPU %.1f ms per frame (%.2f threads busy)\n",
              net.config().name.c_str(), threads, reps, median(totals), static_cast<double>(net.arena_bytes()) / 1048576.0,
              static_cast<double>(net.dense_macs()) * 1e-9, median(cpu), median(cpu) / median(totals));
  for (std::size_t i = 0; i < names.size(); ++i) std::printf("  %-20s %8.3f ms\n", names[i].c_str(), median(ms[i]));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && !std::strcmp(argv[1], "--profile")) {
    if (argc != 6) {
      std::fprintf(stderr, "usage: %s --profile WEIGHTS SCENE THREADS FRAMES\n", argv[0]);
      return 2;
    }
    return profile(argv[2], argv[3], std::atoi(argv[4]), std::atoi(argv[5]));
  }
  if (argc >= 2 && !std::strcmp(argv[1], "--serve")) {
    if (argc != 5) {
      std::fprintf(stderr, "usage: %s --serve WEIGHTS SCENE THREADS\n", argv[0]);
      return 2;
    }
    try {
      return serve(argv[2], argv[3], std::atoi(argv[4]));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
      return 2;
    }
  }
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    if (!std::strncmp(argv[i], "--lbscnet_weights=", 18)) g_weights = argv[i] + 18;
    else if (!std::strncmp(argv[i], "--lbscnet_scene=", 16)) g_scene = argv[i] + 16;
    else rest.push_back(argv[i]);
  }
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  if (benchmark::ReportUnrecognizedArguments(n, rest.data())) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
