#pragma once
// Criss-cross attention (lbscnet-spec 3), R = 1, no 1/sqrt(C) scaling, no channel reduction:
//   Q = Wq X + bq, K = Wk X + bk, V = Wv X + bv (1x1, C -> C)
//   pixel (h, w) attends to its column (h' != h: the centre is masked to -inf there) and to
//   its row (w' = 0..W-1, centre included), one softmax over the H + W energies;
//   Y = gamma * (sum_h' A_H V[:, h', w] + sum_w' A_W V[:, h, w']) + X.
//
// Lifecycle: create (validate, stack and keep the weights) -> prepare (check shapes, choose
// the variant, size the internal workspace: may allocate) -> run (noexcept, allocates
// nothing). Variants, chosen at prepare from ctx.isa():
//   cca_f32_avx512_fused / cca_f32_avx2_fused  one fused pass: the Q/K/V projections per row,
//       then per block of 4 rows the column and row energies into a per-thread tile of
//       4 x (H + W) x W floats (never the H*W*(H+W) energy tensor), an exact max-subtracted
//       softmax over the joint H + W set, and the aggregation. Vectorised over w; threads
//       over row blocks.
//   cca_f32_ref  plain loops in double precision, materialising Q, K, V and the H + W
//       energies of one pixel at a time: the oracle.
// Layouts: x and y both Nchw or both Nc16hw, same shape, N >= 1 (y may alias x).
// Weight layout: PyTorch conv1x1 [out][in] (= [C][C][1][1]); biases [C] (empty means zero).
// For a z-folded blocked view (tensor.hpp: fold_depth_into_channels) permute the weights'
// in and out channels with folded_channel_index() before create.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/detail/aligned.hpp"
#include "henav/ssc/tensor.hpp"

namespace henav::ssc {

struct CrissCrossAttentionParams {
  int channels = 0;  // C, 1..4096

  HENAV_API Status validate() const;
};

struct CrissCrossAttentionWeights {
  std::vector<float> query_weight, query_bias;  // [C][C], [C]
  std::vector<float> key_weight, key_bias;
  std::vector<float> value_weight, value_bias;
  float gamma = 0.0f;  // learned residual scale (PyTorch initialises it to 0)
};

class HENAV_API CrissCrossAttention {
 public:
  // Throws henav::Error(InvalidArgument) naming the bad field or weight size.
  static CrissCrossAttention create(const CrissCrossAttentionParams& params,
                                    CrissCrossAttentionWeights weights);

  const CrissCrossAttentionParams& params() const noexcept { return params_; }
  // Throws henav::Error(InvalidArgument) naming the tensor and both shapes.
  void prepare(const Context& ctx, const TensorView& x, const TensorView& y);
  void run() const noexcept;
  const char* variant() const noexcept { return variant_; }
  // Nominal MACs: projections 3 C^2 HW + energies and aggregation 2 C HW (H + W).
  std::int64_t macs(const Shape& input) const noexcept;
  // Bytes of the internal workspace prepare() sized for the bound shape and thread count.
  std::size_t workspace_bytes() const noexcept { return work_.size() * sizeof(float) + ref_e_.size() * sizeof(double); }

 private:
  void run_fused() const noexcept;
  void run_reference() const noexcept;

  CrissCrossAttentionParams params_{};
  std::vector<float> wqkv_;  // [3C][C]: query, key, value rows
  std::vector<float> bqkv_;  // [3C]
  float gamma_ = 0.0f;
  TensorView x_{}, y_{};
  int threads_ = 1;
  int wp_ = 0;  // padded row width of the fused workspace (multiple of 32)
  enum class Kind : std::uint8_t { Reference, Avx2, Avx512 } kind_ = Kind::Reference;
  const char* variant_ = "cca_f32_ref";
  detail::AlignedFloats work_;
  std::vector<double> ref_e_;
  float* ws_ = nullptr;  // work_.data(), writable from run() const
  double* ref_ws_ = nullptr;
};

}  // namespace henav::ssc
