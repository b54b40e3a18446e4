// ScbFusion: adapters (Conv2d), channel gates (ChannelAttention), weighted sum, CCA.
#include <algorithm>
#include <cstdint>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/scb_fusion.hpp"

namespace henav::ssc {

namespace {
[[noreturn]] void bad(const std::string& msg) {
  throw Error(ErrorCode::InvalidArgument, "ScbFusion: " + msg, "ScbFusion");
}

// Re-throws a component's error with the ScbFusion field that caused it.
template <class F>
auto named(const char* field, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error& e) {
    bad(std::string(field) + ": " + e.what());
  }
}
}  // namespace

Status ScbFusionParams::validate() const {
  if (channels < 2 || channels > 4096 || channels % 2 != 0)
    return Status::failure("channels must be even and in [2, 4096], got " + std::to_string(channels));
  return Status::ok();
}

ScbFusion ScbFusion::create(const ScbFusionParams& params, ScbFusionWeights w) {
  if (const Status s = params.validate(); !s) bad(s.message());
  const int c = params.channels;
  ScbFusion op;
  op.params_ = params;
  Conv2dParams ap;
  ap.in_channels = c / 2;
  ap.out_channels = c;
  ap.kernel = 1;
  ap.padding = 0;
  op.sem_adapter_ = named("sem_adapter", [&] {
    return Conv2d::create(ap, std::move(w.sem_adapter_weight), std::move(w.sem_adapter_bias));
  });
  op.com_adapter_ = named("com_adapter", [&] {
    return Conv2d::create(ap, std::move(w.com_adapter_weight), std::move(w.com_adapter_bias));
  });
  const ChannelAttentionParams cp{c};
  op.bev_att_ = named("bev_att", [&] {
    return ChannelAttention::create(cp, std::move(w.bev_att_weight), std::move(w.bev_att_bias));
  });
  op.sem_att_ = named("sem_att", [&] {
    return ChannelAttention::create(cp, std::move(w.sem_att_weight), std::move(w.sem_att_bias));
  });
  op.com_att_ = named("com_att", [&] {
    return ChannelAttention::create(cp, std::move(w.com_att_weight), std::move(w.com_att_bias));
  });
  op.cca_ = named("cca", [&] { return CrissCrossAttention::create({c}, std::move(w.cca)); });
  return op;
}

std::int64_t ScbFusion::macs(const Shape& b) const noexcept {
  const std::int64_t c = params_.channels;
  return 2 * b.n * c * (c / 2) * b.h * b.w + cca_.macs(b);
}

void ScbFusion::prepare(const Context& ctx, const TensorView& bev, const TensorView& sem,
                        const TensorView& com, const TensorView& out) {
  if (ctx.threads < 1) bad("ctx.threads must be >= 1, got " + std::to_string(ctx.threads));
  if (bev.empty() || sem.empty() || com.empty() || out.empty()) bad("a tensor view is empty");
  if (bev.layout() != Layout::Nchw && bev.layout() != Layout::Nc16hw)
    bad(std::string("bev has layout ") + to_string(bev.layout()) + ", expected NCHW or NC16HW");
  const Shape bs = bev.shape();
  const int c = params_.channels;
  require_shape("ScbFusion", "bev", Shape{bs.n, c, 1, bs.h, bs.w}, bs);
  const Shape hs{bs.n, c / 2, 1, bs.h, bs.w};
  require_layout("ScbFusion", "sem", bev.layout(), sem.layout());
  require_shape("ScbFusion", "sem", hs, sem.shape());
  require_layout("ScbFusion", "com", bev.layout(), com.layout());
  require_shape("ScbFusion", "com", hs, com.shape());
  require_layout("ScbFusion", "out", bev.layout(), out.layout());
  require_shape("ScbFusion", "out", bs, out.shape());
  const std::size_t per = static_cast<std::size_t>(storage_floats(bev.layout(), bs));
  work_.assign(3 * per, 0.0f);
  s_ = TensorView(work_.data(), bev.layout(), bs);
  g_ = TensorView(work_.data() + per, bev.layout(), bs);
  f_ = TensorView(work_.data() + 2 * per, bev.layout(), bs);
  gates_.assign(3 * static_cast<std::size_t>(bs.n) * c, 0.0f);
  gate_ptr_ = gates_.data();
  bev_ = bev;
  threads_ = ctx.threads;
  sem_adapter_.prepare(ctx, sem, s_);
  com_adapter_.prepare(ctx, com, g_);
  const std::size_t nc = static_cast<std::size_t>(bs.n) * c;
  bev_att_.prepare(ctx, bev, gate_ptr_);
  sem_att_.prepare(ctx, s_, gate_ptr_ + nc);
  com_att_.prepare(ctx, g_, gate_ptr_ + 2 * nc);
  cca_.prepare(ctx, f_, out);
}

