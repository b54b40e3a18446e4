#pragma once
// Submanifold sparse Conv3d (spconv SubMConv3d): outputs only at the input's active sites, in
// input row order; inactive or out-of-grid neighbours contribute 0; batches never mix.
//
// Weight layout (what the constructor takes): spconv 2.x KRSC, [C_out, kz, ky, kx, C_in]
// row-major, kernel axes in tensor order (z, y, x); offset numbering as in rulebook.hpp. The dense
// PyTorch equivalent is the permutation (0, 4, 1, 2, 3) to [C_out, C_in, kz, ky, kx].
// Kernel size 1 quirk (lbscnet-spec.md §6, spconv issue #450): spconv 2.x evaluates 1x1 convs
// as out = in · reshape(W_flat, [C_in, C_out]), i.e. the transpose of the natural KRSC reading.
// With `spconv_kernel1_quirk` (default true) we reproduce that; false gives W[o, 0, 0, 0, i].
//
// Lifecycle: construct (validate, pack weights) -> prepare (rulebook from the cache, buffers;
// may allocate and throw) -> bind (pointers) -> run (noexcept, no allocation).
#include <cstdint>
#include <memory>
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/rulebook.hpp"
#include "henav/ssc/sparse_tensor.hpp"

namespace henav::ssc {

// Named apart from ops/activation.hpp's Activation struct so both headers can meet in one TU.
enum class SubmActivation : std::uint8_t { None = 0, Relu = 1, LeakyRelu = 2 };

struct HENAV_API SubmConv3dParams {
  int in_channels = 0;
  int out_channels = 0;
  int kernel_size = 3;  // odd, 1..7
  int dilation = 1;
  bool has_bias = false;  // LBSCNet's SubM convs have none; folded BN supplies one
  SubmActivation activation = SubmActivation::None;
  float negative_slope = 0.1f;      // LeakyRelu only (LBSCNet SFE uses 0.1)
  bool spconv_kernel1_quirk = true;  // see the header comment
  Status validate() const;           // names the bad field
};

class HENAV_API SubmConv3d {
 public:
  // `weight`: C_out*K^3*C_in floats in KRSC; `bias`: C_out floats or nullptr (required iff
  // has_bias). Throws henav::Error(InvalidArgument) naming the bad field.
  SubmConv3d(const SubmConv3dParams& params, const float* weight, const float* bias);

  // Gets (or builds) the rulebook for `coords` from `cache` and sizes the per-thread buffers.
  // Keeps a reference to ctx's thread count and reference flag as of this call.
  void prepare(const Context& ctx, RulebookCache& cache, const std::shared_ptr<const CoordSet>& coords);

  // input [N, C_in], output [N, C_out] (must not alias input), residual [N, C_out] or nullptr:
  // output = act(conv(input) + bias + residual). The pointers must stay valid until run().
  void bind(const float* input, float* output, const float* residual = nullptr) noexcept;
  void run() noexcept;

  const SubmConv3dParams& params() const noexcept { return params_; }
  const Rulebook* rulebook() const noexcept { return rulebook_.get(); }
  // Packed weights [K^3][C_in][C_out] (input->output matrices per offset, quirk applied).
  const std::vector<float>& packed_weight() const noexcept { return packed_; }
  // Multiply-accumulates of one run (pairs * C_in * C_out).
  std::int64_t macs() const noexcept;
  // The kernel prepare() chose: subm_conv3d_f32_ref, subm_conv3d_f32_avx512 (C_out % 16 == 0 on
  // AVX-512 CPUs) or subm_conv3d_f32_gemm (Eigen).
  const char* variant() const noexcept {
    return reference_ ? "subm_conv3d_f32_ref" : avx512_ ? "subm_conv3d_f32_avx512" : "subm_conv3d_f32_gemm";
  }

 private:
  SubmConv3dParams params_;
  std::vector<float> packed_;
  std::vector<float> bias_;
  std::shared_ptr<const Rulebook> rulebook_;
  std::int64_t rows_ = 0;
  int threads_ = 1;
  bool reference_ = false;
  bool avx512_ = false;
  std::vector<float> gather_, product_;  // per thread, sized to the largest chunk
  std::int64_t chunk_ = 0;
  const float* in_ = nullptr;
  float* out_ = nullptr;
  const float* residual_ = nullptr;
};

}  // namespace henav::ssc
