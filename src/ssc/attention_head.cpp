// HeadArgmax: the fused outc 1x1 conv + class argmax (+ occupancy probability).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/conv2d.hpp"
#include "henav/ssc/ops/head_argmax.hpp"

namespace henav::ssc {

namespace detail {
void head_logits_f64_avx512(const double* wt, const double* bias, int cin, int opad,
                            const double* xg, int pixels, float* logits) noexcept;
void head_logits_f32_avx512(const float* wt, const float* bias, int cin, int opad, const float* xg, int pixels,
                            float* logits) noexcept;
bool head_decide_checked_f32_avx512(const float* l, int classes, int depth, float err,
                                    std::uint8_t* labels) noexcept;
}  // namespace detail

namespace {

// The inputs of cells x0 .. x0 + np - 1 of row (n, y) as [cell][channel] (float or double).
template <typename T>
void gather_tile(const TensorView& x, bool blocked, int n, int y, int x0, int np, int cin, T* dst) noexcept {
  if (blocked) {
    for (int cb = 0; cb < x.channel_blocks(); ++cb) {
      const float* src = x.data() + x.offset(n, cb * kChannelBlock, 0, y, x0);
      const int lanes = std::min(kChannelBlock, cin - cb * kChannelBlock);
      for (int p = 0; p < np; ++p)
        for (int l = 0; l < lanes; ++l)
          dst[static_cast<std::size_t>(p) * cin + cb * kChannelBlock + l] = src[p * kChannelBlock + l];
    }
  } else {
    for (int c = 0; c < cin; ++c) {
      const float* src = x.data() + x.offset(n, c, 0, y, x0);
      for (int p = 0; p < np; ++p) dst[static_cast<std::size_t>(p) * cin + c] = src[p];
    }
  }
}

constexpr int kTile = 24;  // BEV cells per tile (gathered inputs + logits stay in L1/L2)

[[noreturn]] void bad(const std::string& msg) {
  throw Error(ErrorCode::InvalidArgument, "HeadArgmax: " + msg, "HeadArgmax");
}

// Same arithmetic as the AVX-512 kernel, portable loops (vectorised over outputs).
void head_logits_f64_portable(const double* wt, const double* bias, int cin, int opad,
                              const double* xg, int pixels, float* logits, double* acc) noexcept {
  for (int p = 0; p < pixels; ++p) {
    for (int o = 0; o < opad; ++o) acc[o] = bias[o];
    for (int ci = 0; ci < cin; ++ci) {
      const double xv = xg[static_cast<std::size_t>(p) * cin + ci];
      const double* w = wt + static_cast<std::size_t>(ci) * opad;
      for (int o = 0; o < opad; ++o) acc[o] += w[o] * xv;
    }
    for (int o = 0; o < opad; ++o) logits[static_cast<std::size_t>(p) * opad + o] = static_cast<float>(acc[o]);
  }
}

// Labels (and occupancy) of one cell from its logits [classes * depth], class-major.
void decide(const float* l, int classes, int depth, std::uint8_t* labels, float* occ) noexcept {
  for (int z = 0; z < depth; ++z) {
    int best = 0;
    float bv = l[z];
    for (int k = 1; k < classes; ++k) {
      const float v = l[k * depth + z];
      if (v > bv) {
        bv = v;
        best = k;
      }
    }
    labels[z] = static_cast<std::uint8_t>(best);
    if (occ != nullptr) {
      double sum = 0;
      for (int k = 0; k < classes; ++k) sum += std::exp(l[k * depth + z] - bv);  // float exp
      occ[z] = static_cast<float>(1.0 - std::exp(l[z] - bv) / sum);
    }
  }
}

// Labels of one cell from float logits whose every value is within `err` of the exact one:
// a z whose best class beats the runner-up by more than 2 err (plus rounding room for the
// reference's double -> float step) gets the label the exact logits would give; returns false
// when some z is too close to call (the caller then recomputes the cell exactly).
bool decide_checked(const float* l, int classes, int depth, double err, std::uint8_t* labels) noexcept {
  bool all = true;
  for (int z = 0; z < depth; ++z) {
    int best = 0;
    float bv = l[z], sv = -std::numeric_limits<float>::infinity();
    for (int k = 1; k < classes; ++k) {
      const float v = l[k * depth + z];
      if (v > bv) {
        sv = bv;
        bv = v;
        best = k;
      } else if (v > sv) {
        sv = v;
      }
    }
    const double margin = static_cast<double>(bv) - static_cast<double>(sv);
    const double room = 2.0 * err + 0x1p-21 * (std::fabs(static_cast<double>(bv)) + std::fabs(static_cast<double>(sv)));
    if (!(margin > room)) all = false;
    labels[z] = static_cast<std::uint8_t>(best);
  }
  return all;
}

}  // namespace

Status HeadArgmaxParams::validate() const {
  if (in_channels < 1 || in_channels > 4096)
    return Status::failure("in_channels must be in [1, 4096], got " + std::to_string(in_channels));
  if (classes < 2 || classes > 256)
    return Status::failure("classes must be in [2, 256], got " + std::to_string(classes));
  if (depth < 1 || depth > 1024)
    return Status::failure("depth must be in [1, 1024], got " + std::to_string(depth));
  return Status::ok();
}

HeadArgmax HeadArgmax::create(const HeadArgmaxParams& params, std::vector<float> weight,
                              std::vector<float> bias) {
  if (const Status s = params.validate(); !s) bad(s.message());
  const std::size_t out = static_cast<std::size_t>(params.classes) * params.depth;
  const std::size_t cin = static_cast<std::size_t>(params.in_channels);
  if (weight.size() != out * cin)
    bad("weight has " + std::to_string(weight.size()) + " values, expected " + std::to_string(out * cin));
  if (!bias.empty() && bias.size() != out)
    bad("bias has " + std::to_string(bias.size()) + " values, expected " + std::to_string(out) + " or 0");
  HeadArgmax h;
  h.params_ = params;
  h.weight_ = std::move(weight);
  h.bias_ = std::move(bias);
  if (h.bias_.empty()) h.bias_.assign(out, 0.0f);
  h.opad_ = static_cast<int>((out + 31) / 32 * 32);
  h.wt_.assign(cin * static_cast<std::size_t>(h.opad_), 0.0);
  h.bt_.assign(static_cast<std::size_t>(h.opad_), 0.0);
  h.wt32_.assign(cin * static_cast<std::size_t>(h.opad_), 0.0f);
  h.bt32_.assign(static_cast<std::size_t>(h.opad_), 0.0f);
  double wmax = 0, bmax = 0;
  for (std::size_t o = 0; o < out; ++o) {
    h.bt_[o] = h.bias_[o];
    h.bt32_[o] = h.bias_[o];
    double w2 = 0;
    for (std::size_t ci = 0; ci < cin; ++ci) {
      const float w = h.weight_[o * cin + ci];
      h.wt_[ci * static_cast<std::size_t>(h.opad_) + o] = w;
      h.wt32_[ci * static_cast<std::size_t>(h.opad_) + o] = w;
      w2 += static_cast<double>(w) * w;
    }
    wmax = std::max(wmax, std::sqrt(w2));
    bmax = std::max(bmax, std::fabs(static_cast<double>(h.bias_[o])));
  }
  // Float accumulation of bias + C products with one rounding per FMA: |error| <= gamma_C *
  // (|b| + sum |w x|) <= gamma_C * (max |b| + max ||w_o|| * ||x||) (Cauchy-Schwarz), with
  // gamma_C = C u / (1 - C u), u = 2^-24; inflated a little for the double reference's own
  // rounding and for computing ||x|| in floating point.
  const double cu = static_cast<double>(cin + 1) * 0x1p-24;
  h.err_gamma_ = 1.01 * cu / (1.0 - cu) + 1e-12;
  h.err_wmax_ = wmax * (1.0 + 1e-6);
  h.err_bmax_ = bmax;
  return h;
}

std::int64_t HeadArgmax::macs(const Shape& in) const noexcept {
  return std::int64_t{in.n} * in.h * in.w * params_.in_channels * params_.classes * params_.depth;
}

void HeadArgmax::prepare(const Context& ctx, const TensorView& x, std::uint8_t* labels, float* occupancy) {
  if (ctx.threads < 1) bad("ctx.threads must be >= 1, got " + std::to_string(ctx.threads));
  if (x.empty()) bad("input view is empty");
  if (x.layout() != Layout::Nchw && x.layout() != Layout::Nc16hw)
    bad(std::string("input has layout ") + to_string(x.layout()) + ", expected NCHW or NC16HW");
  if (x.shape().c != params_.in_channels)
    bad("input has " + std::to_string(x.shape().c) + " channels (shape " + to_string(x.shape()) +
        "), expected " + std::to_string(params_.in_channels));
  if (labels == nullptr) bad("labels pointer is null");
  x_ = x;
  labels_ = labels;
  occ_ = occupancy;
  threads_ = ctx.threads;
  avx512_ = false;
#if defined(HENAV_SSC_X86_KERNELS)
  avx512_ = ctx.isa() == Isa::Avx512;
#endif
  // Labels only: float logits, exact (double) recomputation only for cells with a near tie.
  checked_ = avx512_ && occupancy == nullptr && !ctx.force_reference;
  variant_ = checked_ ? "head_argmax_f32_avx512_checked" : avx512_ ? "head_argmax_f64_avx512" : "head_argmax_f64_portable";
  // Per thread: gathered inputs [kTile][cin] + logits [kTile][opad] (floats, in doubles'
  // room) + one accumulator row for the portable kernel; the checked path also keeps the
  // inputs as floats [kTile][cin].
  tile_doubles_ = static_cast<std::size_t>(kTile) * params_.in_channels +
                  (static_cast<std::size_t>(kTile) * opad_ + 1) / 2 + static_cast<std::size_t>(opad_) +
                  (static_cast<std::size_t>(kTile) * params_.in_channels + 1) / 2;
  tile_doubles_ = (tile_doubles_ + 7) / 8 * 8;
  tiles_.assign(tile_doubles_ * static_cast<std::size_t>(threads_), 0.0);
  tile_ptr_ = tiles_.data();
}

void HeadArgmax::run() const noexcept {
  const Shape s = x_.shape();
  const int H = s.h, W = s.w, cin = params_.in_channels, D = params_.depth, K = params_.classes;
  const int rows = s.n * H;
  const int threads = threads_;
  const bool blocked = is_blocked(x_.layout());
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static, 1) num_threads(threads) if (threads > 1)
#endif
  for (int t = 0; t < threads; ++t) {
    double* xg = tile_ptr_ + static_cast<std::size_t>(t) * tile_doubles_;
    float* logits = reinterpret_cast<float*>(xg + static_cast<std::size_t>(kTile) * cin);
    double* acc = xg + static_cast<std::size_t>(kTile) * cin + (static_cast<std::size_t>(kTile) * opad_ + 1) / 2;
    float* xf = reinterpret_cast<float*>(acc + opad_);
    for (int r = t; r < rows; r += threads) {
      const int n = r / H, y = r % H;
      for (int x0 = 0; x0 < W; x0 += kTile) {
        const int np = std::min(kTile, W - x0);
#if defined(HENAV_SSC_X86_KERNELS)
        if (checked_) {
          gather_tile(x_, blocked, n, y, x0, np, cin, xf);
          detail::head_logits_f32_avx512(wt32_.data(), bt32_.data(), cin, opad_, xf, np, logits);
          for (int p = 0; p < np; ++p) {
            const float* xp = xf + static_cast<std::size_t>(p) * cin;
            double part[8] = {0, 0, 0, 0, 0, 0, 0, 0};  // 8 chains: no long FMA dependency
            int c = 0;
            for (; c + 8 <= cin; c += 8)
              for (int j = 0; j < 8; ++j) part[j] += static_cast<double>(xp[c + j]) * xp[c + j];
            for (; c < cin; ++c) part[0] += static_cast<double>(xp[c]) * xp[c];
            const double x2 = ((part[0] + part[1]) + (part[2] + part[3])) + ((part[4] + part[5]) + (part[6] + part[7]));
            const double err = err_gamma_ * (err_bmax_ + err_wmax_ * std::sqrt(x2) * (1.0 + 1e-9));
            const std::size_t cell = (static_cast<std::size_t>(n) * W + (x0 + p)) * H + y;
            const float* lp = logits + static_cast<std::size_t>(p) * opad_;
            const bool sure = D % 16 == 0 ? detail::head_decide_checked_f32_avx512(lp, K, D, static_cast<float>(err),
                                                                                 labels_ + cell * D)
                                          : decide_checked(lp, K, D, err, labels_ + cell * D);
            if (!sure) {
              // a near tie: this cell's logits exactly, as the f64 path computes them
              for (int c = 0; c < cin; ++c) xg[c] = xp[c];
              float* lx = logits + static_cast<std::size_t>(p) * opad_;
              detail::head_logits_f64_avx512(wt_.data(), bt_.data(), cin, opad_, xg, 1, lx);
              decide(lx, K, D, labels_ + cell * D, nullptr);
            }
          }
          continue;
        }
#endif
        gather_tile(x_, blocked, n, y, x0, np, cin, xg);
#if defined(HENAV_SSC_X86_KERNELS)
        if (avx512_)
          detail::head_logits_f64_avx512(wt_.data(), bt_.data(), cin, opad_, xg, np, logits);
        else
#endif
          head_logits_f64_portable(wt_.data(), bt_.data(), cin, opad_, xg, np, logits, acc);
        for (int p = 0; p < np; ++p) {
          const std::size_t cell = (static_cast<std::size_t>(n) * W + (x0 + p)) * H + y;
          decide(logits + static_cast<std::size_t>(p) * opad_, K, D, labels_ + cell * D,
                 occ_ != nullptr ? occ_ + cell * D : nullptr);
        }
      }
    }
  }
  (void)threads;
}

