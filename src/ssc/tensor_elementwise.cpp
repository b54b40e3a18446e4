// Activation, BatchNorm (unfolded), Add, MaxPool and bilinear upsampling.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/activation.hpp"
#include "henav/ssc/ops/batch_norm.hpp"
#include "henav/ssc/ops/elementwise.hpp"

namespace henav::ssc {

namespace {

[[noreturn]] void bad(const char* op, const std::string& msg) {
  throw Error(ErrorCode::InvalidArgument, std::string(op) + ": " + msg, op);
}

void check_ctx(const char* op, const Context& ctx) {
  if (ctx.threads < 1) bad(op, "ctx.threads must be >= 1, got " + std::to_string(ctx.threads));
}

void check_same(const char* op, const char* name, const TensorView& ref, const TensorView& t) {
  if (t.empty()) bad(op, std::string("tensor '") + name + "' is empty");
  require_layout(op, name, ref.layout(), t.layout());
  require_shape(op, name, ref.shape(), t.shape());
}

// Calls f(n, cb, plane pointer offset for each tensor) over every channel plane (plain: one
// channel; blocked: one 16-channel block), threaded.
template <class F>
void for_planes(const TensorView& t, int threads, F&& f) {
  const int n = t.shape().n, cb = t.channel_blocks();
  const std::int64_t items = std::int64_t{n} * cb;
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1 && items > 1)
#endif
  for (std::int64_t i = 0; i < items; ++i) f(static_cast<int>(i / cb), static_cast<int>(i % cb));
  (void)threads;
}

// Valid lanes of channel block cb (blocked) or 1 (plain).
int lanes(const TensorView& t, int cb) {
  if (!is_blocked(t.layout())) return 1;
  return std::min(kChannelBlock, t.shape().c - cb * kChannelBlock);
}

}  // namespace

// ---------------------------------------------------------------- Activation

const char* to_string(ActivationKind kind) noexcept {
  switch (kind) {
    case ActivationKind::None: return "none";
    case ActivationKind::Relu: return "relu";
    case ActivationKind::LeakyRelu: return "leaky_relu";
    case ActivationKind::Sigmoid: return "sigmoid";
  }
  return "?";
}

Status Activation::validate() const {
  if (kind == ActivationKind::LeakyRelu && !(std::isfinite(slope) && slope >= 0.0f && slope < 1.0f))
    return Status::failure("slope: LeakyRelu slope must be in [0, 1), got " + std::to_string(slope));
  return Status::ok();
}

ActivationOp ActivationOp::create(const Activation& act) {
  if (const Status s = act.validate(); !s) bad("ActivationOp", s.message());
  ActivationOp op;
  op.act_ = act;
  return op;
}

void ActivationOp::prepare(const Context& ctx, const TensorView& x, const TensorView& y) {
  check_ctx("ActivationOp", ctx);
  if (x.empty()) bad("ActivationOp", "tensor 'x' is empty");
  check_same("ActivationOp", "y", x, y);
  x_ = x;
  y_ = y;
  threads_ = ctx.threads;
}

void ActivationOp::run() const noexcept {
  const std::int64_t plane = x_.shape().spatial() * x_.wstride();
  const std::int64_t stride = x_.wstride();
  const Activation a = act_;
  for_planes(x_, threads_, [&](int n, int cb) {
    const float* src = x_.data() + n * x_.nstride() + cb * x_.cstride();
    float* dst = y_.data() + n * y_.nstride() + cb * y_.cstride();
    const int nl = lanes(x_, cb);
    if (nl == stride) {
      switch (a.kind) {
        case ActivationKind::None: std::copy(src, src + plane, dst); break;
        case ActivationKind::Relu:
          for (std::int64_t i = 0; i < plane; ++i) dst[i] = std::max(src[i], 0.0f);
          break;
        case ActivationKind::LeakyRelu:
          for (std::int64_t i = 0; i < plane; ++i) dst[i] = src[i] > 0.0f ? src[i] : src[i] * a.slope;
          break;
        case ActivationKind::Sigmoid:
          for (std::int64_t i = 0; i < plane; ++i) dst[i] = 1.0f / (1.0f + std::exp(-src[i]));
          break;
      }
    } else {  // last, partial block: padding lanes stay zero (per pixel: no modulo per element)
      for (std::int64_t i = 0; i < plane; i += stride) {
        for (int l = 0; l < nl; ++l) dst[i + l] = apply_activation(a, src[i + l]);
        for (std::int64_t l = nl; l < stride; ++l) dst[i + l] = 0.0f;
      }
    }
  });
}

