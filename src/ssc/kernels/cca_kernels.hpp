#pragma once
// Internal: the problem handed to the fused criss-cross attention kernels (one per ISA) and
// their entry points. Plain data only, safe to include from any translation unit.
#include <cstddef>

namespace henav::ssc::detail {

// Workspace layout (floats, 64-byte aligned, wp = row width padded to a multiple of 32, rs =
// cca_row_stride(wp) floats between the channel rows of a slab and between energy rows):
//   xs   [n*h][c][rs]       the input, row-major per image row ("HCW"), zero padded
//   qkv  [n*h][3][c][rs]    the projections per row, each slab padded to cca_slab_floats;
//                           after run the Q slab of each row holds the normalised aggregate
//                           (the query is dead by then)
//   tile per thread: [16][h + w][rs] energies (rows cca_energy_stride apart) + [16][wp]
//                    softmax reciprocals
struct CcaProblem {
  int n = 0, c = 0, h = 0, w = 0, wp = 0, rs = 0;
  const float* wqkv = nullptr;  // [3c][c]
  const float* bqkv = nullptr;  // [3c]
  const float* xs = nullptr;
  float* qkv = nullptr;
  float* tiles = nullptr;
  std::size_t tile_floats = 0;  // per thread
  int threads = 1;
};

inline constexpr int kCcaRowBlock = 16;

// Padding (floats, keeps 64-byte alignment) added to the Q/K/V slabs and to the energy rows of
// a tile. Unpadded, both strides are multiples of 64 KiB (C * wp * 4 bytes, (h + w) * wp * 4),
// so the query, key and energy rows a column kernel reads at once all map to the same L2 set
// (CCA_1, 1 thread: chunks alone 139-143 ms against 146-151 for the original in one run, chunks
// and padding 144-146 against 169-172 in another).
inline constexpr std::size_t kCcaPad = 64;

// Floats between consecutive channel rows (and energy rows). With wp a multiple of 32, wp floats
// are an even number of cache lines, so one strip's lines of all channels fell into 1/8 (wp
// 128) to 1/2 (wp 32) of the L1 and L2 sets; an odd number of lines spreads them over all sets.
inline int cca_row_stride(int wp) { return wp + 16; }

// Floats between the Q, K and V slabs of a row (and 3x that between rows).
inline std::size_t cca_slab_floats(int c, int rs) {
  return static_cast<std::size_t>(c) * static_cast<std::size_t>(rs) + kCcaPad;
}

// Floats between the energy rows of one tile.
inline std::size_t cca_energy_stride(int h, int w, int rs) {
  return static_cast<std::size_t>(h + w) * static_cast<std::size_t>(rs) + kCcaPad;
}

inline std::size_t cca_tile_floats(int h, int w, int rs) {
  return static_cast<std::size_t>(kCcaRowBlock) * (cca_energy_stride(h, w, rs) + static_cast<std::size_t>(rs));
}

void cca_f32_avx512_fused(const CcaProblem& p) noexcept;
void cca_f32_avx2_fused(const CcaProblem& p) noexcept;

}  // namespace henav::ssc::detail