void HeadArgmax::reference(const TensorView& x, std::uint8_t* labels, float* occupancy) const {
  const Shape s = x.shape();
  const int K = params_.classes, D = params_.depth;
  Conv2dParams cp;
  cp.in_channels = params_.in_channels;
  cp.out_channels = K * D;
  cp.kernel = 1;
  cp.padding = 0;
  Conv2d conv = Conv2d::create(cp, weight_, bias_);
  const Shape os{s.n, K * D, 1, s.h, s.w};
  std::vector<float> buf(static_cast<std::size_t>(storage_floats(Layout::Nchw, os)));
  const TensorView logits(buf.data(), Layout::Nchw, os);
  Context rctx;
  rctx.force_reference = true;
  if (x.layout() == Layout::Nchw) {
    conv.prepare(rctx, x, logits);
    conv.run();
  } else {
    std::vector<float> plain(static_cast<std::size_t>(storage_floats(Layout::Nchw, s)));
    const TensorView xp(plain.data(), Layout::Nchw, s);
    reorder(x, xp);
    conv.prepare(rctx, xp, logits);
    conv.run();
  }
  std::vector<float> cellv(static_cast<std::size_t>(K) * D);
  for (int n = 0; n < s.n; ++n)
    for (int y = 0; y < s.h; ++y)
      for (int xx = 0; xx < s.w; ++xx) {
        for (int c = 0; c < K * D; ++c) cellv[static_cast<std::size_t>(c)] = logits.at(n, c, 0, y, xx);
        const std::size_t cell = (static_cast<std::size_t>(n) * s.w + xx) * s.h + y;
        decide(cellv.data(), K, D, labels + cell * D, occupancy != nullptr ? occupancy + cell * D : nullptr);
      }
}

}  // namespace henav::ssc