// ---------------------------------------------------------------- BatchNorm (unfolded)

BatchNormOp BatchNormOp::create(const BatchNormParams& params) {
  if (const Status s = params.validate(); !s) bad("BatchNormOp", s.message());
  BatchNormOp op;
  const std::size_t c = params.gamma.size();
  op.scale_.resize(c);
  op.shift_.resize(c);
  for (std::size_t i = 0; i < c; ++i) {
    const double s = params.gamma[i] / std::sqrt(static_cast<double>(params.var[i]) + params.eps);
    op.scale_[i] = static_cast<float>(s);
    op.shift_[i] = static_cast<float>(params.beta[i] - params.mean[i] * s);
  }
  return op;
}

void BatchNormOp::prepare(const Context& ctx, const TensorView& x, const TensorView& y) {
  check_ctx("BatchNormOp", ctx);
  if (x.empty()) bad("BatchNormOp", "tensor 'x' is empty");
  if (x.shape().c != static_cast<int>(scale_.size()))
    bad("BatchNormOp", "x has " + std::to_string(x.shape().c) + " channels (shape " +
                           to_string(x.shape()) + "), expected " + std::to_string(scale_.size()));
  check_same("BatchNormOp", "y", x, y);
  x_ = x;
  y_ = y;
  threads_ = ctx.threads;
}

void BatchNormOp::run() const noexcept {
  const std::int64_t pixels = x_.shape().spatial();
  const bool blocked = is_blocked(x_.layout());
  for_planes(x_, threads_, [&](int n, int cb) {
    const float* src = x_.data() + n * x_.nstride() + cb * x_.cstride();
    float* dst = y_.data() + n * y_.nstride() + cb * y_.cstride();
    if (!blocked) {
      const float s = scale_[static_cast<std::size_t>(cb)], t = shift_[static_cast<std::size_t>(cb)];
      for (std::int64_t i = 0; i < pixels; ++i) dst[i] = src[i] * s + t;
      return;
    }
    float s[kChannelBlock] = {}, t[kChannelBlock] = {};  // padding lanes map to 0
    for (int l = 0; l < lanes(x_, cb); ++l) {
      s[l] = scale_[static_cast<std::size_t>(cb * kChannelBlock + l)];
      t[l] = shift_[static_cast<std::size_t>(cb * kChannelBlock + l)];
    }
    for (std::int64_t i = 0; i < pixels; ++i)
      for (int l = 0; l < kChannelBlock; ++l)
        dst[i * kChannelBlock + l] = src[i * kChannelBlock + l] * s[l] + t[l];
  });
}

// ---------------------------------------------------------------- Add

AddOp AddOp::create(const Activation& act) {
  if (const Status s = act.validate(); !s) bad("AddOp", s.message());
  AddOp op;
  op.act_ = act;
  return op;
}

void AddOp::prepare(const Context& ctx, const TensorView& a, const TensorView& b,
                    const TensorView& y) {
  check_ctx("AddOp", ctx);
  if (a.empty()) bad("AddOp", "tensor 'a' is empty");
  check_same("AddOp", "b", a, b);
  check_same("AddOp", "y", a, y);
  a_ = a;
  b_ = b;
  y_ = y;
  threads_ = ctx.threads;
}

