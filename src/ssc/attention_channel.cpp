// ChannelAttention: global average pool -> 1x1 conv -> sigmoid, optional per-channel scaling.
#include <cmath>
#include <cstdint>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/channel_attention.hpp"

namespace henav::ssc {

namespace {
[[noreturn]] void bad(const std::string& msg) {
  throw Error(ErrorCode::InvalidArgument, "ChannelAttention: " + msg, "ChannelAttention");
}
}  // namespace

Status ChannelAttentionParams::validate() const {
  if (channels < 1 || channels > 8192)
    return Status::failure("channels must be in [1, 8192], got " + std::to_string(channels));
  return Status::ok();
}

ChannelAttention ChannelAttention::create(const ChannelAttentionParams& params,
                                          std::vector<float> weight, std::vector<float> bias) {
  if (const Status s = params.validate(); !s) bad(s.message());
  const std::size_t c = static_cast<std::size_t>(params.channels);
  if (weight.size() != c * c)
    bad("weight has " + std::to_string(weight.size()) + " values, expected " + std::to_string(c * c));
  if (!bias.empty() && bias.size() != c)
    bad("bias has " + std::to_string(bias.size()) + " values, expected " + std::to_string(c) + " or 0");
  ChannelAttention op;
  op.params_ = params;
  op.weight_ = std::move(weight);
  op.bias_ = std::move(bias);
  if (op.bias_.empty()) op.bias_.assign(c, 0.0f);
  return op;
}

void ChannelAttention::prepare(const Context& ctx, const TensorView& t, float* weights,
                               const TensorView& y) {
  if (ctx.threads < 1) bad("ctx.threads must be >= 1, got " + std::to_string(ctx.threads));
  if (t.empty()) bad("input view is empty");
  if (t.layout() != Layout::Nchw && t.layout() != Layout::Nc16hw)
    bad(std::string("input has layout ") + to_string(t.layout()) + ", expected NCHW or NC16HW");
  if (t.shape().c != params_.channels)
    bad("input has " + std::to_string(t.shape().c) + " channels (shape " + to_string(t.shape()) +
        "), expected " + std::to_string(params_.channels));
  if (weights == nullptr) bad("weights output pointer is null");
  if (!y.empty()) {
    require_layout("ChannelAttention", "output", t.layout(), y.layout());
    require_shape("ChannelAttention", "output", t.shape(), y.shape());
  }
  t_ = t;
  y_ = y;
  w_ = weights;
  threads_ = ctx.threads;
  pool_.assign(static_cast<std::size_t>(t.shape().n) * params_.channels, 0.0);
  pooled_ = pool_.data();
}

void ChannelAttention::run() const noexcept {
  const Shape s = t_.shape();
  const int C = s.c, H = s.h, W = s.w;
  const std::int64_t ws = t_.wstride();
  const std::int64_t items = std::int64_t{s.n} * C;
  const int threads = threads_;
  // 1. Global average pool, per (n, c). Blocked tensors are summed a channel block at a time,
  // 16 lanes per pixel (per channel, the sum runs over the pixels in the same order, so the
  // result is the same); one channel at a time fetched every cache line 16 times.
  if (is_blocked(t_.layout())) {
    const int cbs = t_.channel_blocks();
    const std::int64_t blocks = std::int64_t{s.n} * cbs, hw = std::int64_t{H} * W;
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1 && blocks > 1)
#endif
    for (std::int64_t ib = 0; ib < blocks; ++ib) {
      const int n = static_cast<int>(ib / cbs), cb = static_cast<int>(ib % cbs);
      const float* p = t_.data() + t_.offset(n, cb * kChannelBlock, 0, 0, 0);
      double acc[kChannelBlock] = {};
      for (std::int64_t i = 0; i < hw; ++i)
        for (int l = 0; l < kChannelBlock; ++l) acc[l] += p[i * kChannelBlock + l];
      for (int l = 0; l < kChannelBlock && cb * kChannelBlock + l < C; ++l)
        pooled_[static_cast<std::size_t>(n) * C + static_cast<std::size_t>(cb * kChannelBlock + l)] =
            acc[l] / (static_cast<double>(H) * W);
    }
  } else {
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1 && items > 1)
#endif
    for (std::int64_t i = 0; i < items; ++i) {
      const int n = static_cast<int>(i / C), c = static_cast<int>(i % C);
      double acc = 0;
      for (int h = 0; h < H; ++h) {
        const float* row = t_.data() + t_.offset(n, c, 0, h, 0);
        for (int w = 0; w < W; ++w) acc += row[w * ws];
      }
      pooled_[i] = acc / (static_cast<double>(H) * W);
    }
  }
  // 2. sigmoid(W pooled + b).
  for (int n = 0; n < s.n; ++n)
    for (int o = 0; o < C; ++o) {
      double acc = bias_[static_cast<std::size_t>(o)];
      const float* wr = weight_.data() + static_cast<std::size_t>(o) * C;
      const double* pr = pooled_ + static_cast<std::size_t>(n) * C;
      for (int c = 0; c < C; ++c) acc += static_cast<double>(wr[c]) * pr[c];
      w_[static_cast<std::size_t>(n) * C + o] = static_cast<float>(1.0 / (1.0 + std::exp(-acc)));
    }
  // 3. Optional y = t * w; blocked padding lanes of y are set to zero.
  if (y_.empty()) return;
  if (is_blocked(y_.layout()))
    for (int n = 0; n < s.n; ++n)
      for (int c = C; c < round_up_channels(C); ++c)
        for (int h = 0; h < H; ++h)
          for (int w = 0; w < W; ++w) y_.data()[y_.offset(n, c, 0, h, w)] = 0.0f;
  const std::int64_t yws = y_.wstride();
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1 && items > 1)
#endif
  for (std::int64_t i = 0; i < items; ++i) {
    const int n = static_cast<int>(i / C), c = static_cast<int>(i % C);
    const float g = w_[i];
    for (int h = 0; h < H; ++h) {
      const float* src = t_.data() + t_.offset(n, c, 0, h, 0);
      float* dst = y_.data() + y_.offset(n, c, 0, h, 0);
      for (int w = 0; w < W; ++w) dst[w * yws] = src[w * ws] * g;
    }
  }
  (void)threads;
}

}  // namespace henav::ssc
