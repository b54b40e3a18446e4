// cca_f32_ref: the criss-cross attention oracle (lbscnet-spec 3), straight from the formula.
// Double precision, any layout through TensorView::at(), single-threaded. Materialises Q, K,
// V ([3][N][C][H][W] in `qkv`) and the H + W energies of one pixel at a time (`e`).
#include <cmath>
#include <cstdint>
#include <limits>

#include "henav/ssc/tensor.hpp"

namespace henav::ssc::detail {

void cca_f32_ref(int channels, const float* wqkv, const float* bqkv, float gamma,
                 const TensorView& x, const TensorView& y, double* qkv, double* e) noexcept {
  const Shape s = x.shape();
  const int C = channels, H = s.h, W = s.w;
  const std::int64_t plane = std::int64_t{H} * W, image = plane * C;
  auto at = [&](int which, int n, int c, int h, int w) -> double& {
    return qkv[(std::int64_t{which} * s.n + n) * image + c * plane + std::int64_t{h} * W + w];
  };
  for (int n = 0; n < s.n; ++n)
    for (int which = 0; which < 3; ++which)
      for (int o = 0; o < C; ++o)
        for (int h = 0; h < H; ++h)
          for (int w = 0; w < W; ++w) {
            const int row = which * C + o;
            double acc = bqkv[row];
            for (int ci = 0; ci < C; ++ci)
              acc += static_cast<double>(wqkv[std::int64_t{row} * C + ci]) * x.at(n, ci, 0, h, w);
            at(which, n, o, h, w) = acc;
          }
  const double neg_inf = -std::numeric_limits<double>::infinity();
  for (int n = 0; n < s.n; ++n)
    for (int h = 0; h < H; ++h)
      for (int w = 0; w < W; ++w) {
        // e[0..H): column energies (centre masked), e[H..H+W): row energies (centre kept).
        for (int hh = 0; hh < H; ++hh) {
          double d = 0;
          for (int c = 0; c < C; ++c) d += at(0, n, c, h, w) * at(1, n, c, hh, w);
          e[hh] = hh == h ? neg_inf : d;
        }
        for (int ww = 0; ww < W; ++ww) {
          double d = 0;
          for (int c = 0; c < C; ++c) d += at(0, n, c, h, w) * at(1, n, c, h, ww);
          e[H + ww] = d;
        }
        double m = neg_inf;
        for (int j = 0; j < H + W; ++j) m = e[j] > m ? e[j] : m;
        double sum = 0;
        for (int j = 0; j < H + W; ++j) {
          e[j] = e[j] == neg_inf ? 0.0 : std::exp(e[j] - m);
          sum += e[j];
        }
        for (int c = 0; c < C; ++c) {
          double out = 0;
          for (int hh = 0; hh < H; ++hh) out += e[hh] * at(2, n, c, hh, w);
          for (int ww = 0; ww < W; ++ww) out += e[H + ww] * at(2, n, c, h, ww);
          out /= sum;
          y.at(n, c, 0, h, w) = static_cast<float>(gamma * out + x.at(n, c, 0, h, w));
        }
      }
  if (is_blocked(y.layout()))
    for (int n = 0; n < s.n; ++n)
      for (int c = C; c < round_up_channels(C); ++c)
        for (int h = 0; h < H; ++h)
          for (int w = 0; w < W; ++w) y.data()[y.offset(n, c, 0, h, w)] = 0.0f;
}

}  // namespace henav::ssc::detail
