#pragma once
// Internal: the stride-1 convolution problem shared by Conv2d and Conv3d, and the kernel
// variants the dispatcher chooses from. No stability promise.
#include <cstdint>

#include "henav/ssc/ops/activation.hpp"
#include "henav/ssc/tensor.hpp"

namespace henav::ssc::detail {

struct ConvProblem {
  int cin = 0, cout = 0;
  int kd = 1, kh = 1, kw = 1;  // kernel extent per axis (2-D convs: kd = 1)
  int pd = 0, ph = 0, pw = 0;  // zero padding
  int dd = 1, dh = 1, dw = 1;  // dilation
  int sd = 1, sh = 1, sw = 1;  // stride (the direct kernels need 1; the reference takes any)
  Activation act{};
  const float* weight = nullptr;  // PyTorch order [cout][cin][kd][kh][kw]
  const float* bias = nullptr;    // [cout]
  // Blocked packing for the direct kernels: [cout/16][cin/16][kd][kh][kw][16 ci][16 co],
  // zero in padded channels; bias padded to round_up(cout, 16).
  const float* packed = nullptr;
  const float* packed_bias = nullptr;
  // Winograd F(m x m, 3x3), m = 2 or 4 (2-D 3x3, stride 1, dilation 1 only): U = G g G^T
  // packed as [(m+2)^2][cout/16][cin/16][16 ci][16 co], a zero bias of round_up(cout, 16),
  // tiles per work item and the per-thread workspace (conv_winograd_impl.hpp), set by ConvCore.
  const float* winograd = nullptr;
  const float* winograd_zero_bias = nullptr;
  float* workspace = nullptr;
  int winograd_tiles = 0;
  // Work items per tile run that split the output channels between them (1: none). Used when
  // U is larger than all of an image's transformed tiles: each item then streams only its
  // share of U instead of all of it (each item repeats the run's input transform).
  int winograd_osplit = 1;

  int taps() const noexcept { return kd * kh * kw; }
  Shape output_shape(const Shape& in) const noexcept {
    return Shape{in.n, cout, (in.d + 2 * pd - dd * (kd - 1) - 1) / sd + 1,
                 (in.h + 2 * ph - dh * (kh - 1) - 1) / sh + 1,
                 (in.w + 2 * pw - dw * (kw - 1) - 1) / sw + 1};
  }
};

using ConvKernel = void (*)(const ConvProblem&, const TensorView& in, const TensorView& out,
                            int threads) noexcept;

// Reference: plain loops over any layout, single-threaded (threads ignored).
void conv_f32_ref(const ConvProblem& p, const TensorView& in, const TensorView& out,
                  int threads) noexcept;
// Direct convolutions on Nc16hw / Nc16dhw (register-blocked, OpenMP over output rows).
void conv_f32_avx512_direct(const ConvProblem& p, const TensorView& in, const TensorView& out,
                            int threads) noexcept;
void conv_f32_avx2_direct(const ConvProblem& p, const TensorView& in, const TensorView& out,
                          int threads) noexcept;
// Winograd F(2x2, 3x3) / F(4x4, 3x3) on Nc16hw (need p.winograd and p.workspace).
void conv2d_f32_avx512_winograd2x2(const ConvProblem& p, const TensorView& in, const TensorView& out,
                                   int threads) noexcept;
void conv2d_f32_avx2_winograd2x2(const ConvProblem& p, const TensorView& in, const TensorView& out,
                                 int threads) noexcept;
void conv2d_f32_avx512_winograd4x4(const ConvProblem& p, const TensorView& in, const TensorView& out,
                                   int threads) noexcept;
void conv2d_f32_avx2_winograd4x4(const ConvProblem& p, const TensorView& in, const TensorView& out,
                                 int threads) noexcept;

}  // namespace henav::ssc::detail
