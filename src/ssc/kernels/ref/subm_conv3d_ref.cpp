// Reference submanifold conv: plain loops over the rulebook, no blocking, no SIMD intent.
#include <algorithm>

#include "henav/ssc/detail/sparse_kernels.hpp"

namespace henav::ssc::detail {

void subm_conv3d_f32_ref(const SubmConvArgs& a) noexcept {
  const Rulebook& rb = *a.rulebook;
  std::fill(a.output, a.output + a.rows * a.cout, 0.0f);
  for (int k = 0; k < rb.kernel_volume(); ++k) {
    const float* w = a.weight + static_cast<std::int64_t>(k) * a.cin * a.cout;
    const std::int32_t* ir = rb.in_rows(k);
    const std::int32_t* orow = rb.out_rows(k);
    for (std::int64_t p = 0; p < rb.pair_count(k); ++p) {
      const float* x = a.input + static_cast<std::int64_t>(ir[p]) * a.cin;
      float* y = a.output + static_cast<std::int64_t>(orow[p]) * a.cout;
      for (int o = 0; o < a.cout; ++o) {
        float acc = 0.0f;
        for (int i = 0; i < a.cin; ++i) acc += x[i] * w[static_cast<std::int64_t>(i) * a.cout + o];
        y[o] += acc;
      }
    }
  }
  for (std::int64_t r = 0; r < a.rows; ++r) {
    float* y = a.output + r * a.cout;
    for (int o = 0; o < a.cout; ++o) {
      float v = y[o];
      if (a.bias) v += a.bias[o];
      if (a.residual) v += a.residual[r * a.cout + o];
      if (a.activation == 1) v = v > 0.0f ? v : 0.0f;
      if (a.activation == 2) v = v > 0.0f ? v : v * a.negative_slope;
      y[o] = v;
    }
  }
}

}  // namespace henav::ssc::detail
