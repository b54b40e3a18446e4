#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/head_argmax.hpp"
#include "unit/ssc/shape_tables.hpp"

namespace {

using namespace henav::ssc;
using henav::ssc::testing::DenseBuffer;

struct HeadCase {
  const char* name;
  int n, cin, classes, depth, h, w;
};

class HeadShapes : public ::testing::TestWithParam<HeadCase> {};

TEST_P(HeadShapes, FusedEqualsReferenceConvPlusArgmax) {
  const HeadCase k = GetParam();
  std::mt19937 rng(henav::ssc::testing::test_seed());
  const std::size_t out = static_cast<std::size_t>(k.classes) * k.depth;
  const float a = 1.0f / std::sqrt(static_cast<float>(k.cin));
  auto w = henav::ssc::testing::random_vector(out * k.cin, rng, -a, a);
  auto b = henav::ssc::testing::random_vector(out, rng, -0.5f, 0.5f);
  // Exact ties: class 3 (when present) copies class 1's weights and bias, so argmax must pick 1.
  // Near ties: class 4 (when present) is class 2 with one weight moved by a few ulps, so the
  // checked float path must fall back to the exact logits for (almost) every cell.
  if (k.classes > 3)
    for (int z = 0; z < k.depth; ++z) {
      const std::size_t src = static_cast<std::size_t>(1 * k.depth + z), dst = static_cast<std::size_t>(3 * k.depth + z);
      std::copy(w.begin() + static_cast<std::ptrdiff_t>(src * k.cin), w.begin() + static_cast<std::ptrdiff_t>((src + 1) * k.cin),
                w.begin() + static_cast<std::ptrdiff_t>(dst * k.cin));
      b[dst] = b[src];
    }
  if (k.classes > 4)
    for (int z = 0; z < k.depth; ++z) {
      const std::size_t src = static_cast<std::size_t>(2 * k.depth + z), dst = static_cast<std::size_t>(4 * k.depth + z);
      std::copy(w.begin() + static_cast<std::ptrdiff_t>(src * k.cin), w.begin() + static_cast<std::ptrdiff_t>((src + 1) * k.cin),
                w.begin() + static_cast<std::ptrdiff_t>(dst * k.cin));
      b[dst] = b[src];
      float& v = w[dst * k.cin + static_cast<std::size_t>(z) % k.cin];
      v = std::nextafter(std::nextafter(std::nextafter(v, 2.0f), 2.0f), 2.0f);
    }
  HeadArgmax head = HeadArgmax::create({k.cin, k.classes, k.depth}, w, b);
  const Shape s{k.n, k.cin, 1, k.h, k.w};
  const std::size_t cells = static_cast<std::size_t>(k.n) * k.h * k.w * k.depth;
  DenseBuffer x(Layout::Nchw, s);
  henav::ssc::testing::fill_random(x.view, rng);
  std::vector<std::uint8_t> ref(cells);
  std::vector<float> ref_occ(cells);
  head.reference(x.view, ref.data(), ref_occ.data());
  for (const Layout layout : {Layout::Nchw, Layout::Nc16hw})
    for (const Isa isa : {Isa::Avx512, Isa::Scalar})
      for (int threads : {1, 2}) {
        SCOPED_TRACE(::testing::Message() << to_string(layout) << " isa=" << to_string(isa) << " t=" << threads);
        DenseBuffer xin(layout, s);
        reorder(x.view, xin.view);
        std::vector<std::uint8_t> labels(cells, 255);
        std::vector<float> occ(cells, -1.0f);
        Context ctx;
        ctx.max_isa = isa;
        ctx.threads = threads;
        head.prepare(ctx, xin.view, labels.data(), occ.data());
        head.run();
        EXPECT_EQ(std::memcmp(labels.data(), ref.data(), cells), 0) << head.variant();
        for (std::size_t i = 0; i < cells; ++i) ASSERT_NEAR(occ[i], ref_occ[i], 1e-6) << i;
        head.prepare(ctx, xin.view, labels.data());  // labels only
        if (isa == Isa::Avx512 && detect_isa() >= Isa::Avx512) {
          EXPECT_STREQ(head.variant(), "head_argmax_f32_avx512_checked");
        }
        std::fill(labels.begin(), labels.end(), 255);
        head.run();
        EXPECT_EQ(std::memcmp(labels.data(), ref.data(), cells), 0) << head.variant();
      }
  if (k.classes > 3) {
    for (std::size_t i = 0; i < cells; ++i) EXPECT_NE(ref[i], 3) << "tie must go to class 1";
  }
}

// clang-format off
INSTANTIATE_TEST_SUITE_P(Table, HeadShapes, ::testing::Values(
    HeadCase{"tiny_c1_k2_d1_1x1", 1, 1, 2, 1, 1, 1},
    HeadCase{"odd_c5_k3_d7_3x5", 1, 5, 3, 7, 3, 5},
    HeadCase{"c17_k20_d4_5x31", 1, 17, 20, 4, 5, 31},
    HeadCase{"batch2_c16_k5_d3_4x9", 2, 16, 5, 3, 4, 9},
    HeadCase{"lbscnet_c128_k20_d32_6x40", 1, 128, 20, 32, 6, 40}),
    [](const ::testing::TestParamInfo<HeadCase>& i) { return std::string(i.param.name); });
// clang-format on

TEST(HeadArgmax, HandComputed) {
  // 2 classes x depth 2, one input channel x = 2 at one cell, x = -1 at the other.
  // logits: class0 z0 = 1*x, class0 z1 = 0*x + 1, class1 z0 = -x, class1 z1 = x.
  HeadArgmax head = HeadArgmax::create({1, 2, 2}, {1.0f, 0.0f, -1.0f, 1.0f}, {0.0f, 1.0f, 0.0f, 0.0f});
  DenseBuffer x(Layout::Nchw, {1, 1, 1, 1, 2});
  x.view.at(0, 0, 0, 0, 0) = 2.0f;
  x.view.at(0, 0, 0, 0, 1) = -1.0f;
  std::uint8_t labels[4];
  float occ[4];
  head.prepare(Context{}, x.view, labels, occ);
  head.run();
  // cell x=0: z0: (2, -2) -> 0; z1: (1, 2) -> 1.  cell x=1: z0: (-1, 1) -> 1; z1: (1, -1) -> 0.
  const std::uint8_t expect[4] = {0, 1, 1, 0};
  for (int i = 0; i < 4; ++i) EXPECT_EQ(labels[i], expect[i]) << i;
  EXPECT_NEAR(occ[0], 1.0 - 1.0 / (1.0 + std::exp(-4.0)), 1e-6);
  EXPECT_NEAR(occ[1], 1.0 - 1.0 / (1.0 + std::exp(1.0)), 1e-6);
}

TEST(HeadArgmax, RejectsBadInput) {
  EXPECT_NE((HeadArgmaxParams{0, 20, 32}).validate().message().find("in_channels"), std::string::npos);
  EXPECT_NE((HeadArgmaxParams{8, 1, 32}).validate().message().find("classes"), std::string::npos);
  EXPECT_NE((HeadArgmaxParams{8, 20, 0}).validate().message().find("depth"), std::string::npos);
  EXPECT_THROW(HeadArgmax::create({4, 2, 2}, std::vector<float>(15), {}), henav::Error);
  HeadArgmax head = HeadArgmax::create({4, 2, 2}, std::vector<float>(16), {});
  DenseBuffer x(Layout::Nchw, {1, 5, 1, 2, 2});
  std::uint8_t labels[16];
  EXPECT_THROW(head.prepare(Context{}, x.view, labels), henav::Error);
  DenseBuffer ok(Layout::Nchw, {1, 4, 1, 2, 2});
  EXPECT_THROW(head.prepare(Context{}, ok.view, nullptr), henav::Error);
}

}  // namespace
