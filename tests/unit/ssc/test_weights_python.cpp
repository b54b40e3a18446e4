// Files written by tools/henav_weights.py: the committed fixture (regenerate it with
// `/usr/bin/python3 tools/test_henav_weights.py --regenerate`) must read back with the values
// tools/test_henav_weights.py put in, and the C++ test writer must produce the same bytes.
#include <gtest/gtest.h>

#include <cstring>

#include "henav/core/error.hpp"
#include "henav/ssc/weights.hpp"
#include "weights_test_writer.hpp"

#ifndef HENAV_WEIGHTS_TEST_DATA
#error "HENAV_WEIGHTS_TEST_DATA must name tests/data/weights"
#endif

namespace {

using henav::ssc::DType;
using henav::ssc::WeightFile;
using namespace henav_test;

const std::string kFixture = std::string(HENAV_WEIGHTS_TEST_DATA) + "/python_fixture.hnw";

// The content of fixture_content() in tools/test_henav_weights.py, through the C++ test writer.
TestWriter python_fixture_writer() {
  TestWriter w;
  w.meta = {
      meta_str("henav.arch", "tiny"),
      meta_u64("henav.arch_version", 1),
      meta_u64("henav.num_classes", 3),
      meta_f64s("henav.voxel_size", {0.2, 0.2, 0.2}),
      meta_u64s("henav.grid_dims", {8, 8, 4}),
      meta_f64s("henav.grid_origin", {0.0, -0.8, -0.4}),
      meta_str("henav.input_layout", "xyzr"),
      meta_str("henav.provenance", "test fixture from tools/test_henav_weights.py"),
      meta_str("henav.exporter", "henav_weights.py 1.0"),
      meta_strs("henav.class_names", {"empty", "car", "road"}),
      meta_i64("test.i64", -42),
      meta_i64s("test.i64s", {-1, 2}),
      meta_f64("test.f64", -0.125),
      meta_str("test.unicode", "voxel \xc3\xbc \xe2\x82\xac"),
  };
  std::vector<float> conv(18);
  for (std::size_t i = 0; i < conv.size(); ++i) conv[i] = static_cast<float>(i) * 0.5f - 4.0f;
  w.tensors = {
      {"conv.weight", 1, {2, 1, 3, 3}, raw_bytes(conv)},
      {"conv.bias", 1, {2}, raw_bytes(std::vector<float>{0.25f, -1.5f})},
      {"bn.gamma", 2, {3}, raw_bytes(std::vector<std::uint16_t>{0x3C00, 0xC100, 0x7BFF})},
      {"emb", 3, {2, 2}, raw_bytes(std::vector<std::uint16_t>{0x3F80, 0xBF00, 0x4040, 0x3C00})},
      {"ids", 8, {4}, raw_bytes(std::vector<std::int32_t>{-1, 0, 7, 2147483647})},
      {"mask", 6, {5}, {0, 1, 2, 254, 255}},
      {"scale", 4, {}, raw_bytes(std::vector<double>{3.5})},
      {"big",
       9,
       {1, 2, 1, 2},
       raw_bytes(std::vector<std::int64_t>{-9000000000000000000, 1, 2, 9000000000000000000})},
  };
  return w;
}

TEST(WeightsPython, ReadsTheCommittedFixture) {
  const WeightFile wf = WeightFile::open(kFixture);
  EXPECT_TRUE(wf.checksums_verified());
  ASSERT_EQ(wf.tensors().size(), 8u);

  const auto conv = wf.f32("conv.weight");
  ASSERT_EQ(conv.size(), 18u);
  EXPECT_EQ(conv[0], -4.0f);
  EXPECT_EQ(conv[17], 4.5f);
  EXPECT_EQ(wf.at("conv.weight").shape, (std::vector<std::uint64_t>{2, 1, 3, 3}));
  EXPECT_EQ(wf.to_f32("bn.gamma"), (std::vector<float>{1.0f, -2.5f, 65504.0f}));
  EXPECT_EQ(wf.to_f32("emb"), (std::vector<float>{1.0f, -0.5f, 3.0f, 0.0078125f}));
  EXPECT_EQ(wf.at("scale").shape.size(), 0u);
  EXPECT_EQ(wf.to_f32("scale"), std::vector<float>{3.5f});
  std::int64_t big[4];
  std::memcpy(big, wf.bytes(wf.at("big")).data(), sizeof big);
  EXPECT_EQ(big[0], -9000000000000000000);
  EXPECT_EQ(big[3], 9000000000000000000);
  EXPECT_EQ(wf.at("mask").dtype, DType::U8);

  const auto info = henav::ssc::read_model_info(wf.metadata());
  EXPECT_EQ(info.arch, "tiny");
  EXPECT_EQ(info.exporter, "henav_weights.py 1.0");
  EXPECT_TRUE(info.has_grid_origin);
  EXPECT_EQ(info.grid_origin[1], -0.8);
  EXPECT_EQ(wf.metadata().at("test.i64").as_i64(), -42);
  EXPECT_EQ(wf.metadata().at("test.unicode").as_string(), "voxel \xc3\xbc \xe2\x82\xac");
  EXPECT_EQ(wf.metadata().at("henav.class_names").as_string_array().size(), 3u);
}

TEST(WeightsPython, CxxTestWriterProducesTheSameBytes) {
  const WeightFile wf = WeightFile::open(kFixture);
  const auto ours = python_fixture_writer().build().bytes;
  ASSERT_EQ(ours.size(), wf.header().file_size);
  std::vector<std::uint8_t> theirs(ours.size());
  std::FILE* f = std::fopen(kFixture.c_str(), "rb");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(std::fread(theirs.data(), 1, theirs.size(), f), theirs.size());
  std::fclose(f);
  for (std::size_t i = 0; i < ours.size(); ++i)
    ASSERT_EQ(ours[i], theirs[i]) << "first difference at byte " << i;
}

}  // namespace
