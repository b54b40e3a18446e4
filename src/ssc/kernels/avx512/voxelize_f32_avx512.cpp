// AVX-512 Voxelizer fast path (see sparse_voxelize.cpp for the portable one and the reference):
// 16 points per step. Every comparison, division, product and truncation is the reference's own
// float operation (no FMA can form: no product feeds an add), so indices and keys are identical.
// This file's flags also give POPCNT to the bitmap rank helpers.
// GCC 12 flags its own AVX-512 cvtt intrinsics (_mm512_undefined inside) as maybe-uninitialized.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>

#include <cstdint>

#include "henav/ssc/detail/sparse_kernels.hpp"

namespace henav::ssc::detail {

std::size_t voxelize_keys_f32_avx512(const VoxelizeKeyArgs& a, const float* points, std::size_t n, float* t,
                                     std::int32_t* kept, std::uint32_t* const* keys) noexcept {
  const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512 zero = _mm512_setzero_ps();
  float* tx = t;
  float* ty = t + n;
  float* tz = t + 2 * n;
  std::size_t w = 0;
  for (std::size_t i = 0; i < n; i += 16) {
    const std::size_t left = n - i;
    const __mmask16 valid = left >= 16 ? static_cast<__mmask16>(0xFFFF) : static_cast<__mmask16>((1u << left) - 1u);
    const __m512i idx = _mm512_add_epi32(_mm512_set1_epi32(static_cast<std::int32_t>(i)), lane);
    const __m512i off = _mm512_slli_epi32(lane, 2);  // row stride 4 floats
    const float* p = points + 4 * i;
    const __m512 x = _mm512_mask_i32gather_ps(zero, valid, off, p, 4);
    const __m512 y = _mm512_mask_i32gather_ps(zero, valid, off, p + 1, 4);
    const __m512 z = _mm512_mask_i32gather_ps(zero, valid, off, p + 2, 4);
    __mmask16 keep = valid;
    keep &= _mm512_cmp_ps_mask(x, _mm512_set1_ps(a.lo[0]), _CMP_GT_OQ) & _mm512_cmp_ps_mask(x, _mm512_set1_ps(a.hi[0]), _CMP_LT_OQ);
    keep &= _mm512_cmp_ps_mask(y, _mm512_set1_ps(a.lo[1]), _CMP_GT_OQ) & _mm512_cmp_ps_mask(y, _mm512_set1_ps(a.hi[1]), _CMP_LT_OQ);
    keep &= _mm512_cmp_ps_mask(z, _mm512_set1_ps(a.lo[2]), _CMP_GT_OQ) & _mm512_cmp_ps_mask(z, _mm512_set1_ps(a.hi[2]), _CMP_LT_OQ);
    const __m512 vx = _mm512_div_ps(_mm512_sub_ps(x, _mm512_set1_ps(a.lim_min[0])), _mm512_set1_ps(a.span[0]));
    const __m512 vy = _mm512_div_ps(_mm512_sub_ps(y, _mm512_set1_ps(a.lim_min[1])), _mm512_set1_ps(a.span[1]));
    const __m512 vz = _mm512_div_ps(_mm512_sub_ps(z, _mm512_set1_ps(a.lim_min[2])), _mm512_set1_ps(a.span[2]));
    _mm512_mask_storeu_ps(tx + i, valid, vx);
    _mm512_mask_storeu_ps(ty + i, valid, vy);
    _mm512_mask_storeu_ps(tz + i, valid, vz);
    // Per scale: q = trunc(t * g) where kept so far (others get 0: nothing is undefined here,
    // but it keeps the keys small), inside when t * g >= 0 and q < g on every axis.
    __m512i key[kVoxelizeMaxFastScales];
    for (int s = 0; s < a.scales; ++s) {
      const VoxelizeKeyArgs::Scale& g = a.scale[s];
      const __m512 fx = _mm512_maskz_mul_ps(keep, vx, _mm512_set1_ps(g.g[0]));
      const __m512 fy = _mm512_maskz_mul_ps(keep, vy, _mm512_set1_ps(g.g[1]));
      const __m512 fz = _mm512_maskz_mul_ps(keep, vz, _mm512_set1_ps(g.g[2]));
      const __m512i qx = _mm512_cvttps_epi32(fx), qy = _mm512_cvttps_epi32(fy), qz = _mm512_cvttps_epi32(fz);
      keep &= _mm512_cmp_ps_mask(fx, zero, _CMP_GE_OQ) & _mm512_cmp_ps_mask(fy, zero, _CMP_GE_OQ) &
              _mm512_cmp_ps_mask(fz, zero, _CMP_GE_OQ);
      keep &= _mm512_cmplt_epu32_mask(qx, _mm512_set1_epi32(static_cast<std::int32_t>(g.dim[0]))) &
              _mm512_cmplt_epu32_mask(qy, _mm512_set1_epi32(static_cast<std::int32_t>(g.dim[1]))) &
              _mm512_cmplt_epu32_mask(qz, _mm512_set1_epi32(static_cast<std::int32_t>(g.dim[2])));
      const __m512i kxy = _mm512_add_epi32(_mm512_mullo_epi32(qx, _mm512_set1_epi32(static_cast<std::int32_t>(g.dim[1]))), qy);
      key[s] = _mm512_add_epi32(_mm512_mullo_epi32(kxy, _mm512_set1_epi32(static_cast<std::int32_t>(g.dim[2]))), qz);
    }
    _mm512_mask_compressstoreu_epi32(kept + w, keep, idx);
    for (int s = 0; s < a.scales; ++s) _mm512_mask_compressstoreu_epi32(keys[s] + w, keep, key[s]);
    w += static_cast<std::size_t>(_mm_popcnt_u32(keep));
  }
  return w;
}

std::uint32_t bitmap_ranks_popcnt(const std::uint64_t* bits, std::size_t words, std::uint32_t* ranks) noexcept {
  std::uint32_t total = 0;
  for (std::size_t w = 0; w < words; ++w) {
    ranks[w] = total;
    total += static_cast<std::uint32_t>(_mm_popcnt_u64(bits[w]));
  }
  return total;
}

void bitmap_rows_popcnt(const std::uint32_t* keys, std::size_t n, const std::uint64_t* bits, const std::uint32_t* ranks,
                        std::int32_t* rows) noexcept {
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t k = keys[i];
    if (i > 0 && k == keys[i - 1]) {  // consecutive points of one voxel (common in scans)
      rows[i] = rows[i - 1];
      continue;
    }
    const std::uint64_t below = bits[k >> 6] & ((std::uint64_t{1} << (k & 63)) - 1);
    rows[i] = static_cast<std::int32_t>(ranks[k >> 6] + static_cast<std::uint32_t>(_mm_popcnt_u64(below)));
  }
}

}  // namespace henav::ssc::detail
