#include "test_seed.hpp"
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iterator>
#include <random>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/vfe.hpp"

using namespace henav::ssc;

namespace {
unsigned test_seed() {
  return static_cast<unsigned>(henav_test::seed_from_env(20240611u));
}

struct Lin {
  int out, in;
  std::vector<float> w, b;
  std::vector<double> apply(const double* x) const {
    std::vector<double> y(static_cast<std::size_t>(out));
    for (int o = 0; o < out; ++o) {
      double acc = b[static_cast<std::size_t>(o)];
      for (int i = 0; i < in; ++i) acc += w[static_cast<std::size_t>(o * in + i)] * x[i];
      y[static_cast<std::size_t>(o)] = acc;
    }
    return y;
  }
};

Lin make_lin(std::mt19937& rng, int out, int in) {
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  Lin l{out, in, std::vector<float>(static_cast<std::size_t>(out * in)), std::vector<float>(static_cast<std::size_t>(out))};
  for (float& v : l.w) v = u(rng);
  for (float& v : l.b) v = u(rng);
  return l;
}
}  // namespace

TEST(Vfe, PointFeaturesWithGridCentreQuirk) {
  VoxelizeParams p;
  p.scales = {0.5f, 1.0f};
  const std::vector<float> pts = {10.05f, 0.03f, 0.01f, 0.5f,   // scale-1 voxel (50, 128, 10)
                                  10.15f, 0.13f, 0.11f, 0.25f};  // same scale-1 voxel, other 0.5 voxel
  Voxelizer v(p);
  const Voxelization& vox = v.run(pts.data(), 2);
  ASSERT_EQ(vox.kept.size(), 2u);
  std::vector<float> f1(20), f05(20);
  compute_point_features(pts.data(), vox, 1, p, 0.2f, f1.data());
  compute_point_features(pts.data(), vox, 0, p, 0.2f, f05.data());
  EXPECT_EQ(f1[0], 10.05f);
  EXPECT_EQ(f1[3], 0.5f);
  EXPECT_NEAR(f1[4], 10.05f - 10.10f, 1e-5f);  // minus the voxel mean
  EXPECT_NEAR(f1[14], 10.15f - 10.10f, 1e-5f);
  EXPECT_NEAR(f1[5], 0.03f - 0.08f, 1e-5f);
  EXPECT_NEAR(f1[7], 10.05f - 10.1f, 1e-5f);   // centre (50 + 0.5) * 0.2 = 10.1
  EXPECT_NEAR(f1[8], 0.03f - 0.1f, 1e-5f);     // (128 + 0.5) * 0.2 - 25.6
  EXPECT_NEAR(f1[9], 0.01f - 0.1f, 1e-5f);     // (10 + 0.5) * 0.2 - 2
  // Scale 0.5: index 100 along x, "centre" (100 + 0.5) * 0.2 = 20.1, about -(p - lim_min).
  EXPECT_NEAR(f05[7], 10.05f - 20.1f, 1e-4f);
  EXPECT_NEAR(f05[4], 0.0f, 1e-6f);  // alone in its 0.1 m voxel
  EXPECT_NEAR(f05[17], 10.15f - 20.3f, 1e-4f);
}