void AddOp::run() const noexcept {
  const std::int64_t plane = a_.shape().spatial() * a_.wstride();
  const Activation act = act_;
  for_planes(a_, threads_, [&](int n, int cb) {
    const float* pa = a_.data() + n * a_.nstride() + cb * a_.cstride();
    const float* pb = b_.data() + n * b_.nstride() + cb * b_.cstride();
    float* py = y_.data() + n * y_.nstride() + cb * y_.cstride();
    switch (act.kind) {
      case ActivationKind::None:
        for (std::int64_t i = 0; i < plane; ++i) py[i] = pa[i] + pb[i];
        break;
      case ActivationKind::Relu:
        for (std::int64_t i = 0; i < plane; ++i) py[i] = std::max(pa[i] + pb[i], 0.0f);
        break;
      default: {
        const int nl = lanes(a_, cb);
        const std::int64_t st = a_.wstride();
        for (std::int64_t i = 0; i < plane; ++i)
          py[i] = (i % st) < nl ? apply_activation(act, pa[i] + pb[i]) : 0.0f;
      }
    }
  });
}

// ---------------------------------------------------------------- MaxPool

Status MaxPoolParams::validate() const {
  if (kernel < 1 || kernel > 8) return Status::failure("kernel must be in [1, 8], got " + std::to_string(kernel));
  if (stride < 1 || stride > 8) return Status::failure("stride must be in [1, 8], got " + std::to_string(stride));
  return Status::ok();
}

MaxPoolOp MaxPoolOp::create(const MaxPoolParams& params) {
  if (const Status s = params.validate(); !s) bad("MaxPoolOp", s.message());
  MaxPoolOp op;
  op.params_ = params;
  return op;
}

Shape MaxPoolOp::output_shape(const Shape& in) const noexcept {
  auto o = [&](int v) { return v < params_.kernel ? 0 : (v - params_.kernel) / params_.stride + 1; };
  Shape s = in;
  s.h = o(in.h);
  s.w = o(in.w);
  if (in.d > 1) s.d = o(in.d);  // 2-D layouts have d == 1 and are not pooled over it
  return s;
}

void MaxPoolOp::prepare(const Context& ctx, const TensorView& x, const TensorView& y) {
  check_ctx("MaxPoolOp", ctx);
  if (x.empty() || y.empty()) bad("MaxPoolOp", "tensors must not be empty");
  require_layout("MaxPoolOp", "y", x.layout(), y.layout());
  Shape os = output_shape(x.shape());
  if (is_3d(x.layout())) {
    const int k = params_.kernel, s = params_.stride, d = x.shape().d;
    os.d = d < k ? 0 : (d - k) / s + 1;
  }
  if (os.d < 1 || os.h < 1 || os.w < 1)
    bad("MaxPoolOp", "input shape " + to_string(x.shape()) + " is smaller than the window");
  require_shape("MaxPoolOp", "y", os, y.shape());
  if (x.data() == y.data()) bad("MaxPoolOp", "x and y must not alias");
  x_ = x;
  y_ = y;
  threads_ = ctx.threads;
}

void MaxPoolOp::run() const noexcept {
  const Shape is = x_.shape(), os = y_.shape();
  const int k = params_.kernel, s = params_.stride;
  const int kd = is_3d(x_.layout()) ? k : 1, sd = is_3d(x_.layout()) ? s : 1;
  const int L = static_cast<int>(x_.wstride());  // 16 lanes (blocked) or 1 (plain)
  for_planes(x_, threads_, [&](int n, int cb) {
    const float* src = x_.data() + n * x_.nstride() + cb * x_.cstride();
    float* dst = y_.data() + n * y_.nstride() + cb * y_.cstride();
    for (int oz = 0; oz < os.d; ++oz)
      for (int oy = 0; oy < os.h; ++oy)
        for (int ox = 0; ox < os.w; ++ox) {
          float m[kChannelBlock];
          for (int l = 0; l < L; ++l) m[l] = -std::numeric_limits<float>::infinity();
          for (int dz = 0; dz < kd; ++dz)
            for (int dy = 0; dy < k; ++dy) {
              const float* r = src + ((std::int64_t{oz * sd + dz} * is.h + oy * s + dy) * is.w + ox * s) * L;
              for (int dx = 0; dx < k; ++dx)
                for (int l = 0; l < L; ++l) m[l] = std::max(m[l], r[dx * L + l]);
            }
          float* o = dst + ((std::int64_t{oz} * os.h + oy) * os.w + ox) * L;
          for (int l = 0; l < L; ++l) o[l] = m[l];
        }
  });
}

