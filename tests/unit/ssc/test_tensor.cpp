#include <gtest/gtest.h>

#include <cstdint>
#include <set>

#include "henav/core/error.hpp"
#include "henav/ssc/arena.hpp"
#include "henav/ssc/tensor.hpp"
#include "unit/ssc/shape_tables.hpp"

namespace {

using namespace henav::ssc;
using henav::ssc::testing::DenseBuffer;

TEST(Tensor, StridesAndStorage) {
  const Shape s{2, 20, 3, 4, 5};
  EXPECT_EQ(storage_floats(Layout::Ncdhw, s), 2 * 20 * 60);
  EXPECT_EQ(storage_floats(Layout::Nc16dhw, s), 2 * 32 * 60);
  TensorView p(nullptr, Layout::Ncdhw, s), b(nullptr, Layout::Nc16dhw, s);
  EXPECT_EQ(p.offset(1, 2, 1, 2, 3), 1 * 1200 + 2 * 60 + 1 * 20 + 2 * 5 + 3);
  EXPECT_EQ(b.channel_blocks(), 2);
  EXPECT_EQ(b.offset(1, 17, 1, 2, 3), 1 * 1920 + 1 * 960 + (1 * 20 + 2 * 5 + 3) * 16 + 1);
  TensorView two_d(nullptr, Layout::Nchw, s);
  EXPECT_EQ(two_d.shape().d, 1);  // 2-D layouts have no depth
}

TEST(Tensor, ReorderRoundTripKeepsPaddingZero) {
  std::mt19937 rng(henav::ssc::testing::test_seed());
  const Shape s{2, 21, 3, 4, 5};
  DenseBuffer a(Layout::Ncdhw, s), b(Layout::Nc16dhw, s), c(Layout::Ncdhw, s);
  henav::ssc::testing::fill_random(a.view, rng);
  for (auto& v : b.data) v = 7.0f;
  reorder(a.view, b.view);
  EXPECT_TRUE(henav::ssc::testing::padding_is_zero(b.view));
  reorder(b.view, c.view);
  EXPECT_EQ(a.data, c.data);
  DenseBuffer wrong(Layout::Ncdhw, {2, 21, 3, 4, 6});
  EXPECT_THROW(reorder(a.view, wrong.view), henav::Error);
}

TEST(Tensor, FoldPlainIsPyTorchView) {
  DenseBuffer a(Layout::Ncdhw, {1, 3, 4, 2, 5});
  const TensorView f = fold_depth_into_channels(a.view);
  EXPECT_EQ(f.layout(), Layout::Nchw);
  EXPECT_EQ(f.shape(), (Shape{1, 12, 1, 2, 5}));
  EXPECT_EQ(f.data(), a.view.data());
  for (int c = 0; c < 3; ++c)
    for (int z = 0; z < 4; ++z)
      EXPECT_EQ(&f.at(0, c * 4 + z, 0, 1, 3), &a.view.at(0, c, z, 1, 3));
  const TensorView u = unfold_channels_into_depth(f, 4);
  EXPECT_EQ(u.shape(), a.view.shape());
  EXPECT_EQ(&u.at(0, 2, 3, 1, 4), &a.view.at(0, 2, 3, 1, 4));
}

TEST(Tensor, FoldBlockedIsZeroCopyWithDocumentedOrder) {
  DenseBuffer a(Layout::Nc16dhw, {1, 32, 4, 3, 5});
  const TensorView f = fold_depth_into_channels(a.view);
  EXPECT_EQ(f.layout(), Layout::Nc16hw);
  EXPECT_EQ(f.shape(), (Shape{1, 128, 1, 3, 5}));
  std::set<int> seen;
  for (int c = 0; c < 32; ++c)
    for (int z = 0; z < 4; ++z) {
      const int fc = folded_channel_index(Layout::Nc16dhw, 4, c, z);
      seen.insert(fc);
      EXPECT_EQ(&f.at(0, fc, 0, 2, 4), &a.view.at(0, c, z, 2, 4));
    }
  EXPECT_EQ(seen.size(), 128u);  // a permutation
  const TensorView u = unfold_channels_into_depth(f, 4);
  EXPECT_EQ(&u.at(0, 17, 2, 1, 1), &a.view.at(0, 17, 2, 1, 1));
  DenseBuffer odd(Layout::Nc16dhw, {1, 20, 4, 3, 5});
  EXPECT_THROW(fold_depth_into_channels(odd.view), henav::Error);
  DenseBuffer flat(Layout::Nchw, {1, 20, 1, 3, 5});
  EXPECT_THROW(fold_depth_into_channels(flat.view), henav::Error);
}

TEST(Tensor, ChannelSlices) {
  DenseBuffer a(Layout::Nc16hw, {2, 48, 1, 3, 3});
  const TensorView s = a.view.channel_slice(16, 32);
  EXPECT_EQ(s.shape().c, 32);
  EXPECT_EQ(&s.at(1, 5, 0, 2, 2), &a.view.at(1, 21, 0, 2, 2));
  EXPECT_FALSE(s.is_contiguous());
  EXPECT_TRUE(a.view.is_contiguous());
  EXPECT_THROW(a.view.channel_slice(8, 16), henav::Error);
  EXPECT_THROW(a.view.channel_slice(32, 32), henav::Error);
  DenseBuffer p(Layout::Nchw, {1, 5, 1, 3, 3});
  EXPECT_EQ(&p.view.channel_slice(2, 3).at(0, 1, 0, 1, 1), &p.view.at(0, 3, 0, 1, 1));
}

TEST(Arena, SharesMemoryOnlyBetweenDisjointLifetimes) {
  ArenaPlan plan;
  const auto a = plan.add("a", 1000, 0, 1);
  const auto b = plan.add("b", 3000, 1, 2);
  const auto c = plan.add("c", 2000, 2, 3);  // may reuse a
  const auto d = plan.add("d", 10);          // lives forever
  const std::size_t total = plan.layout_offsets();
  EXPECT_LT(total, plan.unshared_bytes());
  auto overlaps = [&](int x, int y) {
    return plan.offset(x) < plan.offset(y) + plan.bytes(y) && plan.offset(y) < plan.offset(x) + plan.bytes(x);
  };
  EXPECT_FALSE(overlaps(a, b));
  EXPECT_FALSE(overlaps(b, c));
  EXPECT_FALSE(overlaps(d, a));
  EXPECT_FALSE(overlaps(d, b));
  EXPECT_FALSE(overlaps(d, c));
  for (int i = 0; i < plan.size(); ++i) EXPECT_EQ(plan.offset(i) % kArenaAlignment, 0u);
  EXPECT_THROW(plan.add("bad", 1, 3, 2), henav::Error);
}

TEST(Arena, PreparesOnceAndReusesAcrossFrames) {
  ArenaPlan plan;
  const Shape s{1, 20, 1, 33, 17};
  const auto x = plan.add_tensor("x", Layout::Nc16hw, s);
  const auto y = plan.add_tensor("y", Layout::Nc16hw, s);
  Arena arena;
  arena.prepare(plan);
  EXPECT_EQ(arena.map_count(), 1);
  EXPECT_GE(arena.capacity(), plan.total_bytes());
#if defined(__linux__)
  EXPECT_TRUE(arena.huge_pages_advised());
#endif
  const TensorView tx = arena.tensor(x, Layout::Nc16hw, s);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(tx.data()) % 64, 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(arena.buffer(y)) % 64, 0u);
  EXPECT_EQ(tx.data()[0], 0.0f);  // touched (zeroed) at prepare time
  EXPECT_THROW(arena.tensor(x, Layout::Nc16hw, {1, 40, 1, 33, 17}), henav::Error);
  // A smaller plan (the next frame, or a smaller input) reuses the mapping.
  ArenaPlan small;
  small.add_tensor("x", Layout::Nc16hw, {1, 16, 1, 8, 8});
  arena.prepare(small);
  EXPECT_EQ(arena.map_count(), 1);
  // A larger one remaps exactly once.
  ArenaPlan big;
  big.add("huge", arena.capacity() + 1);
  arena.prepare(big);
  EXPECT_EQ(arena.map_count(), 2);
  Arena moved = std::move(arena);
  EXPECT_EQ(moved.map_count(), 2);
  EXPECT_EQ(arena.capacity(), 0u);
}

}  // namespace
