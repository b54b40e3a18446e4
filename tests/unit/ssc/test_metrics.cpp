#include <gtest/gtest.h>

#include <vector>

#include "henav/core/error.hpp"
#include "henav/ssc/metrics.hpp"

using henav::Error;
using henav::ErrorCode;
using henav::ssc::CompletionMetrics;

namespace {
// Hand-computed case (3 classes). Voxel 5 has ground truth 255 and voxel 7 is invalid, so the
// pairs (pred, gt) counted are (0,0) (1,1) (2,1) (2,2) (0,2) (1,0): TP = 3, FP = 1, FN = 1.
const std::vector<std::uint16_t> kPred = {0, 1, 2, 2, 0, 1, 1, 1};
const std::vector<std::uint16_t> kGt = {0, 1, 1, 2, 2, 255, 0, 1};
const std::vector<std::uint8_t> kInvalid = {0, 0, 0, 0, 0, 0, 0, 1};
}  // namespace

TEST(CompletionMetrics, HandComputedCase) {
  CompletionMetrics m(3);
  m.add(kPred, kGt, &kInvalid);
  EXPECT_EQ(m.confusion(0, 0), 1u);
  EXPECT_EQ(m.confusion(2, 1), 1u);
  EXPECT_EQ(m.confusion(0, 1), 0u);
  const auto s = m.scores();
  EXPECT_EQ(s.counted, 6u);
  EXPECT_NEAR(s.completion_iou, 0.6, 1e-12);
  EXPECT_NEAR(s.precision, 0.75, 1e-12);
  EXPECT_NEAR(s.recall, 0.75, 1e-12);
  ASSERT_EQ(s.class_iou.size(), 3u);
  for (double iou : s.class_iou) EXPECT_NEAR(iou, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(s.miou, 1.0 / 3.0, 1e-12);
}

TEST(CompletionMetrics, WithoutInvalidTheLastVoxelCounts) {
  CompletionMetrics m(3);
  m.add(kPred, kGt);  // adds (1,1): TP 4
  const auto s = m.scores();
  EXPECT_EQ(s.counted, 7u);
  EXPECT_NEAR(s.completion_iou, 4.0 / 6.0, 1e-12);
  EXPECT_NEAR(s.class_iou[1], 2.0 / 4.0, 1e-12);
}

TEST(CompletionMetrics, AbsentClassCountsAsZeroInMiou) {
  CompletionMetrics m(4);
  m.add(kPred, kGt, &kInvalid);
  const auto s = m.scores();
  EXPECT_NEAR(s.class_iou[3], 0.0, 1e-12);
  EXPECT_NEAR(s.miou, (1.0 / 3.0 + 1.0 / 3.0) / 3.0, 1e-12);
}

TEST(CompletionMetrics, OneMatrixOverTheSplitNotAMeanOfFrames) {
  // Frame A: perfect on 1 occupied voxel; frame B: 1 hit, 3 false positives.
  CompletionMetrics m(2);
  m.add(std::vector<std::uint16_t>{1}, std::vector<std::uint16_t>{1});
  m.add(std::vector<std::uint16_t>{1, 1, 1, 1}, std::vector<std::uint16_t>{1, 0, 0, 0});
  EXPECT_NEAR(m.scores().completion_iou, 2.0 / 5.0, 1e-12);  // a mean of frames would say 0.625
  CompletionMetrics a(2), b(2);
  a.add(std::vector<std::uint16_t>{1}, std::vector<std::uint16_t>{1});
  b.add(std::vector<std::uint16_t>{1, 1, 1, 1}, std::vector<std::uint16_t>{1, 0, 0, 0});
  a.merge(b);
  EXPECT_NEAR(a.scores().completion_iou, 2.0 / 5.0, 1e-12);
}

TEST(CompletionMetrics, EmptyAndBadInput) {
  CompletionMetrics m(3);
  const auto s = m.scores();
  EXPECT_EQ(s.counted, 0u);
  EXPECT_EQ(s.completion_iou, 0.0);
  EXPECT_EQ(s.precision, 0.0);
  m.add(kPred, kGt, &kInvalid);
  try {
    m.add(std::vector<std::uint16_t>{0, 3}, std::vector<std::uint16_t>{0, 1});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidInput);
  }
  EXPECT_EQ(m.scores().counted, 6u);  // unchanged by the rejected frame
  EXPECT_THROW(m.add(std::vector<std::uint16_t>{0}, std::vector<std::uint16_t>{0, 1}), Error);
  EXPECT_THROW(CompletionMetrics(1), Error);
  EXPECT_THROW(m.merge(CompletionMetrics(4)), Error);
  // A prediction of any value is ignored where the ground truth is 255.
  m.add(std::vector<std::uint16_t>{200}, std::vector<std::uint16_t>{255});
  EXPECT_EQ(m.scores().counted, 6u);
}
