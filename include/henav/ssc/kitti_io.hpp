#pragma once
// SemanticKITTI SSC file formats (lbscnet-spec.md §5), little-endian, voxels in flat x-y-z order
// (index = (x * Y + y) * Z + z; 256 x 256 x 32 on the official grid):
//  * voxels/*.bin, *.invalid, *.occluded: bit-packed occupancy, byte j bit 7 (MSB) = voxel 8j,
//    ..., bit 0 = voxel 8j + 7. Read as one uint8 per voxel (0 or 1).
//  * voxels/*.label: uint16 per voxel, raw SemanticKITTI ids (0 = empty, no instance bits);
//    LMSCNet's *.label_1_{2,4,8} hold train ids on a grid divided by 2, 4 or 8.
//  * velodyne/*.bin: float32 x 4 (x, y, z, remission) per point; labels/*.label: uint32 per point.
// The learning map (raw id -> train id) is the semantic-kitti-api one; the completion variant
// maps everything that becomes 0 to 255 (ignored) except raw 0, which stays empty.
// Every reader checks the file size against the grid first and throws henav::Error (IoError when
// the file cannot be opened or read, Truncated / ShapeMismatch when its size is wrong); nothing
// is returned half-read. Writers throw IoError.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "henav/export.hpp"

namespace henav::ssc::kitti {

struct GridSize {
  int x = 256, y = 256, z = 32;
  std::size_t count() const { return static_cast<std::size_t>(x) * y * z; }
  std::size_t index(int ix, int iy, int iz) const {
    return (static_cast<std::size_t>(ix) * y + iy) * z + iz;
  }
  // The grid divided by `factor` on every axis (LMSCNet's 1_2, 1_4, 1_8 labels).
  GridSize scaled_down(int factor) const { return {x / factor, y / factor, z / factor}; }
};

inline constexpr std::uint16_t kIgnoreLabel = 255;
inline constexpr int kNumClasses = 20;  // train ids 0 (empty) .. 19

// Bit-packed grids (.bin, .invalid, .occluded). The voxel count must be a multiple of 8.
HENAV_API std::vector<std::uint8_t> read_bits(const std::string& path, const GridSize& grid = {});
HENAV_API void write_bits(const std::string& path, const std::vector<std::uint8_t>& voxels, const GridSize& grid = {});
// Packing in memory (the same bit order); voxels are 0 or non-zero.
HENAV_API std::vector<std::uint8_t> pack_bits(const std::vector<std::uint8_t>& voxels);
HENAV_API std::vector<std::uint8_t> unpack_bits(const std::vector<std::uint8_t>& bytes, std::size_t voxel_count);

// uint16 grids (.label, .label_1_N).
HENAV_API std::vector<std::uint16_t> read_labels(const std::string& path, const GridSize& grid = {});
HENAV_API void write_labels(const std::string& path, const std::vector<std::uint16_t>& labels, const GridSize& grid = {});

// velodyne/*.bin: flat x, y, z, remission per point (size = 4 * points).
HENAV_API std::vector<float> read_scan(const std::string& path);
HENAV_API void write_scan(const std::string& path, const std::vector<float>& xyzr);

// labels/*.label: uint32 per point of the scan, low 16 bits semantic id, high 16 bits instance.
HENAV_API std::vector<std::uint32_t> read_point_labels(const std::string& path);
HENAV_API void write_point_labels(const std::string& path, const std::vector<std::uint32_t>& labels);

// Raw id -> train id (unknown ids -> 0). completion: the completion variant (0 -> 255 unless raw 0).
HENAV_API std::uint16_t to_train_id(std::uint16_t raw, bool completion = true) noexcept;
// Train id (0..19) -> raw id, as predictions are written for the official tool; others -> 0.
HENAV_API std::uint16_t to_raw_id(std::uint16_t train) noexcept;
HENAV_API std::vector<std::uint16_t> to_train_ids(const std::vector<std::uint16_t>& raw, bool completion = true);

}  // namespace henav::ssc::kitti