TEST(Vfe, EncoderMatchesNaivePerPointModel) {
  std::mt19937 rng(test_seed());
  SCOPED_TRACE("seed " + std::to_string(test_seed()));
  const Lin lin05 = make_lin(rng, 16, 10), wl05 = make_lin(rng, 16, 6), lin1 = make_lin(rng, 16, 10),
            wl1 = make_lin(rng, 16, 6), meanp = make_lin(rng, 32, 6), proj = make_lin(rng, 32, 64),
            fus = make_lin(rng, 32, 32);
  VfeWeights w;
  w.linear[0] = {lin05.w.data(), lin05.b.data()};
  w.weight_linear[0] = {wl05.w.data(), wl05.b.data()};
  w.linear[1] = {lin1.w.data(), lin1.b.data()};
  w.weight_linear[1] = {wl1.w.data(), wl1.b.data()};
  w.mean_proj = {meanp.w.data(), meanp.b.data()};
  w.proj = {proj.w.data(), proj.b.data()};
  w.fusion = {fus.w.data(), fus.b.data()};

  VoxelizeParams p;
  p.scales = {1.0f, 0.5f};  // any order
  std::uniform_real_distribution<float> ux(0.0f, 6.0f), uy(-3.0f, 3.0f), uz(-2.0f, 0.5f), ur(0.0f, 1.0f);
  std::vector<float> pts;
  for (int i = 0; i < 3000; ++i) pts.insert(pts.end(), {ux(rng), uy(rng), uz(rng), ur(rng)});
  Voxelizer vz(p);
  const Voxelization& vox = vz.run(pts.data(), pts.size() / 4);
  const std::size_t n = vox.kept.size(), m1 = vox.scales[0].voxels.size();
  ASSERT_GT(n, 1000u);

  // Naive model in double, per point.
  std::vector<std::vector<double>> feat[2];
  std::vector<std::vector<double>> h[2];
  const int sidx[2] = {1, 0};  // scale 0.5 is index 1 here
  for (int s = 0; s < 2; ++s) {
    std::vector<float> f(n * 10);
    compute_point_features(pts.data(), vox, sidx[s], p, 0.2f, f.data());
    const Lin& a = s == 0 ? lin05 : lin1;
    const Lin& b = s == 0 ? wl05 : wl1;
    const VoxelScale& vs = vox.scales[static_cast<std::size_t>(sidx[s])];
    std::vector<std::vector<double>> vmax(vs.voxels.size(), std::vector<double>(16, -1e300));
    for (std::size_t i = 0; i < n; ++i) {
      feat[s].emplace_back(f.begin() + static_cast<long>(i * 10), f.begin() + static_cast<long>(i * 10 + 10));
      const auto ya = a.apply(feat[s][i].data()), yb = b.apply(feat[s][i].data() + 4);
      std::vector<double> hh(16);
      for (int c = 0; c < 16; ++c) {
        hh[static_cast<std::size_t>(c)] = ya[static_cast<std::size_t>(c)] * yb[static_cast<std::size_t>(c)];
        auto& vm = vmax[static_cast<std::size_t>(vs.point_voxel[i])][static_cast<std::size_t>(c)];
        vm = std::max(vm, hh[static_cast<std::size_t>(c)]);
      }
      h[s].push_back(hh);
    }
    for (std::size_t i = 0; i < n; ++i) {
      const auto& vm = vmax[static_cast<std::size_t>(vs.point_voxel[i])];
      h[s][i].insert(h[s][i].end(), vm.begin(), vm.end());
    }
  }
  std::vector<double> expect(m1 * 32, -1e300);
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<double> f64(h[0][i]);
    f64.insert(f64.end(), h[1][i].begin(), h[1][i].end());
    const auto gm = meanp.apply(feat[1][i].data() + 4), gp = proj.apply(f64.data());
    std::vector<double> g(32);
    for (int c = 0; c < 32; ++c)
      g[static_cast<std::size_t>(c)] = std::max(gm[static_cast<std::size_t>(c)], 0.0) * std::max(gp[static_cast<std::size_t>(c)], 0.0);
    const auto o = fus.apply(g.data());
    for (int c = 0; c < 32; ++c) {
      double& e = expect[static_cast<std::size_t>(vox.scales[0].point_voxel[i]) * 32 + static_cast<std::size_t>(c)];
      e = std::max(e, o[static_cast<std::size_t>(c)]);
    }
  }
  for (bool ref : {true, false}) {
    VoxelFeatureEncoder enc(w);
    Context ctx;
    ctx.force_reference = ref;
    enc.prepare(ctx, n);
    std::vector<float> out(m1 * kVfeOutChannels);
    enc.run(pts.data(), vox, p, out.data());
    double worst = 0;
    for (std::size_t i = 0; i < out.size(); ++i) worst = std::max(worst, std::fabs(out[i] - expect[i]));
    EXPECT_LE(worst, 1e-4) << (ref ? "reference" : "default");
  }
  VfeWeights bad = w;
  bad.proj.bias = nullptr;
  EXPECT_THROW(VoxelFeatureEncoder{bad}, henav::Error);
}

