#include "henav/sim/png.hpp"

#include "henav/core/crc32.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>

#include "henav/core/error.hpp"

namespace henav::sim {

namespace {


void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  out.push_back(static_cast<std::uint8_t>(v >> 24));
  out.push_back(static_cast<std::uint8_t>(v >> 16));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
  out.push_back(static_cast<std::uint8_t>(v));
}

void put_chunk(std::vector<std::uint8_t>& out, const char* type, const std::vector<std::uint8_t>& data) {
  put_u32(out, static_cast<std::uint32_t>(data.size()));
  const std::size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data.begin(), data.end());
  put_u32(out, crc32(out.data() + start, out.size() - start));
}

void write_file(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw Error(ErrorCode::IoError, "cannot open for writing", path);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  f.close();
  if (!f) throw Error(ErrorCode::IoError, "write failed", path);
}

// Near red -> yellow -> green -> cyan -> far blue.
Rgb depth_colour(double x) {
  static const double stops[5][3] = {{220, 30, 30}, {240, 220, 40}, {40, 190, 60}, {40, 190, 220}, {30, 40, 200}};
  x = std::clamp(x, 0.0, 1.0) * 4.0;
  const int i = std::min(3, static_cast<int>(x));
  const double f = x - i;
  auto mix = [&](int c) { return static_cast<std::uint8_t>(std::lround(stops[i][c] + f * (stops[i + 1][c] - stops[i][c]))); };
  return {mix(0), mix(1), mix(2)};
}

}  // namespace

std::uint32_t adler32(const std::uint8_t* data, std::size_t size, std::uint32_t adler) noexcept {
  std::uint32_t a = adler & 0xFFFFu, b = adler >> 16;
  for (std::size_t i = 0; i < size; ++i) {
    a = (a + data[i]) % 65521u;
    b = (b + a) % 65521u;
  }
  return (b << 16) | a;
}

std::vector<std::uint8_t> encode_png(int width, int height, int channels, const std::vector<std::uint8_t>& pixels) {
  if (width <= 0 || height <= 0 || (channels != 1 && channels != 3))
    throw Error(ErrorCode::InvalidArgument, "need width, height > 0 and 1 or 3 channels", "encode_png");
  const std::size_t row = static_cast<std::size_t>(width) * channels;
  if (pixels.size() != row * height)
    throw Error(ErrorCode::InvalidArgument,
                "pixels has " + std::to_string(pixels.size()) + " bytes, expected " + std::to_string(row * height),
                "encode_png");
  std::vector<std::uint8_t> out = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  std::vector<std::uint8_t> ihdr;
  put_u32(ihdr, static_cast<std::uint32_t>(width));
  put_u32(ihdr, static_cast<std::uint32_t>(height));
  ihdr.insert(ihdr.end(), {8, static_cast<std::uint8_t>(channels == 1 ? 0 : 2), 0, 0, 0});
  put_chunk(out, "IHDR", ihdr);
  // Raw scanlines, each with filter byte 0 (None).
  std::vector<std::uint8_t> raw;
  raw.reserve((row + 1) * height);
  for (int y = 0; y < height; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), pixels.begin() + static_cast<std::ptrdiff_t>(row * y),
               pixels.begin() + static_cast<std::ptrdiff_t>(row * (y + 1)));
  }
  // zlib stream of stored (uncompressed) deflate blocks.
  std::vector<std::uint8_t> z = {0x78, 0x01};
  constexpr std::size_t kBlock = 65535;
  std::size_t pos = 0;
  do {
    const std::size_t len = std::min(kBlock, raw.size() - pos);
    const bool last = pos + len == raw.size();
    z.push_back(last ? 1 : 0);
    z.push_back(static_cast<std::uint8_t>(len & 0xFF));
    z.push_back(static_cast<std::uint8_t>(len >> 8));
    z.push_back(static_cast<std::uint8_t>(~len & 0xFF));
    z.push_back(static_cast<std::uint8_t>((~len >> 8) & 0xFF));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(pos),
             raw.begin() + static_cast<std::ptrdiff_t>(pos + len));
    pos += len;
  } while (pos < raw.size());
  put_u32(z, adler32(raw.data(), raw.size()));
  put_chunk(out, "IDAT", z);
  put_chunk(out, "IEND", {});
  return out;
}

void write_png(const std::string& path, int width, int height, int channels, const std::vector<std::uint8_t>& pixels) {
  write_file(path, encode_png(width, height, channels, pixels));
}

void write_depth_png(const DepthImage& depth, const std::string& path, double max_range, DepthPalette palette) {
  if (!(max_range > 0.0)) throw Error(ErrorCode::InvalidArgument, "max_range must be > 0", "write_depth_png");
  const std::size_t n = static_cast<std::size_t>(depth.width) * depth.height;
  if (depth.depth.size() != n) throw Error(ErrorCode::InvalidArgument, "depth size mismatch", "write_depth_png");
  const int ch = palette == DepthPalette::Gray ? 1 : 3;
  std::vector<std::uint8_t> px(n * ch, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const double d = depth.depth[i];
    if (!(d > 0.0)) continue;
    const double x = d / max_range;
    if (ch == 1) {
      px[i] = static_cast<std::uint8_t>(std::lround(255.0 - 215.0 * std::clamp(x, 0.0, 1.0)));  // far stays visible
    } else {
      const Rgb c = depth_colour(x);
      px[3 * i] = c.r;
      px[3 * i + 1] = c.g;
      px[3 * i + 2] = c.b;
    }
  }
  write_png(path, depth.width, depth.height, ch, px);
}

void write_label_png(const std::vector<SemanticClass>& labels, int width, int height, const std::string& path) {
  if (width <= 0 || height <= 0 || labels.size() != static_cast<std::size_t>(width) * height)
    throw Error(ErrorCode::InvalidArgument, "labels size does not match width x height", "write_label_png");
  std::vector<std::uint8_t> px(labels.size() * 3, 0);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] == SemanticClass::Empty) continue;
    const Rgb c = class_colour(labels[i]);
    px[3 * i] = c.r;
    px[3 * i + 1] = c.g;
    px[3 * i + 2] = c.b;
  }
  write_png(path, width, height, 3, px);
}

}  // namespace henav::sim
