// CrissCrossAttention: parameter checks, workspace, dispatch, and the layout glue around the
// fused kernels (input -> row-major workspace, residual -> output).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/criss_cross_attention.hpp"
#include "kernels/cca_kernels.hpp"

namespace henav::ssc {

namespace detail {
void cca_f32_ref(int channels, const float* wqkv, const float* bqkv, float gamma,
                 const TensorView& x, const TensorView& y, double* qkv, double* e) noexcept;
}  // namespace detail

namespace {

[[noreturn]] void bad(const std::string& msg) {
  throw Error(ErrorCode::InvalidArgument, "CrissCrossAttention: " + msg, "CrissCrossAttention");
}

bool aligned64(const void* p) { return reinterpret_cast<std::uintptr_t>(p) % 64 == 0; }

void check_size(const char* name, const std::vector<float>& v, std::size_t expected, bool may_be_empty) {
  if (v.size() == expected || (may_be_empty && v.empty())) return;
  bad(std::string(name) + " has " + std::to_string(v.size()) + " values, expected " +
      std::to_string(expected) + (may_be_empty ? " or 0" : ""));
}

}  // namespace

Status CrissCrossAttentionParams::validate() const {
  if (channels < 1 || channels > 4096)
    return Status::failure("channels must be in [1, 4096], got " + std::to_string(channels));
  return Status::ok();
}

CrissCrossAttention CrissCrossAttention::create(const CrissCrossAttentionParams& params,
                                                CrissCrossAttentionWeights w) {
  if (const Status s = params.validate(); !s) bad(s.message());
  const std::size_t c = static_cast<std::size_t>(params.channels);
  check_size("query_weight", w.query_weight, c * c, false);
  check_size("key_weight", w.key_weight, c * c, false);
  check_size("value_weight", w.value_weight, c * c, false);
  check_size("query_bias", w.query_bias, c, true);
  check_size("key_bias", w.key_bias, c, true);
  check_size("value_bias", w.value_bias, c, true);
  if (!std::isfinite(w.gamma)) bad("gamma must be finite");
  CrissCrossAttention op;
  op.params_ = params;
  op.wqkv_.reserve(3 * c * c);
  op.bqkv_.assign(3 * c, 0.0f);
  const std::vector<float>* ws[3] = {&w.query_weight, &w.key_weight, &w.value_weight};
  const std::vector<float>* bs[3] = {&w.query_bias, &w.key_bias, &w.value_bias};
  for (int i = 0; i < 3; ++i) {
    op.wqkv_.insert(op.wqkv_.end(), ws[i]->begin(), ws[i]->end());
    if (!bs[i]->empty()) std::copy(bs[i]->begin(), bs[i]->end(), op.bqkv_.begin() + static_cast<std::ptrdiff_t>(i * c));
  }
  op.gamma_ = w.gamma;
  return op;
}

std::int64_t CrissCrossAttention::macs(const Shape& in) const noexcept {
  const std::int64_t c = params_.channels, hw = std::int64_t{in.h} * in.w;
  return in.n * (3 * c * c * hw + 2 * c * hw * (in.h + in.w));
}

void CrissCrossAttention::prepare(const Context& ctx, const TensorView& x, const TensorView& y) {
  if (ctx.threads < 1) bad("ctx.threads must be >= 1, got " + std::to_string(ctx.threads));
  if (x.empty()) bad("input view is empty");
  if (y.empty()) bad("output view is empty");
  if (x.layout() != Layout::Nchw && x.layout() != Layout::Nc16hw)
    bad(std::string("input has layout ") + to_string(x.layout()) + ", expected NCHW or NC16HW");
  require_layout("CrissCrossAttention", "output", x.layout(), y.layout());
  const Shape s = x.shape();
  if (s.c != params_.channels)
    bad("input has " + std::to_string(s.c) + " channels (shape " + to_string(s) + "), expected " +
        std::to_string(params_.channels));
  require_shape("CrissCrossAttention", "output", s, y.shape());
  threads_ = ctx.threads;
  x_ = x;
  y_ = y;
  const Isa isa = ctx.isa();
  kind_ = Kind::Reference;
  variant_ = "cca_f32_ref";
#if defined(HENAV_SSC_X86_KERNELS)
  if (isa == Isa::Avx512) {
    kind_ = Kind::Avx512;
    variant_ = "cca_f32_avx512_fused";
  } else if (isa == Isa::Avx2) {
    kind_ = Kind::Avx2;
    variant_ = "cca_f32_avx2_fused";
  }
#else
  (void)isa;
#endif
  work_.clear();
  ref_e_.clear();
  ws_ = nullptr;
  ref_ws_ = nullptr;
  if (kind_ == Kind::Reference) {
    ref_e_.assign(static_cast<std::size_t>(3 * s.numel() + s.h + s.w), 0.0);
    ref_ws_ = ref_e_.data();
    return;
  }
  wp_ = (s.w + 31) / 32 * 32;
  const int rs = detail::cca_row_stride(wp_);
  const std::size_t slab = static_cast<std::size_t>(s.c) * rs;
  const std::size_t rows = static_cast<std::size_t>(s.n) * s.h;
  const std::size_t tile = detail::cca_tile_floats(s.h, s.w, rs);
  work_.assign(rows * (slab + 3 * detail::cca_slab_floats(s.c, rs)) + tile * static_cast<std::size_t>(threads_), 0.0f);
  ws_ = work_.data();
  if (!aligned64(ws_)) bad("internal: workspace is not 64-byte aligned");
}

void CrissCrossAttention::run() const noexcept {
  if (kind_ == Kind::Reference) {
    run_reference();
  } else {
    run_fused();
  }
}

void CrissCrossAttention::run_reference() const noexcept {
  const Shape s = x_.shape();
  detail::cca_f32_ref(params_.channels, wqkv_.data(), bqkv_.data(), gamma_, x_, y_, ref_ws_,
                      ref_ws_ + 3 * s.numel());
}

void CrissCrossAttention::run_fused() const noexcept {
  const Shape s = x_.shape();
  const int C = s.c, H = s.h, W = s.w, wp = wp_, rs = detail::cca_row_stride(wp_);
  const std::size_t slab = static_cast<std::size_t>(C) * rs;  // input rows (unpadded)
  const std::size_t qkv_row = 3 * detail::cca_slab_floats(C, rs);
  const int rows = s.n * H;
  float* xs = ws_;
  float* qkv = ws_ + static_cast<std::size_t>(rows) * slab;
  const bool blocked = is_blocked(x_.layout());
  const int threads = threads_;
  // 1. Input -> [row][c][rs] (padding columns stay zero from prepare).
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
#endif
  for (int r = 0; r < rows; ++r) {
    const int n = r / H, h = r % H;
    float* dst = xs + static_cast<std::size_t>(r) * slab;
    if (blocked) {
      for (int cb = 0; cb < x_.channel_blocks(); ++cb) {
        const float* src = x_.data() + x_.offset(n, cb * kChannelBlock, 0, h, 0);
        const int lanes = std::min(kChannelBlock, C - cb * kChannelBlock);
        for (int w = 0; w < W; ++w)
          for (int l = 0; l < lanes; ++l)
            dst[static_cast<std::size_t>(cb * kChannelBlock + l) * rs + w] = src[w * kChannelBlock + l];
      }
    } else {
      for (int c = 0; c < C; ++c)
        std::memcpy(dst + static_cast<std::size_t>(c) * rs, x_.data() + x_.offset(n, c, 0, h, 0),
                    sizeof(float) * static_cast<std::size_t>(W));
    }
  }
  // 2. The fused kernel: projections, energies, softmax, aggregation (into the Q slabs).
  detail::CcaProblem p;
  p.n = s.n;
  p.c = C;
  p.h = H;
  p.w = W;
  p.wp = wp;
  p.rs = rs;
  p.wqkv = wqkv_.data();
  p.bqkv = bqkv_.data();
  p.xs = xs;
  p.qkv = qkv;
  p.tiles = qkv + static_cast<std::size_t>(rows) * qkv_row;
  p.tile_floats = detail::cca_tile_floats(H, W, rs);
  p.threads = threads;
#if defined(HENAV_SSC_X86_KERNELS)
  if (kind_ == Kind::Avx512) detail::cca_f32_avx512_fused(p);
  else detail::cca_f32_avx2_fused(p);
#endif
  // 3. y = gamma * aggregate + x (x read back from the workspace, so y may alias x).
  const float g = gamma_;
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
#endif
  for (int r = 0; r < rows; ++r) {
    const int n = r / H, h = r % H;
    const float* xr = xs + static_cast<std::size_t>(r) * slab;
    const float* orow = qkv + static_cast<std::size_t>(r) * qkv_row;
    if (blocked) {
      for (int cb = 0; cb < y_.channel_blocks(); ++cb) {
        float* dst = y_.data() + y_.offset(n, cb * kChannelBlock, 0, h, 0);
        const int lanes = std::min(kChannelBlock, C - cb * kChannelBlock);
        for (int w = 0; w < W; ++w) {
          for (int l = 0; l < lanes; ++l) {
            const std::size_t i = static_cast<std::size_t>(cb * kChannelBlock + l) * rs + w;
            dst[w * kChannelBlock + l] = g * orow[i] + xr[i];
          }
          for (int l = lanes; l < kChannelBlock; ++l) dst[w * kChannelBlock + l] = 0.0f;
        }
      }
    } else {
      for (int c = 0; c < C; ++c) {
        float* dst = y_.data() + y_.offset(n, c, 0, h, 0);
        const float* o = orow + static_cast<std::size_t>(c) * rs;
        const float* xi = xr + static_cast<std::size_t>(c) * rs;
        for (int w = 0; w < W; ++w) dst[w] = g * o[w] + xi[w];
      }
    }
  }
}

}  // namespace henav::ssc