// ---------------------------------------------------------------- Bilinear upsampling

Status UpsampleBilinearParams::validate() const {
  if (scale < 1 || scale > 8) return Status::failure("scale must be in [1, 8], got " + std::to_string(scale));
  return Status::ok();
}

UpsampleBilinearOp UpsampleBilinearOp::create(const UpsampleBilinearParams& params) {
  if (const Status s = params.validate(); !s) bad("UpsampleBilinearOp", s.message());
  UpsampleBilinearOp op;
  op.params_ = params;
  return op;
}

Shape UpsampleBilinearOp::output_shape(const Shape& in) const noexcept {
  Shape s = in;
  s.h *= params_.scale;
  s.w *= params_.scale;
  return s;
}

void UpsampleBilinearOp::prepare(const Context& ctx, const TensorView& x, const TensorView& y) {
  check_ctx("UpsampleBilinearOp", ctx);
  if (x.empty() || y.empty()) bad("UpsampleBilinearOp", "tensors must not be empty");
  if (is_3d(x.layout())) bad("UpsampleBilinearOp", "x must have a 2-D layout (NCHW or NC16HW)");
  require_layout("UpsampleBilinearOp", "y", x.layout(), y.layout());
  require_shape("UpsampleBilinearOp", "y", output_shape(x.shape()), y.shape());
  if (x.data() == y.data()) bad("UpsampleBilinearOp", "x and y must not alias");
  x_ = x;
  y_ = y;
  threads_ = ctx.threads;
}

void UpsampleBilinearOp::run() const noexcept {
  const Shape is = x_.shape(), os = y_.shape();
  const int L = static_cast<int>(x_.wstride());
  // align_corners=True: output o samples input o * (in - 1) / (out - 1).
  auto coord = [](int o, int in, int out, int& i0, int& i1, float& f) {
    const float src = out > 1 ? static_cast<float>(o) * static_cast<float>(in - 1) / static_cast<float>(out - 1) : 0.0f;
    i0 = std::min(static_cast<int>(src), in - 1);
    i1 = std::min(i0 + 1, in - 1);
    f = src - static_cast<float>(i0);
  };
  for_planes(x_, threads_, [&](int n, int cb) {
    const float* src = x_.data() + n * x_.nstride() + cb * x_.cstride();
    float* dst = y_.data() + n * y_.nstride() + cb * y_.cstride();
    for (int oy = 0; oy < os.h; ++oy) {
      int y0, y1;
      float fy;
      coord(oy, is.h, os.h, y0, y1, fy);
      const float* r0 = src + std::int64_t{y0} * is.w * L;
      const float* r1 = src + std::int64_t{y1} * is.w * L;
      float* o = dst + std::int64_t{oy} * os.w * L;
      for (int ox = 0; ox < os.w; ++ox) {
        int x0, x1;
        float fx;
        coord(ox, is.w, os.w, x0, x1, fx);
        const float w00 = (1 - fy) * (1 - fx), w01 = (1 - fy) * fx, w10 = fy * (1 - fx), w11 = fy * fx;
        for (int l = 0; l < L; ++l)
          o[ox * L + l] = w00 * r0[x0 * L + l] + w01 * r0[x1 * L + l] + w10 * r1[x0 * L + l] +
                          w11 * r1[x1 * L + l];
      }
    }
  });
}

}  // namespace henav::ssc
