#pragma once
// Shape tables shared by the dense-kernel unit tests and benchmarks, plus small helpers
// (seeded random fill, aligned buffers, error metrics). Real shapes follow lbscnet-spec
// 2.2 / 2.3 (batch 1).
#include "test_seed.hpp"
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "henav/ssc/detail/aligned.hpp"
#include "henav/ssc/tensor.hpp"

namespace henav::ssc::testing {

struct Conv2dCase {
  const char* name;
  int cin, cout, h, w, kernel, padding, dilation;
  bool real;   // an LBSCNet layer at its real size
  bool large;  // too large for the reference in unit tests (benchmarks only)
};

// clang-format off
inline const std::vector<Conv2dCase>& conv2d_cases() {
  static const std::vector<Conv2dCase> cases = {
    // tiny / odd / channel counts that are not multiples of 16 / boundaries
    {"tiny_1to1_1x1",        1,   1,   1,   1, 3, 1, 1, false, false},
    {"odd_3to5_7x9",         3,   5,   7,   9, 3, 1, 1, false, false},
    {"odd_20to37_13x11",    20,  37,  13,  11, 3, 1, 1, false, false},
    {"rows_17to33_2x31",    17,  33,   2,  31, 3, 1, 1, false, false},
    {"col_16to16_29x1",     16,  16,  29,   1, 3, 1, 1, false, false},
    {"ob3_48to48_9x27",     48,  48,   9,  27, 3, 1, 1, false, false},
    {"ob5_32to80_6x14",     32,  80,   6,  14, 3, 1, 1, false, false},
    {"dil2_16to32_11x13",   16,  32,  11,  13, 3, 2, 2, false, false},
    {"k5_8to24_10x10",       8,  24,  10,  10, 5, 2, 1, false, false},
    {"k3_nopad_16to16_8x9", 16,  16,   8,   9, 3, 0, 1, false, false},
    {"k1_7to19_5x5",         7,  19,   5,   5, 1, 0, 1, false, false},
    {"k1_64to130_9x31",     64, 130,   9,  31, 1, 0, 1, false, false},
    // real LBSCNet channel counts at reduced resolution (reference affordable)
    {"up1a_1024to512_6x6", 1024, 512,   6,   6, 3, 1, 1, false, false},
    {"up4a_192to128_12x20", 192, 128,  12,  20, 3, 1, 1, false, false},
    {"outc_128to640_8x40",  128, 640,   8,  40, 1, 0, 1, false, false},
    // real LBSCNet BEV U-Net layers (lbscnet-spec 2.3)
    {"down4_512to512_16x16", 512, 512,  16,  16, 3, 1, 1, true, false},
    {"down3b_512to512_32x32", 512, 512, 32,  32, 3, 1, 1, true, true},
    {"down2b_256to256_64x64", 256, 256, 64,  64, 3, 1, 1, true, true},
    {"down1b_128to128_128x128", 128, 128, 128, 128, 3, 1, 1, true, true},
    {"inc_64to64_256x256",   64,  64, 256, 256, 3, 1, 1, true, true},
    {"up1a_1024to512_32x32", 1024, 512, 32, 32, 3, 1, 1, true, true},
    {"up2a_768to256_64x64", 768, 256,  64,  64, 3, 1, 1, true, true},
    {"up3a_384to128_128x128", 384, 128, 128, 128, 3, 1, 1, true, true},
    {"up4a_192to128_256x256", 192, 128, 256, 256, 3, 1, 1, true, true},
    {"up4b_128to128_256x256", 128, 128, 256, 256, 3, 1, 1, true, true},
    {"outc_1x1_128to640_256x256", 128, 640, 256, 256, 1, 0, 1, true, true},
    {"bev1_1x1_256to128_128x128", 256, 128, 128, 128, 1, 0, 1, true, true},
    {"cca1_qkv_1x1_256to256_128x128", 256, 256, 128, 128, 1, 0, 1, true, true},
  };
  return cases;
}

struct Conv3dCase {
  const char* name;
  int cin, cout, d, h, w, kernel, padding, dilation;
  bool real, large;
};

inline const std::vector<Conv3dCase>& conv3d_cases() {
  static const std::vector<Conv3dCase> cases = {
    {"tiny_1to1_1x1x1",      1,  1,  1,   1,   1, 3, 1, 1, false, false},
    {"odd_3to5_3x5x7",       3,  5,  3,   5,   7, 3, 1, 1, false, false},
    {"odd_20to19_4x6x9",    20, 19,  4,   6,   9, 3, 1, 1, false, false},
    {"b1_16to16_5x9x30",    16, 16,  5,   9,  30, 3, 1, 1, false, false},
    {"b2_16to32_4x8x13",    16, 32,  4,   8,  13, 3, 1, 1, false, false},
    {"b3_32to64_d2_4x8x8",  32, 64,  4,   8,   8, 3, 2, 2, false, false},
    {"k1_16to32_3x4x5",     16, 32,  3,   4,   5, 1, 0, 1, false, false},
    {"block3b_64to64_d2_4x32x32", 64, 64, 4, 32, 32, 3, 2, 2, true, false},
    {"block1_16to16_16x128x128", 16, 16, 16, 128, 128, 3, 1, 1, true, true},
    {"block2a_16to32_8x64x64",   16, 32,  8,  64,  64, 3, 1, 1, true, true},
    {"block2b_32to32_8x64x64",   32, 32,  8,  64,  64, 3, 1, 1, true, true},
    {"block3a_32to64_d2_4x32x32", 32, 64, 4,  32,  32, 3, 2, 2, true, true},
  };
  return cases;
}

struct BinaryConvCase {
  const char* name;
  int cout, d, h, w, kernel, stride, padding;
  double occupancy;
  bool real, large;
};

inline const std::vector<BinaryConvCase>& binary_conv_cases() {
  static const std::vector<BinaryConvCase> cases = {
    {"tiny_1x1x1",        16,  1,   1,   1, 7, 2, 3, 1.0, false, false},
    {"odd_5x9x13",        16,  5,   9,  13, 7, 2, 3, 0.3, false, false},
    {"c20_8x16x70",       20,  8,  16,  70, 7, 2, 3, 0.1, false, false},
    {"k3s1_6x7x8",        16,  6,   7,   8, 3, 1, 1, 0.5, false, false},
    {"quarter_16x64x64",  16, 16,  64,  64, 7, 2, 3, 0.05, false, false},
    {"in_layer_32x256x256", 16, 32, 256, 256, 7, 2, 3, 0.05, true, true},
  };
  return cases;
}
// clang-format on

// ---- helpers ----

// Seed from HENAV_TEST_SEED (tests print it on failure), default 20240917.
inline std::uint32_t test_seed() {
  return static_cast<std::uint32_t>(henav_test::seed_from_env(20240917u));
}

inline std::vector<float> random_vector(std::size_t n, std::mt19937& rng, float lo = -1.0f,
                                        float hi = 1.0f) {
  std::uniform_real_distribution<float> d(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

// An owned, 64-byte aligned dense tensor.
struct DenseBuffer {
  detail::AlignedFloats data;
  TensorView view;
  DenseBuffer(Layout layout, Shape shape)
      : data(static_cast<std::size_t>(storage_floats(layout, shape)), 0.0f),
        view(data.data(), layout, shape) {}
};

inline void fill_random(const TensorView& t, std::mt19937& rng, float lo = -1.0f, float hi = 1.0f) {
  std::uniform_real_distribution<float> d(lo, hi);
  const Shape s = t.shape();
  fill(t, 0.0f);
  for (int n = 0; n < s.n; ++n)
    for (int c = 0; c < s.c; ++c)
      for (int z = 0; z < s.d; ++z)
        for (int y = 0; y < s.h; ++y)
          for (int x = 0; x < s.w; ++x) t.at(n, c, z, y, x) = d(rng);
}

struct ErrorStats {
  double max_abs = 0, scale = 0, nmse = 0;
  std::int64_t nonfinite = 0;
  std::string str() const {
    return "max_abs=" + std::to_string(max_abs) + " scale=" + std::to_string(scale) +
           " nmse=" + std::to_string(nmse) + " nonfinite=" + std::to_string(nonfinite);
  }
};

// Compares logical elements of two tensors of equal shape (any layouts).
inline ErrorStats compare(const TensorView& ref, const TensorView& got) {
  ErrorStats e;
  double num = 0, den = 0;
  const Shape s = ref.shape();
  for (int n = 0; n < s.n; ++n)
    for (int c = 0; c < s.c; ++c)
      for (int z = 0; z < s.d; ++z)
        for (int y = 0; y < s.h; ++y)
          for (int x = 0; x < s.w; ++x) {
            const double r = ref.at(n, c, z, y, x), g = got.at(n, c, z, y, x);
            if (!std::isfinite(g)) ++e.nonfinite;
            e.max_abs = std::max(e.max_abs, std::abs(r - g));
            e.scale = std::max(e.scale, std::abs(r));
            num += (r - g) * (r - g);
            den += r * r;
          }
  e.nmse = den > 0 ? num / den : num;
  return e;
}

// True when every padding lane of a blocked tensor is exactly zero.
inline bool padding_is_zero(const TensorView& t) {
  if (!is_blocked(t.layout())) return true;
  const Shape s = t.shape();
  for (int n = 0; n < s.n; ++n)
    for (int c = s.c; c < round_up_channels(s.c); ++c)
      for (int z = 0; z < s.d; ++z)
        for (int y = 0; y < s.h; ++y)
          for (int x = 0; x < s.w; ++x)
            if (t.data()[t.offset(n, c, z, y, x)] != 0.0f) return false;
  return true;
}

}  // namespace henav::ssc::testing
