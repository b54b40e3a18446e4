#pragma once
// Channel attention of SCB-Fusion (lbscnet-spec 2.3 step 2):
//   w[n][c] = sigmoid(W * GlobalAvgPool(t[n]) + b)[c],  W: Conv1x1(C -> C) on [C, 1, 1]
// and, optionally, the scaled tensor y = t * w (per channel).
//
// Lifecycle: create (validate, keep weights) -> prepare (check shapes, bind buffers) -> run
// (noexcept, no allocation). One portable variant "channel_attention_f32": the pooling is a
// memory-bound pass (double accumulation), the C x C mat-vec is negligible.
// Weight layout: PyTorch conv1x1 [out][in]; bias [C] (empty means zero).
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/tensor.hpp"

namespace henav::ssc {

struct ChannelAttentionParams {
  int channels = 0;  // 1..8192

  HENAV_API Status validate() const;
};

class HENAV_API ChannelAttention {
 public:
  // Throws henav::Error(InvalidArgument) naming the bad field or weight size.
  static ChannelAttention create(const ChannelAttentionParams& params, std::vector<float> weight,
                                 std::vector<float> bias);

  const ChannelAttentionParams& params() const noexcept { return params_; }
  // t: Nchw or Nc16hw with `channels` channels. weights: N * C floats, [n][c], written by run.
  // y (optional, may be empty or alias t): same shape and layout as t, gets t * w.
  void prepare(const Context& ctx, const TensorView& t, float* weights, const TensorView& y = {});
  void run() const noexcept;
  const char* variant() const noexcept { return "channel_attention_f32"; }

 private:
  ChannelAttentionParams params_{};
  std::vector<float> weight_, bias_;
  TensorView t_{}, y_{};
  float* w_ = nullptr;
  double* pooled_ = nullptr;  // [n][c], points into pool_
  std::vector<double> pool_;
  int threads_ = 1;
};

}  // namespace henav::ssc
