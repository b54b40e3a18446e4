#include "henav/ssc/kitti_io.hpp"

#include <cstring>
#include <fstream>
#include <sstream>

#include "henav/core/error.hpp"

namespace henav::ssc::kitti {
namespace {

// semantic-kitti-api learning_map (lbscnet-spec.md §5); ids not listed map to 0.
struct LearningMap {
  std::array<std::uint8_t, 260> to_train{};
  std::array<std::uint16_t, kNumClasses> to_raw{};
  LearningMap() {
    const std::pair<int, int> entries[] = {
        {0, 0},    {1, 0},    {52, 0},   {99, 0},   {10, 1},   {252, 1},  {11, 2},   {15, 3},
        {18, 4},   {258, 4},  {13, 5},   {16, 5},   {20, 5},   {256, 5},  {257, 5},  {259, 5},
        {30, 6},   {254, 6},  {31, 7},   {253, 7},  {32, 8},   {255, 8},  {40, 9},   {60, 9},
        {44, 10},  {48, 11},  {49, 12},  {50, 13},  {51, 14},  {70, 15},  {71, 16},  {72, 17},
        {80, 18},  {81, 19}};
    for (const auto& [raw, train] : entries) to_train[raw] = static_cast<std::uint8_t>(train);
    const std::uint16_t inv[kNumClasses] = {0, 10, 11, 15, 18, 20, 30, 31, 32, 40, 44, 48, 49, 50, 51, 70, 71, 72, 80, 81};
    for (int i = 0; i < kNumClasses; ++i) to_raw[i] = inv[i];
  }
};
const LearningMap& learning_map() {
  static const LearningMap m;
  return m;
}

std::vector<char> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw Error(ErrorCode::IoError, "cannot open " + path);
  const std::streamoff size = in.tellg();
  if (size < 0) throw Error(ErrorCode::IoError, "cannot read the size of " + path);
  std::vector<char> bytes(static_cast<std::size_t>(size));
  in.seekg(0);
  if (size > 0 && !in.read(bytes.data(), size)) throw Error(ErrorCode::IoError, "cannot read " + path);
  return bytes;
}

void write_file(const std::string& path, const void* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(ErrorCode::IoError, "cannot create " + path);
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out.flush()) throw Error(ErrorCode::IoError, "cannot write " + path);
}

void check_size(const std::string& path, std::size_t have, std::size_t want, const GridSize& g) {
  if (have == want) return;
  std::ostringstream msg;
  msg << path << ": " << have << " bytes, expected " << want << " for a " << g.x << " x " << g.y << " x " << g.z
      << " grid";
  throw Error(have < want ? ErrorCode::Truncated : ErrorCode::ShapeMismatch, msg.str());
}

void check_grid(const GridSize& g) {
  if (g.x <= 0 || g.y <= 0 || g.z <= 0) throw Error(ErrorCode::InvalidArgument, "grid size must be positive");
  if (g.count() % 8 != 0) throw Error(ErrorCode::InvalidArgument, "a bit-packed grid needs a multiple of 8 voxels");
}

// The format is little-endian; this library targets little-endian hosts only (see weights reader).
static_assert(sizeof(float) == 4, "float32 expected");

}  // namespace

std::vector<std::uint8_t> pack_bits(const std::vector<std::uint8_t>& voxels) {
  std::vector<std::uint8_t> bytes((voxels.size() + 7) / 8, 0);
  for (std::size_t i = 0; i < voxels.size(); ++i)
    if (voxels[i]) bytes[i / 8] |= static_cast<std::uint8_t>(0x80u >> (i % 8));
  return bytes;
}

std::vector<std::uint8_t> unpack_bits(const std::vector<std::uint8_t>& bytes, std::size_t voxel_count) {
  if (bytes.size() * 8 < voxel_count)
    throw Error(ErrorCode::Truncated, "bit-packed grid: " + std::to_string(bytes.size()) + " bytes for " +
                                          std::to_string(voxel_count) + " voxels");
  std::vector<std::uint8_t> voxels(voxel_count);
  for (std::size_t i = 0; i < voxel_count; ++i) voxels[i] = (bytes[i / 8] >> (7 - i % 8)) & 1u;
  return voxels;
}

std::vector<std::uint8_t> read_bits(const std::string& path, const GridSize& grid) {
  check_grid(grid);
  const std::vector<char> raw = read_file(path);
  check_size(path, raw.size(), grid.count() / 8, grid);
  return unpack_bits(std::vector<std::uint8_t>(raw.begin(), raw.end()), grid.count());
}

