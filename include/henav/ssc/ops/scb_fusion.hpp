#pragma once
// SCB-Fusion (BEVFusionv1, lbscnet-spec 2.3), channel count C:
//   s' = Conv1x1(C/2 -> C)(sem),  g' = Conv1x1(C/2 -> C)(com)     (no adapter on bev)
//   w_t = sigmoid(Conv1x1(C -> C)(GlobalAvgPool(t)))  for t in (bev, s', g')
//   F = bev * w_bev + s' * w_sem + g' * w_com
//   out = CCA_C(F)                                                  (no conv after the CCA)
// Composed from Conv2d (the adapters: blocked layouts get the optimised 1x1 kernels),
// ChannelAttention and CrissCrossAttention; the intermediates s', g', F live in a workspace
// sized at prepare. Lifecycle: create -> prepare (may allocate) -> run (noexcept, no
// allocation). Weight layouts: PyTorch [out][in] for every 1x1 conv, biases [out].
#include <cstddef>
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/detail/aligned.hpp"
#include "henav/ssc/ops/channel_attention.hpp"
#include "henav/ssc/ops/conv2d.hpp"
#include "henav/ssc/ops/criss_cross_attention.hpp"
#include "henav/ssc/tensor.hpp"

namespace henav::ssc {

struct ScbFusionParams {
  int channels = 0;  // C: even, 2..4096; sem and com have C/2 channels

  HENAV_API Status validate() const;
};

struct ScbFusionWeights {
  std::vector<float> sem_adapter_weight, sem_adapter_bias;  // [C][C/2], [C]
  std::vector<float> com_adapter_weight, com_adapter_bias;  // [C][C/2], [C]
  std::vector<float> bev_att_weight, bev_att_bias;          // [C][C], [C]
  std::vector<float> sem_att_weight, sem_att_bias;          // applied to s'
  std::vector<float> com_att_weight, com_att_bias;          // applied to g'
  CrissCrossAttentionWeights cca;                            // C -> C
};

class HENAV_API ScbFusion {
 public:
  // Throws henav::Error(InvalidArgument) naming the bad field or weight.
  static ScbFusion create(const ScbFusionParams& params, ScbFusionWeights weights);

  const ScbFusionParams& params() const noexcept { return params_; }
  // bev [N, C, H, W], sem and com [N, C/2, H, W], out [N, C, H, W]; all Nchw or all Nc16hw.
  // out may alias bev. Throws henav::Error(InvalidArgument) naming the tensor and both shapes.
  void prepare(const Context& ctx, const TensorView& bev, const TensorView& sem,
               const TensorView& com, const TensorView& out);
  void run() const noexcept;
  const char* variant() const noexcept { return cca_.variant(); }  // the CCA's variant
  std::int64_t macs(const Shape& bev) const noexcept;

 private:
  ScbFusionParams params_{};
  Conv2d sem_adapter_, com_adapter_;
  ChannelAttention bev_att_, sem_att_, com_att_;
  CrissCrossAttention cca_;
  detail::AlignedFloats work_;  // s', g', F
  std::vector<float> gates_;    // [3][N][C]
  TensorView bev_{}, s_{}, g_{}, f_{};
  float* gate_ptr_ = nullptr;
  int threads_ = 1;
};

}  // namespace henav::ssc
