#pragma once
// Fused output head + class argmax (lbscnet-spec 2.4, 7 "outc + view + argmax fused per BEV
// cell"): per BEV cell, logits l[k * depth + z] = b + W x (the 1x1 `outc` conv, 128 -> 640 in
// LBSCNet, class-major: channel c -> class c / depth, z = c % depth), then
// label(x, y, z) = argmax_k l[k * depth + z] (ties: the lowest class, like torch.argmax).
// The logit tensor is never stored (160 MiB in LBSCNet); optionally also the occupancy
// probability 1 - softmax_k(l)[0] (class 0 = empty).
//
// Exactness: the logits are accumulated in double in the reference conv's order (bias, then
// input channels 0..C-1; a float x float product is exact in double, so FMA changes nothing)
// and rounded to float, so the labels equal Conv2d(force_reference) + argmax bit for bit.
// Variants: head_argmax_f64_avx512 (AVX-512, 8 doubles per vector, 32 outputs x 6 cells in
// registers) or head_argmax_f64_portable; threads over BEV rows. Labels only (no occupancy):
// head_argmax_f32_avx512_checked computes float logits (bias, then channels in order, one FMA
// each; 16 floats per vector), bounds their error by gamma_C * (max|b| + max||w_o|| * ||x||)
// and takes the float argmax where the best class beats the runner-up by more than twice
// that bound (plus the double -> float rounding room); a cell with any closer z is recomputed
// with the f64 kernel. Labels stay bit-identical to the f64 path.
//
// Output order: [n][x][y][z] (the spec's permute to [B, X, Y, Z], SemanticKITTI label order).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/detail/aligned.hpp"
#include "henav/ssc/tensor.hpp"

namespace henav::ssc {

struct HeadArgmaxParams {
  int in_channels = 128;  // 1..4096
  int classes = 20;       // 2..256 (labels are bytes)
  int depth = 32;         // z slices folded into the channels, 1..1024

  HENAV_API Status validate() const;
};

class HENAV_API HeadArgmax {
 public:
  // weight: PyTorch conv1x1 [classes * depth][in_channels]; bias [classes * depth] (empty = 0).
  // Throws henav::Error(InvalidArgument) naming the bad field or weight size.
  static HeadArgmax create(const HeadArgmaxParams& params, std::vector<float> weight,
                           std::vector<float> bias);

  const HeadArgmaxParams& params() const noexcept { return params_; }
  // x: [N, in_channels, H(y), W(x)], Nchw or Nc16hw. labels: N*W*H*depth bytes; occupancy
  // (optional): as many floats. Both in [n][x][y][z] order. May allocate per-thread tiles.
  void prepare(const Context& ctx, const TensorView& x, std::uint8_t* labels,
               float* occupancy = nullptr);
  void run() const noexcept;
  const char* variant() const noexcept { return variant_; }
  std::int64_t macs(const Shape& input) const noexcept;

  // The oracle for tests: reference Conv2d into a materialised logit tensor, then argmax and
  // softmax in double. Allocates; not for the per-frame path.
  void reference(const TensorView& x, std::uint8_t* labels, float* occupancy) const;

 private:
  HeadArgmaxParams params_{};
  std::vector<float> weight_, bias_;
  std::vector<double, detail::AlignedAllocator<double>> wt_;  // [in][opad], transposed, zero padded
  std::vector<double, detail::AlignedAllocator<double>> bt_;  // [opad]
  std::vector<double, detail::AlignedAllocator<double>> tiles_;
  detail::AlignedFloats wt32_, bt32_;  // float copies of wt_ / bt_ for the checked path
  double err_gamma_ = 0, err_wmax_ = 0, err_bmax_ = 0;  // float-logit error bound (create)
  bool checked_ = false;
  int opad_ = 0;
  TensorView x_{};
  std::uint8_t* labels_ = nullptr;
  float* occ_ = nullptr;
  double* tile_ptr_ = nullptr;
  std::size_t tile_doubles_ = 0;
  int threads_ = 1;
  bool avx512_ = false;
  const char* variant_ = "head_argmax_f64_portable";
};

}  // namespace henav::ssc
