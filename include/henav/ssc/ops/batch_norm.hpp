#pragma once
// BatchNorm (inference form): y = (x - mean) / sqrt(var + eps) * gamma + beta per channel.
//
// Every BatchNorm that follows a conv is folded into that conv's weights and bias at create
// time (fold_batch_norm). The one that cannot be folded is the BEV U-Net's input BatchNorm2d
// (lbscnet-spec 2.3 "inc"): it acts on the raw input before a zero-padded 3x3 conv, and
// padding contributes 0, not BN(0), so folding would be wrong at the border. BatchNormOp runs
// it as a per-channel affine map.
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/tensor.hpp"

namespace henav::ssc {

struct BatchNormParams {
  std::vector<float> gamma, beta, mean, var;  // [channels] each
  float eps = 1e-5f;

  // All four sizes equal and > 0, var + eps > 0, eps > 0, all finite.
  HENAV_API Status validate() const;
  int channels() const noexcept { return static_cast<int>(gamma.size()); }
};

// Folds bn into a conv: weight is [out][per_out] (per_out = in * taps), bias [out] (resized
// to out and zero-filled if empty). Throws henav::Error(InvalidArgument) on size mismatch.
HENAV_API void fold_batch_norm(const BatchNormParams& bn, int out_channels,
                               std::vector<float>& weight, std::vector<float>& bias);

class HENAV_API BatchNormOp {
 public:
  static BatchNormOp create(const BatchNormParams& params);  // throws Error(InvalidArgument)
  // x, y: same shape and layout, C == channels (y may alias x). Throws on mismatch.
  void prepare(const Context& ctx, const TensorView& x, const TensorView& y);
  void run() const noexcept;  // allocation-free

 private:
  std::vector<float> scale_, shift_;
  TensorView x_{}, y_{};
  int threads_ = 1;
};

}  // namespace henav::ssc
