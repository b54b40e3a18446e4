#pragma once
// Conv3d: stride 1, k x k x k with padding and dilation (LBSCNet completion branch: 3x3x3 pad
// 1, and pad 2 dilation 2 in block_3), bias, fused ReLU / LeakyReLU. Same lifecycle and
// variants as Conv2d, on Nc16dhw (optimised) or Ncdhw (reference).
// Weight layout: PyTorch [out][in][k][k][k]; bias [out] (empty means zero).
//
// Conv3dBinaryInput: the completion branch's in_layer, Conv3d(1 -> C, k7, stride 2, pad 3)
// + optional ReLU on a 0/1 occupancy grid. Input values are either 0 or 1 (any non-zero value
// counts as 1 in the fast path), so each output is bias + the sum of the weights of its
// occupied taps: no multiplies, and work proportional to the occupied voxels.
#include <cstdint>
#include <vector>

#include "henav/ssc/ops/conv2d.hpp"

namespace henav::ssc {

struct Conv3dParams {
  int in_channels = 0;
  int out_channels = 0;
  int kernel = 3;    // odd, 1..7
  int padding = 1;   // 0..dilation*(kernel-1)
  int dilation = 1;  // 1..4
  Activation activation{};

  HENAV_API Status validate() const;
};

class HENAV_API Conv3d {
 public:
  static Conv3d create(const Conv3dParams& params, std::vector<float> weight,
                       std::vector<float> bias, const BatchNormParams* bn = nullptr);

  const Conv3dParams& params() const noexcept { return params_; }
  Shape output_shape(const Shape& input) const noexcept;
  // Input and output: both Nc16dhw or both Ncdhw.
  void prepare(const Context& ctx, const TensorView& input, const TensorView& output);
  void run() const noexcept;
  const char* variant() const noexcept;
  std::int64_t macs(const Shape& input) const noexcept;

 private:
  Conv3dParams params_{};
  detail::ConvCore core_{};
};

struct Conv3dBinaryInputParams {
  int out_channels = 16;
  int kernel = 7;   // odd, 1..9
  int stride = 2;   // 1..4
  int padding = 3;  // 0..kernel-1
  Activation activation = Activation::relu();

  HENAV_API Status validate() const;
};

class HENAV_API Conv3dBinaryInput {
 public:
  // weight: [out][1][k][k][k]; bias: [out] or empty.
  static Conv3dBinaryInput create(const Conv3dBinaryInputParams& params,
                                  std::vector<float> weight, std::vector<float> bias);

  Shape output_shape(const Shape& input) const noexcept;
  // Bytes of workspace prepare() needs (occupancy bitmask); plan it in the arena.
  std::size_t workspace_bytes(const Shape& input) const noexcept;
  // input: Ncdhw with C == 1 (0/1 values); output: Nc16dhw (fast path) or Ncdhw (reference).
  // workspace: at least workspace_bytes(input), 64-byte aligned (may be null for the
  // reference path).
  void prepare(const Context& ctx, const TensorView& input, const TensorView& output,
               void* workspace);
  void run() const noexcept;
  const char* variant() const noexcept { return variant_; }
  std::int64_t macs(const Shape& input) const noexcept;

 private:
  Conv3dBinaryInputParams params_{};
  detail::ConvProblem p_{};
  std::vector<float> weight_, bias_;
  detail::AlignedFloats taps_;  // [tap][round_up(out,16)]: the weight vector of each tap
  TensorView in_{}, out_{};
  std::uint64_t* mask_ = nullptr;
  bool fast_ = false;
  const char* variant_ = "conv_f32_ref";
  int threads_ = 1;
};

}  // namespace henav::ssc
