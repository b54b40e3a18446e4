#pragma once
// Conv2d: stride 1, k x k (LBSCNet uses 3x3 pad 1 and 1x1), bias, optional folded BatchNorm
// and fused ReLU / LeakyReLU.
//
// Lifecycle: create (validate, fold BN) -> prepare (check shapes and layouts, choose the
// variant, pack the weights in the form that variant reads and drop the other fast form, bind
// buffers) -> run (noexcept, allocates nothing, writes the bound output). Variants, chosen at prepare from ctx.isa() and the layouts:
//   conv_f32_avx512_direct / conv_f32_avx2_direct   Nc16hw in and out
//   conv2d_f32_{avx512,avx2}_winograd2x2            Nc16hw, 3x3, dilation 1, output >= 16x16
//   conv2d_f32_{avx512,avx2}_winograd4x4            ... only when ConvAlgorithm asks for it;
//                                                   2.25x / 4x fewer multiplies; the
//                                                   transformed weights and a per-thread
//                                                   workspace are built in prepare (owned by
//                                                   the op, touched there)
//   conv_f32_ref                                    any layout (Nchw, or blocked on CPUs
//                                                   without AVX2, or ctx.force_reference)
// Weight layout: PyTorch [out][in][k][k]; bias [out] (empty means zero).
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/detail/aligned.hpp"
#include "henav/ssc/detail/conv_kernels.hpp"
#include "henav/ssc/ops/activation.hpp"
#include "henav/ssc/ops/batch_norm.hpp"
#include "henav/ssc/tensor.hpp"

namespace henav::ssc {

// Which fast kernel a Conv2d may use (the reference is still chosen by ctx.force_reference or
// the layout).
// Auto: F(2x2) for outputs >= 16x16, direct below; F(4x4) only when asked for (about 10x the
// rounding error of F(2x2)); 1x1 and dilated convs always run direct.
enum class ConvAlgorithm : std::uint8_t { Auto = 0, Direct = 1, Winograd2x2 = 2, Winograd4x4 = 3 };

namespace detail {
// Shared by Conv2d and Conv3d: owns the weights in both the reference and the packed form.
class ConvCore {
 public:
  void init(const ConvProblem& geometry, std::vector<float> weight, std::vector<float> bias,
            const BatchNormParams* bn, ConvAlgorithm algorithm = ConvAlgorithm::Auto);
  void prepare(const char* op, bool three_d, const Context& ctx, const TensorView& in,
               const TensorView& out);
  void run() const noexcept { kernel_(p_, in_, out_, threads_); }
  const char* variant() const noexcept { return variant_; }
  const ConvProblem& problem() const noexcept { return p_; }

 private:
  bool winograd_possible() const noexcept;
  void build_winograd(int m);
  void build_packed();
  ConvProblem p_{};
  std::vector<float> weight_, bias_;
  AlignedFloats packed_, packed_bias_;
  AlignedFloats winograd_, winograd_zero_, workspace_;  // empty unless Winograd is chosen
  int winograd_m_ = 0;                                  // the F(m x m) winograd_ holds (0: none)
  ConvAlgorithm algorithm_ = ConvAlgorithm::Auto;
  TensorView in_{}, out_{};
  ConvKernel kernel_ = &conv_f32_ref;
  const char* variant_ = "conv_f32_ref";
  int threads_ = 1;
};
}  // namespace detail

struct Conv2dParams {
  int in_channels = 0;
  int out_channels = 0;
  int kernel = 3;    // odd, 1..7
  int padding = 1;   // 0..kernel-1 (LBSCNet: kernel/2, "same")
  int dilation = 1;  // 1..4
  Activation activation{};  // None, Relu or LeakyRelu (Sigmoid is not fusable)
  ConvAlgorithm algorithm = ConvAlgorithm::Auto;  // Winograd needs kernel 3, dilation 1 (else direct)

  HENAV_API Status validate() const;
};

class HENAV_API Conv2d {
 public:
  // Throws henav::Error(InvalidArgument) naming the bad field or weight size.
  static Conv2d create(const Conv2dParams& params, std::vector<float> weight,
                       std::vector<float> bias, const BatchNormParams* bn = nullptr);

  const Conv2dParams& params() const noexcept { return params_; }
  Shape output_shape(const Shape& input) const noexcept;
  // Input and output: both Nc16hw or both Nchw, N >= 1; blocked data 64-byte aligned.
  // Throws henav::Error(InvalidArgument) naming the tensor and both shapes.
  void prepare(const Context& ctx, const TensorView& input, const TensorView& output);
  void run() const noexcept;
  const char* variant() const noexcept;  // the kernel prepare() chose
  // Nominal multiply-accumulates for an input shape (padding taps included).
  std::int64_t macs(const Shape& input) const noexcept;

 private:
  Conv2dParams params_{};
  detail::ConvCore core_{};
};

}  // namespace henav::ssc
