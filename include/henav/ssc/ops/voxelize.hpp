#pragma once
// Point cloud -> multi-scale voxel indices (LBSCNet preprocess "PPmodel", lbscnet-spec.md §1.2).
//
// Points are float32 rows (x, y, z, remission) in the LiDAR frame. A point is kept only if it is
// strictly inside (lim_min + crop_margin, lim_max - crop_margin) on every axis (SSC-RS's crop;
// HE-Nav's ROS copy disabled it, which lets indices go out of range). Per scale s the grid is
// floor(size / s) per axis and the index is trunc(((p - lim_min) / (lim_max - lim_min)) * grid)
// evaluated in float32 in exactly that order (no fast-math; parity with the PyTorch code).
// Unique voxels are sorted lexicographically by (b, x, y, z) as torch.unique(dim=0) does, with an
// inverse map point -> voxel row.
#include <array>
#include <cstdint>
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/sparse_tensor.hpp"

namespace henav::ssc {

struct HENAV_API VoxelizeParams {
  std::array<float, 3> lim_min{0.0f, -25.6f, -2.0f};
  std::array<float, 3> lim_max{51.2f, 25.6f, 4.4f};
  std::array<int, 3> size{256, 256, 32};  // voxels at scale 1 (x, y, z)
  float crop_margin = 1e-4f;
  std::vector<float> scales{0.5f, 1.0f, 2.0f, 4.0f, 8.0f};  // 6 is computed by the original but unused
  Status validate() const;  // names the bad field
};

struct VoxelScale {
  float scale = 1.0f;
  GridExtent extent;                // batch 1, floor(size / scale)
  std::vector<Coord> voxels;        // unique, sorted by (b, x, y, z)
  std::vector<std::int32_t> point_voxel;  // per kept point: row in `voxels`
};

struct Voxelization {
  std::vector<std::int32_t> kept;   // indices of the kept input points, ascending
  std::int64_t dropped = 0;         // points outside the cropped volume
  std::vector<VoxelScale> scales;   // in VoxelizeParams::scales order
};

class HENAV_API Voxelizer {
 public:
  explicit Voxelizer(VoxelizeParams params);  // throws henav::Error(InvalidArgument)

  // Reserves buffers for up to max_points points so run() does not allocate for such clouds.
  void prepare(const Context& ctx, std::size_t max_points);

  // points: n rows of (x, y, z, r). Throws henav::Error(InvalidInput) naming the first point with
  // a NaN or infinite value (before any output is written). Clouds above the prepared size still
  // work but allocate. The reference path (ctx.force_reference) quantises per scale and sorts
  // keys; the default path divides once per point and axis, marks a bitmap over each grid and
  // ranks it with popcounts (grids over 2^32 voxels use the reference). Both give identical
  // results. Hot class: run() allocates nothing for clouds up to the prepared size.
  const Voxelization& run(const float* points, std::size_t n);

  const Voxelization& result() const noexcept { return result_; }
  const VoxelizeParams& params() const noexcept { return params_; }
  // Index of a scale in params().scales, or -1.
  int scale_index(float scale) const noexcept;

 private:
  void run_reference(const float* points, std::size_t n);
  void run_fast(const float* points, std::size_t n);

  VoxelizeParams params_;
  bool reference_ = false;
  bool fast_ = true;  // every grid fits 32-bit keys, at most 8 scales
  bool avx512_ = false;
  Voxelization result_;
  // reference: 64-bit keys of the current scale and the sort buffer
  std::vector<std::uint64_t> keys_;
  std::vector<std::pair<std::uint64_t, std::int32_t>> sort_buf_;
  // fast: normalised positions (x | y | z, per input point), 32-bit keys per scale, one bitmap
  // per scale and the word ranks
  std::vector<float> t_;
  std::vector<std::vector<std::uint32_t>> keys32_;
  std::vector<std::vector<std::uint64_t>> bitmaps_;
  std::vector<std::uint32_t> ranks_;
};

}  // namespace henav::ssc
