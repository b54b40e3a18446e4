#pragma once
// Internal: the problem handed to the fused criss-cross attention kernels (one per ISA) and
// their entry points. Plain data only, safe to include from any translation unit.
#include <cstddef>

namespace henav::ssc::detail {

// Workspace layout (floats, 64-byte aligned, wp = row width padded to a multiple of 32):
//   xs   [n*h][c][wp]       the input, row-major per image row ("HCW"), zero padded
//   qkv  [n*h][3][c][wp]    the projections per row; after run the Q slab of each row holds
//                           the normalised aggregate (the query is dead by then)
//   tile per thread: [16][h + w][wp] energies + [16][wp] softmax reciprocals
struct CcaProblem {
  int n = 0, c = 0, h = 0, w = 0, wp = 0;
  const float* wqkv = nullptr;  // [3c][c]
  const float* bqkv = nullptr;  // [3c]
  const float* xs = nullptr;
  float* qkv = nullptr;
  float* tiles = nullptr;
  std::size_t tile_floats = 0;  // per thread
  int threads = 1;
};

inline constexpr int kCcaRowBlock = 16;

inline std::size_t cca_tile_floats(int h, int w, int wp) {
  return static_cast<std::size_t>(kCcaRowBlock) * (static_cast<std::size_t>(h + w) + 1) * wp;
}

void cca_f32_avx512_fused(const CcaProblem& p) noexcept;
void cca_f32_avx2_fused(const CcaProblem& p) noexcept;

}  // namespace henav::ssc::detail