// The chunked fast path (AVX-512 linears where the CPU has them, else Eigen; 1 and 2 threads)
// against the reference loops (relative 1e-4, as the encoder test), over seeded widths, cloud sizes around the 8-row tile and the
// 128-point chunk, and both point-feature grids.
TEST(Vfe, FastPathMatchesReferenceOnSeededShapes) {
  const unsigned seed = test_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  const int widths[][2] = {{16, 32}, {16, 16}, {8, 4}, {5, 17}, {24, 48}};
  const std::size_t sizes[] = {1, 7, 9, 127, 128, 129, 700, 4000};
  for (int shape = 0; shape < 16; ++shape) {
    const int H = widths[shape % 5][0], S = widths[shape % 5][1];
    const Lin l05 = make_lin(rng, H, 10), w05 = make_lin(rng, H, 6), l1 = make_lin(rng, H, 10), w1 = make_lin(rng, H, 6),
              mp = make_lin(rng, S, 6), pr = make_lin(rng, S, 4 * H), fu = make_lin(rng, S, S);
    VfeWeights w;
    w.linear[0] = {l05.w.data(), l05.b.data()};
    w.weight_linear[0] = {w05.w.data(), w05.b.data()};
    w.linear[1] = {l1.w.data(), l1.b.data()};
    w.weight_linear[1] = {w1.w.data(), w1.b.data()};
    w.mean_proj = {mp.w.data(), mp.b.data()};
    w.proj = {pr.w.data(), pr.b.data()};
    w.fusion = {fu.w.data(), fu.b.data()};
    w.hidden = H;
    w.out_channels = S;
    const float centre = shape % 2 ? 0.1f : 0.2f;
    VoxelizeParams p;
    p.lim_min = {0.0f, -4.8f, -0.2f};
    p.lim_max = {6.4f, 4.8f, 3.0f};
    p.size = {64, 96, 32};
    p.scales = shape % 3 ? std::vector<float>{0.5f, 1.0f, 2.0f} : std::vector<float>{1.0f, 0.5f};
    const std::size_t n = sizes[static_cast<std::size_t>(shape) % std::size(sizes)];
    // clustered cloud: a few points per voxel, like a scan
    std::uniform_real_distribution<float> ux(0.1f, 6.3f), uy(-4.7f, 4.7f), uz(-0.1f, 2.9f), ur(0.0f, 1.0f), j(-0.04f, 0.04f);
    std::vector<float> pts;
    while (pts.size() < 4 * n) {
      const float x = ux(rng), y = uy(rng), z = uz(rng);
      for (int k = 0; k < 5 && pts.size() < 4 * n; ++k) pts.insert(pts.end(), {x + j(rng), y + j(rng), z + j(rng), ur(rng)});
    }
    Voxelizer vz(p);
    const Voxelization& vox = vz.run(pts.data(), n);
    const int s1 = vz.scale_index(1.0f);
    const std::size_t m1 = vox.scales[static_cast<std::size_t>(s1)].voxels.size();
    Context ref;
    ref.force_reference = true;
    VoxelFeatureEncoder er(w, centre);
    er.prepare(ref, n);
    std::vector<float> expect(m1 * static_cast<std::size_t>(S));
    er.run(pts.data(), vox, p, expect.data());
    for (int threads : {1, 2})
      for (Isa isa : {Isa::Avx512, Isa::Scalar}) {
        Context ctx;
        ctx.threads = threads;
        ctx.max_isa = isa;
        VoxelFeatureEncoder ef(w, centre);
        ef.prepare(ctx, shape % 4 == 3 ? 0 : n);  // also unprepared: buffers grow in run()
        std::vector<float> out(expect.size());
        for (int rep = 0; rep < 2; ++rep) ef.run(pts.data(), vox, p, out.data());  // buffers reused
        double worst = 0;
        for (std::size_t i = 0; i < out.size(); ++i)
          worst = std::max(worst, std::fabs(static_cast<double>(out[i]) - expect[i]) / (1.0 + std::fabs(expect[i])));
        EXPECT_LE(worst, 1e-4) << "shape " << shape << " H " << H << " S " << S << " n " << n << " threads " << threads
                               << " isa " << to_string(isa);
      }
  }
}
