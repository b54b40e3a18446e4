#include "henav/ssc/ops/subm_conv3d.hpp"

#include <algorithm>
#include <string>

#include "henav/core/assert.hpp"
#include "henav/core/error.hpp"
#include "henav/ssc/detail/sparse_kernels.hpp"

namespace henav::ssc {

Status SubmConv3dParams::validate() const {
  if (in_channels < 1) return Status::failure("SubmConv3dParams.in_channels must be >= 1, got " + std::to_string(in_channels));
  if (out_channels < 1) return Status::failure("SubmConv3dParams.out_channels must be >= 1, got " + std::to_string(out_channels));
  if (kernel_size < 1 || kernel_size > 7 || kernel_size % 2 == 0)
    return Status::failure("SubmConv3dParams.kernel_size must be odd in [1, 7], got " + std::to_string(kernel_size));
  if (dilation < 1) return Status::failure("SubmConv3dParams.dilation must be >= 1, got " + std::to_string(dilation));
  if (activation != SubmActivation::None && activation != SubmActivation::Relu && activation != SubmActivation::LeakyRelu)
    return Status::failure("SubmConv3dParams.activation is not a known value");
  if (!(negative_slope == negative_slope)) return Status::failure("SubmConv3dParams.negative_slope is NaN");
  return Status::ok();
}

SubmConv3d::SubmConv3d(const SubmConv3dParams& params, const float* weight, const float* bias) : params_(params) {
  if (const Status s = params.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "SubmConv3d");
  if (!weight) throw Error(ErrorCode::InvalidArgument, "SubmConv3d weight is null", "SubmConv3d.weight");
  if (params.has_bias != (bias != nullptr))
    throw Error(ErrorCode::InvalidArgument,
                params.has_bias ? "has_bias is set but bias is null" : "bias given but has_bias is false",
                "SubmConv3d.bias");
  const int cin = params.in_channels, cout = params.out_channels;
  const int kv = params.kernel_size * params.kernel_size * params.kernel_size;
  packed_.resize(static_cast<std::size_t>(kv) * cin * cout);
  if (params.kernel_size == 1 && params.spconv_kernel1_quirk) {
    // spconv 2.x: reshape(W_flat, [C_in, C_out]) is the input->output matrix; already our layout.
    std::copy(weight, weight + static_cast<std::size_t>(cin) * cout, packed_.begin());
  } else {
    // KRSC [o][k][i] -> [k][i][o]
    for (int o = 0; o < cout; ++o)
      for (int k = 0; k < kv; ++k)
        for (int i = 0; i < cin; ++i)
          packed_[(static_cast<std::size_t>(k) * cin + i) * cout + o] =
              weight[(static_cast<std::size_t>(o) * kv + k) * cin + i];
  }
  if (bias) bias_.assign(bias, bias + cout);
}

void SubmConv3d::prepare(const Context& ctx, RulebookCache& cache, const std::shared_ptr<const CoordSet>& coords) {
  if (!coords) throw Error(ErrorCode::InvalidArgument, "coordinate set is null", "SubmConv3d::prepare");
  if (ctx.threads < 1)
    throw Error(ErrorCode::InvalidArgument, "Context.threads must be >= 1, got " + std::to_string(ctx.threads),
                "SubmConv3d::prepare");
  RulebookGeometry g;
  g.kernel_size = params_.kernel_size;
  g.dilation = params_.dilation;
  rulebook_ = cache.get_or_build(coords, g, ctx.threads);
  rows_ = coords->size();
  threads_ = ctx.threads;
  reference_ = ctx.force_reference;
#if defined(HENAV_SSC_X86_KERNELS)
  avx512_ = !reference_ && ctx.isa() == Isa::Avx512 && params_.out_channels % 16 == 0;
#endif
  chunk_ = std::max<std::int64_t>(1, std::min(detail::subm_conv3d_gemm_tile_rows(), rulebook_->max_noncentre_pairs()));
  if (avx512_ || reference_) chunk_ = 0;  // no gather buffers
  gather_.assign(static_cast<std::size_t>(threads_ * chunk_ * params_.in_channels), 0.0f);
  product_.assign(static_cast<std::size_t>(threads_ * chunk_ * params_.out_channels), 0.0f);
  in_ = nullptr;
  out_ = nullptr;
  residual_ = nullptr;
}

void SubmConv3d::bind(const float* input, float* output, const float* residual) noexcept {
  in_ = input;
  out_ = output;
  residual_ = residual;
}

void SubmConv3d::run() noexcept {
  if (!rulebook_ || rows_ == 0) return;
  HENAV_ASSERT(in_ != nullptr && out_ != nullptr);
  detail::SubmConvArgs a;
  a.rulebook = rulebook_.get();
  a.rows = rows_;
  a.cin = params_.in_channels;
  a.cout = params_.out_channels;
  a.weight = packed_.data();
  a.bias = bias_.empty() ? nullptr : bias_.data();
  a.input = in_;
  a.output = out_;
  a.residual = residual_;
  a.activation = static_cast<int>(params_.activation);
  a.negative_slope = params_.negative_slope;
  if (reference_)
    detail::subm_conv3d_f32_ref(a);
#if defined(HENAV_SSC_X86_KERNELS)
  else if (avx512_)
    detail::subm_conv3d_f32_avx512(a, threads_);
#endif
  else
    detail::subm_conv3d_f32_gemm(a, threads_, gather_.data(), product_.data(), chunk_);
}

std::int64_t SubmConv3d::macs() const noexcept {
  return rulebook_ ? rulebook_->total_pairs() * params_.in_channels * params_.out_channels : 0;
}

}  // namespace henav::ssc
