#pragma once
// Internal kernel entry points of the sparse ops (no stability promise). Names follow
// <op>_<dtype>_<isa>[_<variant>].
#include <cstddef>
#include <cstdint>

#include "henav/ssc/rulebook.hpp"

namespace henav::ssc::detail {

struct SubmConvArgs {
  const Rulebook* rulebook = nullptr;
  std::int64_t rows = 0;
  int cin = 0, cout = 0;
  const float* weight = nullptr;  // [K^3][cin][cout]
  const float* bias = nullptr;    // [cout] or null
  const float* input = nullptr;   // [rows][cin]
  float* output = nullptr;        // [rows][cout]
  const float* residual = nullptr;  // [rows][cout] or null
  int activation = 0;             // Activation as int
  float negative_slope = 0.0f;
};

// Plain loops over the rulebook (the oracle).
void subm_conv3d_f32_ref(const SubmConvArgs& a) noexcept;
// Centre GEMM over all rows, then gather -> GEMM -> scatter-add per offset (Eigen). `gather` and
// `product` hold threads * chunk rows of cin / cout floats, chunk >= subm_conv3d_gemm_tile_rows().
std::int64_t subm_conv3d_gemm_tile_rows() noexcept;
void subm_conv3d_f32_gemm(const SubmConvArgs& a, int threads, float* gather, float* product,
                          std::int64_t chunk) noexcept;
// AVX-512 (cout % 16 == 0 only): same schedule, implicit gather, 4 pairs x 64 channels in
// registers. Only call it when the CPU has AVX-512 (Context::isa()).
void subm_conv3d_f32_avx512(const SubmConvArgs& a, int threads) noexcept;
// y[r][0..out) = act(x[r][0..in) . wt[.][o] + b[o]) for `rows` rows (strides ldx, ldy); wt is
// [in][out] (transposed PyTorch weight); act 0 = none, 1 = ReLU, 2 = sigmoid (vector exp, ~1 ulp).
// AVX-512 CPUs only.
void linear_rows_f32_avx512(const float* x, std::int64_t ldx, int in, const float* wt, const float* b, int out,
                            float* y, std::int64_t ldy, std::int64_t rows, int act) noexcept;

// Voxelizer fast path (include/henav/ssc/ops/voxelize.hpp). Per input point: crop test
// lo < p < hi, t = (p - lim_min) / span written to t (x | y | z blocks of n floats); per scale
// q = trunc(t * g), inside when t * g >= 0 and q < dim, key (qx * dim_y + qy) * dim_z + qz. Points
// inside every scale go to `kept` (ascending input index) with their keys in keys[s]; returns
// how many. Identical to the reference's per-scale float formula.
inline constexpr int kVoxelizeMaxFastScales = 8;
struct VoxelizeKeyArgs {
  float lo[3], hi[3], lim_min[3], span[3];
  struct Scale {
    float g[3];
    std::uint32_t dim[3];
  } scale[kVoxelizeMaxFastScales];
  int scales = 0;
};
std::size_t voxelize_keys_f32_portable(const VoxelizeKeyArgs& a, const float* points, std::size_t n, float* t,
                                       std::int32_t* kept, std::uint32_t* const* keys) noexcept;
// AVX-512 CPUs only.
std::size_t voxelize_keys_f32_avx512(const VoxelizeKeyArgs& a, const float* points, std::size_t n, float* t,
                                     std::int32_t* kept, std::uint32_t* const* keys) noexcept;
// Bitmap ranks with the POPCNT instruction (AVX-512 CPUs only): ranks[w] = set bits before word
// w (returns the total); rows[i] = set bits before key i.
std::uint32_t bitmap_ranks_popcnt(const std::uint64_t* bits, std::size_t words, std::uint32_t* ranks) noexcept;
void bitmap_rows_popcnt(const std::uint32_t* keys, std::size_t n, const std::uint64_t* bits, const std::uint32_t* ranks,
                        std::int32_t* rows) noexcept;

}  // namespace henav::ssc::detail

namespace henav::ssc::detail {
// NCHW [B][C][extent.y][extent.x] max over z; empty columns 0.
void bev_max_projection_f32_ref(const CoordSet& cs, const float* feat, int channels, float* out) noexcept;
}  // namespace henav::ssc::detail