void write_bits(const std::string& path, const std::vector<std::uint8_t>& voxels, const GridSize& grid) {
  check_grid(grid);
  if (voxels.size() != grid.count())
    throw Error(ErrorCode::InvalidArgument, path + ": " + std::to_string(voxels.size()) + " voxels for a grid of " +
                                                std::to_string(grid.count()));
  const std::vector<std::uint8_t> bytes = pack_bits(voxels);
  write_file(path, bytes.data(), bytes.size());
}

std::vector<std::uint16_t> read_labels(const std::string& path, const GridSize& grid) {
  if (grid.x <= 0 || grid.y <= 0 || grid.z <= 0) throw Error(ErrorCode::InvalidArgument, "grid size must be positive");
  const std::vector<char> raw = read_file(path);
  check_size(path, raw.size(), grid.count() * 2, grid);
  std::vector<std::uint16_t> labels(grid.count());
  for (std::size_t i = 0; i < labels.size(); ++i)
    labels[i] = static_cast<std::uint16_t>(static_cast<unsigned char>(raw[2 * i]) |
                                           (static_cast<unsigned char>(raw[2 * i + 1]) << 8));
  return labels;
}

void write_labels(const std::string& path, const std::vector<std::uint16_t>& labels, const GridSize& grid) {
  if (labels.size() != grid.count())
    throw Error(ErrorCode::InvalidArgument, path + ": " + std::to_string(labels.size()) + " labels for a grid of " +
                                                std::to_string(grid.count()));
  std::vector<unsigned char> bytes(labels.size() * 2);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    bytes[2 * i] = static_cast<unsigned char>(labels[i] & 0xFF);
    bytes[2 * i + 1] = static_cast<unsigned char>(labels[i] >> 8);
  }
  write_file(path, bytes.data(), bytes.size());
}

std::vector<float> read_scan(const std::string& path) {
  const std::vector<char> raw = read_file(path);
  if (raw.size() % 16 != 0)
    throw Error(ErrorCode::Truncated, path + ": " + std::to_string(raw.size()) +
                                          " bytes is not a whole number of (x, y, z, remission) float32 points");
  std::vector<float> xyzr(raw.size() / 4);
  if (!raw.empty()) std::memcpy(xyzr.data(), raw.data(), raw.size());
  return xyzr;
}

void write_scan(const std::string& path, const std::vector<float>& xyzr) {
  if (xyzr.size() % 4 != 0) throw Error(ErrorCode::InvalidArgument, path + ": point data must be 4 floats per point");
  write_file(path, xyzr.data(), xyzr.size() * sizeof(float));
}

std::vector<std::uint32_t> read_point_labels(const std::string& path) {
  const std::vector<char> raw = read_file(path);
  if (raw.size() % 4 != 0)
    throw Error(ErrorCode::Truncated, path + ": " + std::to_string(raw.size()) + " bytes is not a whole number of uint32 labels");
  std::vector<std::uint32_t> labels(raw.size() / 4);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const auto* b = reinterpret_cast<const unsigned char*>(raw.data() + 4 * i);
    labels[i] = static_cast<std::uint32_t>(b[0]) | (static_cast<std::uint32_t>(b[1]) << 8) |
                (static_cast<std::uint32_t>(b[2]) << 16) | (static_cast<std::uint32_t>(b[3]) << 24);
  }
  return labels;
}

void write_point_labels(const std::string& path, const std::vector<std::uint32_t>& labels) {
  std::vector<unsigned char> bytes(labels.size() * 4);
  for (std::size_t i = 0; i < labels.size(); ++i)
    for (int k = 0; k < 4; ++k) bytes[4 * i + k] = static_cast<unsigned char>(labels[i] >> (8 * k));
  write_file(path, bytes.data(), bytes.size());
}

std::uint16_t to_train_id(std::uint16_t raw, bool completion) noexcept {
  const auto& lut = learning_map().to_train;
  const std::uint16_t train = raw < lut.size() ? lut[raw] : 0;
  if (completion && train == 0 && raw != 0) return kIgnoreLabel;
  return train;
}

std::uint16_t to_raw_id(std::uint16_t train) noexcept {
  return train < kNumClasses ? learning_map().to_raw[train] : 0;
}

std::vector<std::uint16_t> to_train_ids(const std::vector<std::uint16_t>& raw, bool completion) {
  std::vector<std::uint16_t> out(raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) out[i] = to_train_id(raw[i], completion);
  return out;
}

}  // namespace henav::ssc::kitti
