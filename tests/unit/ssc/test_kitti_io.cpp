#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <fstream>
#include <string>
#include <vector>

#include "henav/core/error.hpp"
#include "henav/ssc/kitti_io.hpp"

namespace fs = std::filesystem;
using henav::Error;
using henav::ErrorCode;
namespace kitti = henav::ssc::kitti;

namespace {

class KittiIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("henav_kitti_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                                        "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  void write_raw(const std::string& name, const std::vector<unsigned char>& bytes) const {
    std::ofstream out(path(name), std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  }
  std::vector<unsigned char> read_raw(const std::string& name) const {
    std::ifstream in(path(name), std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }
  ErrorCode code_of(const std::function<void()>& f) const {
    try {
      f();
    } catch (const Error& e) {
      return e.code();
    }
    ADD_FAILURE() << "no henav::Error thrown";
    return ErrorCode::Internal;
  }
  fs::path dir_;
};

const kitti::GridSize kSmall{4, 4, 2};  // 32 voxels = 4 bytes packed

}  // namespace

TEST(KittiBits, MsbIsTheFirstVoxel) {
  std::vector<std::uint8_t> v(16, 0);
  v[0] = 1;   // byte 0 bit 7
  v[7] = 1;   // byte 0 bit 0
  v[9] = 1;   // byte 1 bit 6
  const auto bytes = kitti::pack_bits(v);
  ASSERT_EQ(bytes.size(), 2u);
  EXPECT_EQ(bytes[0], 0x81);
  EXPECT_EQ(bytes[1], 0x40);
  EXPECT_EQ(kitti::unpack_bits(bytes, 16), v);
}

TEST(KittiBits, FlatIndexIsXYZ) {
  const kitti::GridSize g;  // 256 x 256 x 32
  EXPECT_EQ(g.count(), 2097152u);
  EXPECT_EQ(g.index(1, 0, 0), 8192u);
  EXPECT_EQ(g.index(0, 1, 0), 32u);
  EXPECT_EQ(g.index(0, 0, 1), 1u);
  EXPECT_EQ(g.scaled_down(8).count(), 32u * 32u * 4u);
}

TEST_F(KittiIo, BitsRoundTripAndSize) {
  std::vector<std::uint8_t> v(kSmall.count());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = (i * 7 + 3) % 5 == 0;
  kitti::write_bits(path("a.bin"), v, kSmall);
  EXPECT_EQ(read_raw("a.bin").size(), 4u);
  EXPECT_EQ(kitti::read_bits(path("a.bin"), kSmall), v);
}

TEST_F(KittiIo, WrongSizesAreSpecificErrors) {
  write_raw("short.bin", {1, 2, 3});
  write_raw("long.bin", {1, 2, 3, 4, 5});
  EXPECT_EQ(code_of([&] { kitti::read_bits(path("short.bin"), kSmall); }), ErrorCode::Truncated);
  EXPECT_EQ(code_of([&] { kitti::read_bits(path("long.bin"), kSmall); }), ErrorCode::ShapeMismatch);
  EXPECT_EQ(code_of([&] { kitti::read_bits(path("missing.bin"), kSmall); }), ErrorCode::IoError);
  EXPECT_EQ(code_of([&] { kitti::read_labels(path("short.bin"), kSmall); }), ErrorCode::Truncated);
  write_raw("scan.bin", std::vector<unsigned char>(20, 0));
  EXPECT_EQ(code_of([&] { kitti::read_scan(path("scan.bin")); }), ErrorCode::Truncated);
  EXPECT_EQ(code_of([&] { kitti::write_bits(path("x.bin"), std::vector<std::uint8_t>(31), kSmall); }),
            ErrorCode::InvalidArgument);
  EXPECT_EQ(code_of([&] { kitti::read_bits(path("long.bin"), kitti::GridSize{3, 1, 1}); }), ErrorCode::InvalidArgument);
}

TEST_F(KittiIo, LabelsAreLittleEndianUint16) {
  std::vector<std::uint16_t> labels(kSmall.count(), 0);
  labels[0] = 0x0102;
  labels[31] = 259;
  kitti::write_labels(path("a.label"), labels, kSmall);
  const auto raw = read_raw("a.label");
  ASSERT_EQ(raw.size(), 64u);
  EXPECT_EQ(raw[0], 0x02);
  EXPECT_EQ(raw[1], 0x01);
  EXPECT_EQ(raw[62], 259 & 0xFF);
  EXPECT_EQ(raw[63], 1);
  EXPECT_EQ(kitti::read_labels(path("a.label"), kSmall), labels);
}

TEST_F(KittiIo, ScanRoundTrip) {
  const std::vector<float> xyzr = {1.5f, -2.25f, 0.125f, 0.5f, 10.f, 20.f, -1.f, 0.f};
  kitti::write_scan(path("s.bin"), xyzr);
  EXPECT_EQ(read_raw("s.bin").size(), 32u);
  EXPECT_EQ(kitti::read_scan(path("s.bin")), xyzr);
  kitti::write_scan(path("empty.bin"), {});
  EXPECT_TRUE(kitti::read_scan(path("empty.bin")).empty());
}

TEST_F(KittiIo, PointLabelsAreLittleEndianUint32) {
  const std::vector<std::uint32_t> labels = {0x00010028u, 5u};  // instance 1, class 40
  kitti::write_point_labels(path("p.label"), labels);
  const auto raw = read_raw("p.label");
  ASSERT_EQ(raw.size(), 8u);
  EXPECT_EQ(raw[0], 0x28);
  EXPECT_EQ(raw[2], 0x01);
  EXPECT_EQ(kitti::read_point_labels(path("p.label")), labels);
  write_raw("bad.label", {1, 2, 3});
  EXPECT_EQ(code_of([&] { kitti::read_point_labels(path("bad.label")); }), ErrorCode::Truncated);
}

TEST(KittiLearningMap, SemanticKittiApiTable) {
  EXPECT_EQ(kitti::to_train_id(0), 0);
  EXPECT_EQ(kitti::to_train_id(10), 1);
  EXPECT_EQ(kitti::to_train_id(252), 1);
  EXPECT_EQ(kitti::to_train_id(259), 5);
  EXPECT_EQ(kitti::to_train_id(40), 9);
  EXPECT_EQ(kitti::to_train_id(60), 9);
  EXPECT_EQ(kitti::to_train_id(81), 19);
  // Completion variant: outlier / other-structure / other-object / unknown ids are ignored.
  EXPECT_EQ(kitti::to_train_id(1), 255);
  EXPECT_EQ(kitti::to_train_id(52), 255);
  EXPECT_EQ(kitti::to_train_id(99), 255);
  EXPECT_EQ(kitti::to_train_id(2), 255);
  EXPECT_EQ(kitti::to_train_id(4000), 255);
  // Plain learning map: they are empty.
  EXPECT_EQ(kitti::to_train_id(1, false), 0);
  EXPECT_EQ(kitti::to_train_id(4000, false), 0);
  for (std::uint16_t c = 0; c < kitti::kNumClasses; ++c) EXPECT_EQ(kitti::to_train_id(kitti::to_raw_id(c)), c) << c;
  EXPECT_EQ(kitti::to_raw_id(5), 20);
  EXPECT_EQ(kitti::to_raw_id(255), 0);
  EXPECT_EQ(kitti::to_train_ids({0, 10, 1, 81}), (std::vector<std::uint16_t>{0, 1, 255, 19}));
}
