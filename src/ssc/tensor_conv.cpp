// Conv2d, Conv3d and Conv3dBinaryInput: parameter checks, weight packing and dispatch.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/conv2d.hpp"
#include "henav/ssc/ops/conv3d.hpp"

namespace henav::ssc {

namespace {

Status check_activation(const Activation& a) {
  if (a.kind == ActivationKind::Sigmoid)
    return Status::failure("activation: Sigmoid cannot be fused into a conv");
  return a.validate();
}

Status check_conv(int in_c, int out_c, int k, int pad, int dil, const Activation& act) {
  if (in_c <= 0) return Status::failure("in_channels must be > 0, got " + std::to_string(in_c));
  if (out_c <= 0) return Status::failure("out_channels must be > 0, got " + std::to_string(out_c));
  if (k < 1 || k > 7 || k % 2 == 0)
    return Status::failure("kernel must be odd in [1, 7], got " + std::to_string(k));
  if (dil < 1 || dil > 4) return Status::failure("dilation must be in [1, 4], got " + std::to_string(dil));
  if (pad < 0 || pad > dil * (k - 1))
    return Status::failure("padding must be in [0, dilation*(kernel-1)], got " + std::to_string(pad));
  return check_activation(act);
}

[[noreturn]] void bad(const char* op, const std::string& msg) {
  throw Error(ErrorCode::InvalidArgument, std::string(op) + ": " + msg, op);
}

void check_weights(const char* op, std::size_t expected_w, std::size_t got_w, int cout,
                   std::size_t got_b) {
  if (got_w != expected_w)
    bad(op, "weight has " + std::to_string(got_w) + " values, expected " + std::to_string(expected_w));
  if (got_b != 0 && got_b != static_cast<std::size_t>(cout))
    bad(op, "bias has " + std::to_string(got_b) + " values, expected " + std::to_string(cout) + " or 0");
}

bool aligned64(const void* p) { return reinterpret_cast<std::uintptr_t>(p) % 64 == 0; }

// ConvAlgorithm::Auto picks Winograd F(2x2, 3x3) for outputs with at least this many pixels
// (measured faster than direct on every LBSCNet shape down to 16x16, docs/ssc/ops.md); smaller
// maps run direct. F(4x4, 3x3) is faster still but only on request: used for every layer it
// breaks the full-grid semantickitti parity tolerance (docs/ssc/ops.md).
constexpr std::int64_t kWinogradMinPixels = 16 * 16;

}  // namespace

// ---------------------------------------------------------------- BatchNorm folding

Status BatchNormParams::validate() const {
  const std::size_t c = gamma.size();
  if (c == 0) return Status::failure("gamma: must not be empty");
  if (beta.size() != c) return Status::failure("beta: size differs from gamma");
  if (mean.size() != c) return Status::failure("mean: size differs from gamma");
  if (var.size() != c) return Status::failure("var: size differs from gamma");
  if (!(eps > 0.0f) || !std::isfinite(eps)) return Status::failure("eps: must be finite and > 0");
  for (std::size_t i = 0; i < c; ++i) {
    if (!std::isfinite(gamma[i]) || !std::isfinite(beta[i]) || !std::isfinite(mean[i]) ||
        !std::isfinite(var[i]))
      return Status::failure("channel " + std::to_string(i) + ": non-finite value");
    if (!(var[i] + eps > 0.0f)) return Status::failure("var: var + eps must be > 0");
  }
  return Status::ok();
}

void fold_batch_norm(const BatchNormParams& bn, int out_channels, std::vector<float>& weight,
                     std::vector<float>& bias) {
  if (const Status s = bn.validate(); !s) bad("fold_batch_norm", s.message());
  if (bn.channels() != out_channels)
    bad("fold_batch_norm", "batch norm has " + std::to_string(bn.channels()) +
                               " channels, the conv has " + std::to_string(out_channels));
  if (out_channels <= 0 || weight.size() % static_cast<std::size_t>(out_channels) != 0)
    bad("fold_batch_norm", "weight size is not a multiple of out_channels");
  if (bias.empty()) bias.assign(static_cast<std::size_t>(out_channels), 0.0f);
  const std::size_t per = weight.size() / static_cast<std::size_t>(out_channels);
  for (std::size_t o = 0; o < static_cast<std::size_t>(out_channels); ++o) {
    const double s = static_cast<double>(bn.gamma[o]) / std::sqrt(static_cast<double>(bn.var[o]) + bn.eps);
    for (std::size_t i = 0; i < per; ++i)
      weight[o * per + i] = static_cast<float>(weight[o * per + i] * s);
    bias[o] = static_cast<float>((bias[o] - static_cast<double>(bn.mean[o])) * s + bn.beta[o]);
  }
}

// ---------------------------------------------------------------- ConvCore

namespace detail {

void ConvCore::init(const ConvProblem& geometry, std::vector<float> weight,
                    std::vector<float> bias, const BatchNormParams* bn, ConvAlgorithm algorithm) {
  p_ = geometry;
  algorithm_ = algorithm;
  weight_ = std::move(weight);
  bias_ = std::move(bias);
  if (bn != nullptr) fold_batch_norm(*bn, p_.cout, weight_, bias_);
  if (bias_.empty()) bias_.assign(static_cast<std::size_t>(p_.cout), 0.0f);
  // The direct kernels' packing is built at prepare time, only when a direct kernel is chosen.
  AlignedFloats().swap(packed_);
  const int cbo = round_up_channels(p_.cout) / kChannelBlock;
  packed_bias_.assign(static_cast<std::size_t>(cbo) * kChannelBlock, 0.0f);
  for (int co = 0; co < p_.cout; ++co) packed_bias_[static_cast<std::size_t>(co)] = bias_[static_cast<std::size_t>(co)];
  winograd_.clear();
  winograd_zero_.clear();
  winograd_m_ = 0;
  p_.weight = weight_.data();
  p_.bias = bias_.data();
  p_.packed = nullptr;
  p_.packed_bias = packed_bias_.data();
  p_.winograd = nullptr;
  p_.winograd_zero_bias = nullptr;
}

// U = G g G^T per (co, ci) for F(m x m, 3x3), in double, rounded once; packed
// [(m+2)^2 positions][cbo][cbi][16 ci][16 co]. Built at prepare time for the m chosen.
void ConvCore::build_winograd(int m) {
  if (winograd_m_ == m) return;
  static constexpr double kG2[4][3] = {{1, 0, 0}, {0.5, 0.5, 0.5}, {0.5, -0.5, 0.5}, {0, 0, 1}};
  static constexpr double kG4[6][3] = {{1.0 / 4, 0, 0},           {-1.0 / 6, -1.0 / 6, -1.0 / 6},
                                       {-1.0 / 6, 1.0 / 6, -1.0 / 6}, {1.0 / 24, 1.0 / 12, 1.0 / 6},
                                       {1.0 / 24, -1.0 / 12, 1.0 / 6}, {0, 0, 1}};
  const int alpha = m + 2;
  const auto G = [&](int r, int c) { return m == 2 ? kG2[r][c] : kG4[r][c]; };
  const int cbi = round_up_channels(p_.cin) / kChannelBlock;
  const int cbo = round_up_channels(p_.cout) / kChannelBlock;
  const std::size_t pos_stride = static_cast<std::size_t>(cbo) * cbi * kChannelBlock * kChannelBlock;
  AlignedFloats().swap(winograd_);
  winograd_.assign(static_cast<std::size_t>(alpha) * alpha * pos_stride, 0.0f);
  for (int co = 0; co < p_.cout; ++co)
    for (int ci = 0; ci < p_.cin; ++ci) {
      const float* g = weight_.data() + (static_cast<std::size_t>(co) * p_.cin + ci) * 9;
      double gt[6][3];  // G g
      for (int r = 0; r < alpha; ++r)
        for (int c = 0; c < 3; ++c) gt[r][c] = G(r, 0) * g[c] + G(r, 1) * g[3 + c] + G(r, 2) * g[6 + c];
      for (int r = 0; r < alpha; ++r)
        for (int c = 0; c < alpha; ++c) {
          const double u = gt[r][0] * G(c, 0) + gt[r][1] * G(c, 1) + gt[r][2] * G(c, 2);
          const std::size_t dst = static_cast<std::size_t>(r * alpha + c) * pos_stride +
                                  ((static_cast<std::size_t>(co / kChannelBlock) * cbi + ci / kChannelBlock) *
                                       kChannelBlock + ci % kChannelBlock) * kChannelBlock + co % kChannelBlock;
          winograd_[dst] = static_cast<float>(u);
        }
    }
  winograd_zero_.assign(static_cast<std::size_t>(cbo) * kChannelBlock, 0.0f);
  winograd_m_ = m;
}

// Pack [cb_out][cb_in][tap][16 ci][16 co], zero-padded, for the direct kernels.
void ConvCore::build_packed() {
  const int cbi = round_up_channels(p_.cin) / kChannelBlock;
  const int cbo = round_up_channels(p_.cout) / kChannelBlock;
  const int taps = p_.taps();
  packed_.assign(static_cast<std::size_t>(cbo) * cbi * taps * kChannelBlock * kChannelBlock, 0.0f);
  for (int co = 0; co < p_.cout; ++co)
    for (int ci = 0; ci < p_.cin; ++ci)
      for (int t = 0; t < taps; ++t) {
        const std::size_t src = (static_cast<std::size_t>(co) * p_.cin + ci) * taps + t;
        const std::size_t dst =
            ((((static_cast<std::size_t>(co / kChannelBlock) * cbi + ci / kChannelBlock) * taps + t) *
                  kChannelBlock + ci % kChannelBlock) * kChannelBlock) + co % kChannelBlock;
        packed_[dst] = weight_[src];
      }
}

bool ConvCore::winograd_possible() const noexcept {
  return p_.kd == 1 && p_.kh == 3 && p_.kw == 3 && p_.dh == 1 && p_.dw == 1 && p_.sh == 1 && p_.sw == 1 &&
         p_.sd == 1 && p_.pd == 0;
}

void ConvCore::prepare(const char* op, bool three_d, const Context& ctx, const TensorView& in,
                       const TensorView& out) {
  if (ctx.threads < 1) bad(op, "ctx.threads must be >= 1, got " + std::to_string(ctx.threads));
  if (in.empty()) bad(op, "input view is empty");
  if (out.empty()) bad(op, "output view is empty");
  if (is_3d(in.layout()) != three_d)
    bad(op, std::string("input has layout ") + to_string(in.layout()) +
                (three_d ? ", expected NCDHW or NC16DHW" : ", expected NCHW or NC16HW"));
  require_layout(op, "output", in.layout(), out.layout());
  if (in.shape().c != p_.cin)
    bad(op, "input has " + std::to_string(in.shape().c) + " channels (shape " +
                to_string(in.shape()) + "), expected " + std::to_string(p_.cin));
  const Shape os = p_.output_shape(in.shape());
  if (os.d < 1 || os.h < 1 || os.w < 1)
    bad(op, "input shape " + to_string(in.shape()) + " is too small for the kernel");
  require_shape(op, "output", os, out.shape());
  if (in.data() == out.data()) bad(op, "input and output must not alias");

  threads_ = ctx.threads;
  kernel_ = &conv_f32_ref;
  variant_ = "conv_f32_ref";
  if (is_blocked(in.layout())) {
    if (!aligned64(in.data()) || !aligned64(out.data()))
      bad(op, "blocked input and output data must be 64-byte aligned");
#if defined(HENAV_SSC_X86_KERNELS)
    const bool unit_stride = p_.sd == 1 && p_.sh == 1 && p_.sw == 1;
    if (unit_stride && ctx.isa() == Isa::Avx512) {
      kernel_ = &conv_f32_avx512_direct;
      variant_ = "conv_f32_avx512_direct";
    } else if (unit_stride && ctx.isa() == Isa::Avx2) {
      kernel_ = &conv_f32_avx2_direct;
      variant_ = "conv_f32_avx2_direct";
    }
    const std::int64_t px = std::int64_t{out.shape().h} * out.shape().w;
    int m = 0;
    if (!three_d && winograd_possible() && kernel_ != &conv_f32_ref) {
      if (algorithm_ == ConvAlgorithm::Winograd2x2) m = 2;
      else if (algorithm_ == ConvAlgorithm::Winograd4x4) m = 4;
      else if (algorithm_ == ConvAlgorithm::Auto) m = px >= kWinogradMinPixels ? 2 : 0;
    }
    if (m != 0) {
      build_winograd(m);
      const int cbi = in.channel_blocks(), cbo = out.channel_blocks();
      // Tiles per work item: V and M of one item ((m+2)^2 positions x (cin + cout) x tiles
      // floats) near 1 MiB, between 24 and 120 tiles, a multiple of 6 (the GEMM tile width).
      const std::int64_t per_tile = std::int64_t{m + 2} * (m + 2) * (cbi + cbo) * kChannelBlock * 4;
      int tiles = static_cast<int>(std::clamp<std::int64_t>((1 << 20) / per_tile, 24, 120));
      tiles -= tiles % 6;
      // Small maps: at least one work item per thread.
      const std::int64_t total = std::int64_t{(out.shape().h + m - 1) / m} * ((out.shape().w + m - 1) / m);
      tiles = static_cast<int>(std::max<std::int64_t>(1, std::min<std::int64_t>(tiles, (total + ctx.threads - 1) / ctx.threads)));
      // Deep layers on small maps (the decoder's first convs: U is 38-75 MiB, the tiles a
      // few MiB): one run over all tiles, output channels shared between the threads, so U
      // streams from memory once instead of once per tile run.
      int osplit = 1;
      const std::int64_t u_bytes = std::int64_t{m + 2} * (m + 2) * cbi * cbo * kChannelBlock * kChannelBlock * 4;
      if (u_bytes > per_tile * total && ctx.threads > 1 && cbo >= 2 * ctx.threads) {
        tiles = static_cast<int>(total);
        osplit = ctx.threads;
      }
      p_.winograd_tiles = tiles;
      p_.winograd_osplit = osplit;
      p_.winograd = winograd_.data();
      p_.winograd_zero_bias = winograd_zero_.data();
      const std::size_t need = static_cast<std::size_t>(ctx.threads) * static_cast<std::size_t>((m + 2) * (m + 2)) *
                               static_cast<std::size_t>(cbi + cbo) * static_cast<std::size_t>(tiles) * kChannelBlock;
      if (workspace_.size() < need) workspace_.assign(need, 0.0f);
      p_.workspace = workspace_.data();
      const bool avx512 = ctx.isa() == Isa::Avx512;
      if (m == 2) {
        kernel_ = avx512 ? &conv2d_f32_avx512_winograd2x2 : &conv2d_f32_avx2_winograd2x2;
        variant_ = avx512 ? "conv2d_f32_avx512_winograd2x2" : "conv2d_f32_avx2_winograd2x2";
      } else {
        kernel_ = avx512 ? &conv2d_f32_avx512_winograd4x4 : &conv2d_f32_avx2_winograd4x4;
        variant_ = avx512 ? "conv2d_f32_avx512_winograd4x4" : "conv2d_f32_avx2_winograd4x4";
      }
    }
    // Keep only the weight form the chosen kernel reads (the reference reads p_.weight).
    const bool direct = kernel_ == &conv_f32_avx512_direct || kernel_ == &conv_f32_avx2_direct;
    if (direct && packed_.empty()) build_packed();
    if (m != 0) AlignedFloats().swap(packed_);
    p_.packed = packed_.empty() ? nullptr : packed_.data();
    if (m == 0 && winograd_m_ != 0) {
      AlignedFloats().swap(winograd_);
      winograd_m_ = 0;
      p_.winograd = nullptr;
    }
#endif
  }
  in_ = in;
  out_ = out;
}

}  // namespace detail

// ---------------------------------------------------------------- Conv2d

Status Conv2dParams::validate() const {
  return check_conv(in_channels, out_channels, kernel, padding, dilation, activation);
}

namespace {
detail::ConvProblem geometry(int cin, int cout, int kd, int k, int pad_d, int pad, int dil_d,
                             int dil, const Activation& act) {
  detail::ConvProblem p;
  p.cin = cin;
  p.cout = cout;
  p.kd = kd;
  p.kh = p.kw = k;
  p.pd = pad_d;
  p.ph = p.pw = pad;
  p.dd = dil_d;
  p.dh = p.dw = dil;
  p.act = act;
  return p;
}
}  // namespace

Conv2d Conv2d::create(const Conv2dParams& params, std::vector<float> weight,
                      std::vector<float> bias, const BatchNormParams* bn) {
  if (const Status s = params.validate(); !s) bad("Conv2d", s.message());
  check_weights("Conv2d",
                static_cast<std::size_t>(params.out_channels) * params.in_channels * params.kernel *
                    params.kernel,
                weight.size(), params.out_channels, bias.size());
  Conv2d c;
  c.params_ = params;
  c.core_.init(geometry(params.in_channels, params.out_channels, 1, params.kernel, 0,
                        params.padding, 1, params.dilation, params.activation),
               std::move(weight), std::move(bias), bn, params.algorithm);
  return c;
}

Shape Conv2d::output_shape(const Shape& in) const noexcept {
  Shape s = core_.problem().output_shape(in);
  s.d = 1;
  return s;
}
void Conv2d::prepare(const Context& ctx, const TensorView& in, const TensorView& out) {
  core_.prepare("Conv2d", false, ctx, in, out);
}
void Conv2d::run() const noexcept { core_.run(); }
const char* Conv2d::variant() const noexcept { return core_.variant(); }
std::int64_t Conv2d::macs(const Shape& in) const noexcept {
  const Shape o = output_shape(in);
  return o.numel() * params_.in_channels * params_.kernel * params_.kernel;
}

// ---------------------------------------------------------------- Conv3d

Status Conv3dParams::validate() const {
  return check_conv(in_channels, out_channels, kernel, padding, dilation, activation);
}

Conv3d Conv3d::create(const Conv3dParams& params, std::vector<float> weight,
                      std::vector<float> bias, const BatchNormParams* bn) {
  if (const Status s = params.validate(); !s) bad("Conv3d", s.message());
  const std::size_t k = static_cast<std::size_t>(params.kernel);
  check_weights("Conv3d", static_cast<std::size_t>(params.out_channels) * params.in_channels * k * k * k,
                weight.size(), params.out_channels, bias.size());
  Conv3d c;
  c.params_ = params;
  c.core_.init(geometry(params.in_channels, params.out_channels, params.kernel, params.kernel,
                        params.padding, params.padding, params.dilation, params.dilation,
                        params.activation),
               std::move(weight), std::move(bias), bn);
  return c;
}

Shape Conv3d::output_shape(const Shape& in) const noexcept { return core_.problem().output_shape(in); }
void Conv3d::prepare(const Context& ctx, const TensorView& in, const TensorView& out) {
  core_.prepare("Conv3d", true, ctx, in, out);
}
void Conv3d::run() const noexcept { core_.run(); }
const char* Conv3d::variant() const noexcept { return core_.variant(); }
std::int64_t Conv3d::macs(const Shape& in) const noexcept {
  const std::int64_t k = params_.kernel;
  return output_shape(in).numel() * params_.in_channels * k * k * k;
}

// ---------------------------------------------------------------- Conv3dBinaryInput

Status Conv3dBinaryInputParams::validate() const {
  if (out_channels <= 0) return Status::failure("out_channels must be > 0, got " + std::to_string(out_channels));
  if (kernel < 1 || kernel > 9 || kernel % 2 == 0)
    return Status::failure("kernel must be odd in [1, 9], got " + std::to_string(kernel));
  if (stride < 1 || stride > 4) return Status::failure("stride must be in [1, 4], got " + std::to_string(stride));
  if (padding < 0 || padding >= kernel)
    return Status::failure("padding must be in [0, kernel-1], got " + std::to_string(padding));
  return check_activation(activation);
}

Conv3dBinaryInput Conv3dBinaryInput::create(const Conv3dBinaryInputParams& params,
                                            std::vector<float> weight, std::vector<float> bias) {
  if (const Status s = params.validate(); !s) bad("Conv3dBinaryInput", s.message());
  const int k = params.kernel, cout = params.out_channels;
  check_weights("Conv3dBinaryInput", static_cast<std::size_t>(cout) * k * k * k, weight.size(),
                cout, bias.size());
  Conv3dBinaryInput c;
  c.params_ = params;
  c.weight_ = std::move(weight);
  c.bias_ = std::move(bias);
  if (c.bias_.empty()) c.bias_.assign(static_cast<std::size_t>(cout), 0.0f);
  c.p_ = geometry(1, cout, k, k, params.padding, params.padding, 1, 1, params.activation);
  c.p_.sd = c.p_.sh = c.p_.sw = params.stride;
  c.p_.weight = c.weight_.data();
  c.p_.bias = c.bias_.data();
  // One weight vector per tap: the fast path adds it for every occupied input voxel.
  const int cpad = round_up_channels(cout), taps = k * k * k;
  c.taps_.assign(static_cast<std::size_t>(taps + 1) * cpad, 0.0f);
  for (int t = 0; t < taps; ++t)
    for (int o = 0; o < cout; ++o)
      c.taps_[static_cast<std::size_t>(t) * cpad + o] = c.weight_[static_cast<std::size_t>(o) * taps + t];
  for (int o = 0; o < cout; ++o)  // the last row holds the padded bias
    c.taps_[static_cast<std::size_t>(taps) * cpad + o] = c.bias_[static_cast<std::size_t>(o)];
  return c;
}

Shape Conv3dBinaryInput::output_shape(const Shape& in) const noexcept { return p_.output_shape(in); }

std::size_t Conv3dBinaryInput::workspace_bytes(const Shape& in) const noexcept {
  return static_cast<std::size_t>(in.n) * in.d * in.h * ((in.w + 63) / 64) * sizeof(std::uint64_t);
}

std::int64_t Conv3dBinaryInput::macs(const Shape& in) const noexcept {
  const std::int64_t k = params_.kernel;
  return output_shape(in).numel() * k * k * k;
}

void Conv3dBinaryInput::prepare(const Context& ctx, const TensorView& in, const TensorView& out,
                                void* workspace) {
  const char* op = "Conv3dBinaryInput";
  if (ctx.threads < 1) bad(op, "ctx.threads must be >= 1, got " + std::to_string(ctx.threads));
  if (in.empty() || out.empty()) bad(op, "input and output views must not be empty");
  require_layout(op, "input", Layout::Ncdhw, in.layout());
  if (in.shape().c != 1) bad(op, "input must have 1 channel, shape " + to_string(in.shape()));
  if (out.layout() != Layout::Nc16dhw && out.layout() != Layout::Ncdhw)
    bad(op, std::string("output has layout ") + to_string(out.layout()) + ", expected NC16DHW or NCDHW");
  const Shape os = p_.output_shape(in.shape());
  if (os.d < 1 || os.h < 1 || os.w < 1) bad(op, "input shape " + to_string(in.shape()) + " is too small");
  require_shape(op, "output", os, out.shape());
  fast_ = out.layout() == Layout::Nc16dhw && !ctx.force_reference;
  if (fast_) {
    if (workspace == nullptr) bad(op, "the fast path needs a workspace of workspace_bytes(input)");
    if (!aligned64(out.data()) || !aligned64(workspace)) bad(op, "output and workspace must be 64-byte aligned");
  }
  variant_ = fast_ ? "conv3d_binary_f32_scatter" : "conv_f32_ref";
  mask_ = static_cast<std::uint64_t*>(workspace);
  threads_ = ctx.threads;
  in_ = in;
  out_ = out;
}

void Conv3dBinaryInput::run() const noexcept {
  if (!fast_) {
    detail::conv_f32_ref(p_, in_, out_, 1);
    return;
  }
  const Shape is = in_.shape(), os = out_.shape();
  const int words = (is.w + 63) / 64;
  const int k = params_.kernel, s = params_.stride, pad = params_.padding;
  const int cbo = out_.channel_blocks();
  const int cpad = cbo * kChannelBlock;
  const float* taps = taps_.data();
  const float* bias = taps + static_cast<std::size_t>(k) * k * k * cpad;
  const int threads = threads_;
  // 1. Occupancy bitmask, one bit per input voxel (any non-zero value is occupied).
  const std::int64_t rows = std::int64_t{is.n} * is.d * is.h;
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
#endif
  for (std::int64_t r = 0; r < rows; ++r) {
    const int y = static_cast<int>(r % is.h), z = static_cast<int>(r / is.h % is.d),
              n = static_cast<int>(r / (std::int64_t{is.h} * is.d));
    const float* src = in_.data() + in_.offset(n, 0, z, y, 0);
    std::uint64_t* m = mask_ + r * words;
    for (int wi = 0; wi < words; ++wi) {
      std::uint64_t bits = 0;
      const int x1 = std::min(64, is.w - wi * 64);
      for (int b = 0; b < x1; ++b) bits |= static_cast<std::uint64_t>(src[wi * 64 + b] != 0.0f) << b;
      m[wi] = bits;
    }
  }
  // 2. Per output row: start from the bias, add each occupied tap's weight vector. Rows are
  // dealt out in small interleaved chunks: occupancy clusters in z (the floor), so contiguous
  // halves gave one thread most of the work (2 threads were 1.27x faster than one).
  const std::int64_t orows = std::int64_t{os.n} * os.d * os.h;
  const ActivationKind act = params_.activation.kind;
  const float slope = params_.activation.slope;
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static, 8) num_threads(threads) if (threads > 1)
#endif
  for (std::int64_t r = 0; r < orows; ++r) {
    const int oy = static_cast<int>(r % os.h), oz = static_cast<int>(r / os.h % os.d),
              n = static_cast<int>(r / (std::int64_t{os.h} * os.d));
    for (int cb = 0; cb < cbo; ++cb) {
      float* orow = out_.data() + out_.offset(n, cb * kChannelBlock, oz, oy, 0);
      const float* b = bias + cb * kChannelBlock;
      for (int ox = 0; ox < os.w; ++ox)
        for (int l = 0; l < kChannelBlock; ++l) orow[ox * kChannelBlock + l] = b[l];
      for (int kz = 0; kz < k; ++kz) {
        const int iz = oz * s + kz - pad;
        if (iz < 0 || iz >= is.d) continue;
        for (int ky = 0; ky < k; ++ky) {
          const int iy = oy * s + ky - pad;
          if (iy < 0 || iy >= is.h) continue;
          const std::uint64_t* m = mask_ + ((std::int64_t{n} * is.d + iz) * is.h + iy) * words;
          const float* trow = taps + static_cast<std::size_t>((kz * k + ky) * k) * cpad + cb * kChannelBlock;
          for (int wi = 0; wi < words; ++wi)
            for (std::uint64_t bits = m[wi]; bits != 0; bits &= bits - 1) {
              const int ix = wi * 64 + __builtin_ctzll(bits);
              // Outputs ox with ox*s + kx - pad == ix for some tap kx in [0, k).
              for (int kx = (ix + pad) % s; kx < k; kx += s) {
                const int ox = (ix + pad - kx) / s;
                if (ox < 0 || ox >= os.w) continue;
                const float* wv = trow + static_cast<std::size_t>(kx) * cpad;
                float* o = orow + ox * kChannelBlock;
                for (int l = 0; l < kChannelBlock; ++l) o[l] += wv[l];
              }
            }
        }
      }
      if (act != ActivationKind::None)
        for (int i = 0; i < os.w * kChannelBlock; ++i) {
          const float v = orow[i];
          orow[i] = v > 0.0f ? v : (act == ActivationKind::LeakyRelu ? v * slope : 0.0f);
        }
    }
  }
}

}  // namespace henav::ssc
