// conv_f32_ref: the oracle for every conv variant (2-D, 3-D, strided, dilated, any layout).
// Textbook loops over TensorView::at(); no SIMD, no threads.
#include "henav/ssc/detail/conv_kernels.hpp"

namespace henav::ssc::detail {

void conv_f32_ref(const ConvProblem& p, const TensorView& in, const TensorView& out,
                  int /*threads*/) noexcept {
  const Shape is = in.shape(), os = out.shape();
  for (int n = 0; n < os.n; ++n)
    for (int co = 0; co < os.c; ++co)
      for (int oz = 0; oz < os.d; ++oz)
        for (int oy = 0; oy < os.h; ++oy)
          for (int ox = 0; ox < os.w; ++ox) {
            double acc = p.bias != nullptr ? p.bias[co] : 0.0;
            for (int ci = 0; ci < is.c; ++ci)
              for (int kz = 0; kz < p.kd; ++kz) {
                const int iz = oz * p.sd + kz * p.dd - p.pd;
                if (iz < 0 || iz >= is.d) continue;
                for (int ky = 0; ky < p.kh; ++ky) {
                  const int iy = oy * p.sh + ky * p.dh - p.ph;
                  if (iy < 0 || iy >= is.h) continue;
                  for (int kx = 0; kx < p.kw; ++kx) {
                    const int ix = ox * p.sw + kx * p.dw - p.pw;
                    if (ix < 0 || ix >= is.w) continue;
                    const float w =
                        p.weight[(((static_cast<std::int64_t>(co) * is.c + ci) * p.kd + kz) * p.kh +
                                  ky) * p.kw + kx];
                    acc += static_cast<double>(w) * in.at(n, ci, iz, iy, ix);
                  }
                }
              }
            out.at(n, co, oz, oy, ox) = apply_activation(p.act, static_cast<float>(acc));
          }
  // Blocked outputs keep their channel padding at zero.
  if (is_blocked(out.layout()))
    for (int n = 0; n < os.n; ++n)
      for (int co = os.c; co < round_up_channels(os.c); ++co)
        for (int oz = 0; oz < os.d; ++oz)
          for (int oy = 0; oy < os.h; ++oy)
            for (int ox = 0; ox < os.w; ++ox) out.data()[out.offset(n, co, oz, oy, ox)] = 0.0f;
}

}  // namespace henav::ssc::detail