void ScbFusion::run() const noexcept {
  sem_adapter_.run();
  com_adapter_.run();
  bev_att_.run();
  sem_att_.run();
  com_att_.run();
  const Shape s = bev_.shape();
  const int C = s.c, H = s.h, W = s.w;
  const std::int64_t items = std::int64_t{s.n} * C;
  const float* gb = gate_ptr_;
  const float* gs = gate_ptr_ + items;
  const float* gg = gate_ptr_ + 2 * items;
  const std::int64_t ws = bev_.wstride();
  const int threads = threads_;
  // F = bev * w_bev + s' * w_sem + g' * w_com; F's blocked padding stays zero from prepare.
  const bool blocked = is_blocked(bev_.layout()) && is_blocked(s_.layout()) && is_blocked(g_.layout()) &&
                       is_blocked(f_.layout());
  if (blocked) {  // a channel block at a time, 16 lanes per pixel (one line fetch, not 16)
    const int cbs = bev_.channel_blocks();
    const std::int64_t blocks = std::int64_t{s.n} * cbs, hw = std::int64_t{H} * W;
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1 && blocks > 1)
#endif
    for (std::int64_t ib = 0; ib < blocks; ++ib) {
      const int n = static_cast<int>(ib / cbs), c0 = static_cast<int>(ib % cbs) * kChannelBlock;
      const int lanes = std::min(kChannelBlock, C - c0);
      const std::int64_t g0 = std::int64_t{n} * C + c0;
      const float* pb = bev_.data() + bev_.offset(n, c0, 0, 0, 0);
      const float* ps = s_.data() + s_.offset(n, c0, 0, 0, 0);
      const float* pg = g_.data() + g_.offset(n, c0, 0, 0, 0);
      float* pf = f_.data() + f_.offset(n, c0, 0, 0, 0);
      for (std::int64_t i = 0; i < hw; ++i)
        for (int l = 0; l < lanes; ++l) {
          const std::int64_t k = i * kChannelBlock + l;
          pf[k] = pb[k] * gb[g0 + l] + ps[k] * gs[g0 + l] + pg[k] * gg[g0 + l];
        }
    }
  } else {
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1 && items > 1)
#endif
    for (std::int64_t i = 0; i < items; ++i) {
      const int n = static_cast<int>(i / C), c = static_cast<int>(i % C);
      const float a = gb[i], b = gs[i], d = gg[i];
      for (int h = 0; h < H; ++h) {
        const float* pb = bev_.data() + bev_.offset(n, c, 0, h, 0);
        const float* ps = s_.data() + s_.offset(n, c, 0, h, 0);
        const float* pg = g_.data() + g_.offset(n, c, 0, h, 0);
        float* pf = f_.data() + f_.offset(n, c, 0, h, 0);
        for (int w = 0; w < W; ++w) pf[w * ws] = pb[w * ws] * a + ps[w * ws] * b + pg[w * ws] * d;
      }
    }
  }
  (void)threads;
  cca_.run();
}

}  // namespace henav::ssc
