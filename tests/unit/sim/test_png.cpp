#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "henav/core/error.hpp"
#include "henav/core/crc32.hpp"
#include "henav/sim/png.hpp"

using namespace henav::sim;

namespace {
std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

struct Decoded {
  std::uint32_t width = 0, height = 0;
  int colour_type = -1;
  std::vector<std::uint8_t> raw;  // inflated scanlines
  std::vector<std::string> chunks;
};

// Walks the chunks (verifying every CRC) and inflates the stored deflate blocks.
Decoded decode(const std::vector<std::uint8_t>& png) {
  Decoded d;
  static const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  EXPECT_EQ(std::memcmp(png.data(), sig, 8), 0);
  std::vector<std::uint8_t> z;
  std::size_t p = 8;
  while (p + 12 <= png.size()) {
    const std::uint32_t len = be32(&png[p]);
    const std::string type(reinterpret_cast<const char*>(&png[p + 4]), 4);
    EXPECT_EQ(henav::crc32(&png[p + 4], len + 4), be32(&png[p + 8 + len])) << type;
    d.chunks.push_back(type);
    if (type == "IHDR") {
      d.width = be32(&png[p + 8]);
      d.height = be32(&png[p + 12]);
      EXPECT_EQ(png[p + 16], 8);
      d.colour_type = png[p + 17];
    }
    if (type == "IDAT") z.insert(z.end(), png.begin() + static_cast<long>(p + 8), png.begin() + static_cast<long>(p + 8 + len));
    p += 12 + len;
  }
  EXPECT_EQ(p, png.size());
  EXPECT_EQ((z[0] * 256 + z[1]) % 31, 0);  // zlib header check
  std::size_t q = 2;
  for (;;) {
    const bool last = z[q] & 1;
    EXPECT_EQ((z[q] >> 1) & 3, 0);  // stored
    const std::size_t len = z[q + 1] | (z[q + 2] << 8);
    const std::size_t nlen = z[q + 3] | (z[q + 4] << 8);
    EXPECT_EQ(len ^ 0xFFFFu, nlen);
    d.raw.insert(d.raw.end(), z.begin() + static_cast<long>(q + 5), z.begin() + static_cast<long>(q + 5 + len));
    q += 5 + len;
    if (last) break;
  }
  EXPECT_EQ(be32(&z[q]), adler32(d.raw.data(), d.raw.size()));
  EXPECT_EQ(q + 4, z.size());
  return d;
}

std::vector<std::uint8_t> read(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
}  // namespace

TEST(Png, Adler32MatchesKnownValue) {
  const std::string w = "Wikipedia";
  EXPECT_EQ(adler32(reinterpret_cast<const std::uint8_t*>(w.data()), w.size()), 0x11E60398u);
}

TEST(Png, SmallRgbRoundTrip) {
  const std::vector<std::uint8_t> px = {255, 0, 0, 0, 255, 0, 0, 0, 255, 10, 20, 30, 40, 50, 60, 70, 80, 90};
  const Decoded d = decode(encode_png(3, 2, 3, px));
  EXPECT_EQ(d.width, 3u);
  EXPECT_EQ(d.height, 2u);
  EXPECT_EQ(d.colour_type, 2);
  ASSERT_EQ(d.raw.size(), 2u * (1 + 9));
  EXPECT_EQ(d.raw[0], 0);  // filter None
  EXPECT_EQ(std::vector<std::uint8_t>(d.raw.begin() + 1, d.raw.begin() + 10),
            std::vector<std::uint8_t>(px.begin(), px.begin() + 9));
  EXPECT_EQ((std::vector<std::string>{"IHDR", "IDAT", "IEND"}), d.chunks);
}

TEST(Png, LargeImageSpansSeveralStoredBlocks) {
  const int w = 300, h = 100;
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h * 3);
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint8_t>(i * 7);
  const Decoded d = decode(encode_png(w, h, 3, px));
  ASSERT_EQ(d.raw.size(), static_cast<std::size_t>(h) * (1 + 3 * w));
  for (int y = 0; y < h; ++y)
    ASSERT_EQ(0, std::memcmp(&d.raw[static_cast<std::size_t>(y) * (1 + 3 * w) + 1], &px[static_cast<std::size_t>(y) * 3 * w], 3 * w));
}

TEST(Png, DepthAndLabelPicturesAreWritten) {
  henav::DepthImage depth(64, 48);
  for (int v = 0; v < 48; ++v)
    for (int u = 0; u < 64; ++u) depth.at(u, v) = u < 8 ? 0.0f : 0.1f * u;
  const std::string dir = ::testing::TempDir();
  write_depth_png(depth, dir + "henav_depth.png", 5.0, DepthPalette::Colour);
  Decoded d = decode(read(dir + "henav_depth.png"));
  EXPECT_EQ(d.width, 64u);
  EXPECT_EQ(d.height, 48u);
  EXPECT_EQ(d.colour_type, 2);
  EXPECT_EQ(d.raw[1], 0);  // no return = black
  write_depth_png(depth, dir + "henav_depth_gray.png", 5.0, DepthPalette::Gray);
  d = decode(read(dir + "henav_depth_gray.png"));
  EXPECT_EQ(d.colour_type, 0);
  ASSERT_EQ(d.raw.size(), 48u * 65u);
  EXPECT_GT(d.raw[1 + 10], d.raw[1 + 60]);  // nearer is brighter
  std::vector<SemanticClass> labels(6, SemanticClass::Ring);
  write_label_png(labels, 3, 2, dir + "henav_labels.png");
  d = decode(read(dir + "henav_labels.png"));
  EXPECT_EQ(d.raw[1], class_colour(SemanticClass::Ring).r);
}

TEST(Png, ErrorsNameThePath) {
  EXPECT_THROW(encode_png(2, 2, 3, std::vector<std::uint8_t>(5)), henav::Error);
  try {
    write_png("/nonexistent-dir/x.png", 1, 1, 1, {0});
    FAIL();
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), henav::ErrorCode::IoError);
    EXPECT_EQ(e.context(), "/nonexistent-dir/x.png");
  }
}
