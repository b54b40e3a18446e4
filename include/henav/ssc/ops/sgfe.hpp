#pragma once
// SGFE (the paper's CSGA, lbscnet-spec.md §2.1), per active voxel of one scale, C_r = reduce:
//   r   = ReLU(Linear(C_in -> C_r)(x))
//   c_ps = ReLU(Linear_ps(C_r -> C_r/2)(scatter-mean of r over the voxels of its
//          (b, x/ps, y/ps, z/ps) group)), gathered back, for ps in pool_scales (2, 4, 6, 8)
//   Z   = ReLU(Linear_nobias(C_r/2 -> C_r/2)(sum_ps c_ps))
//   a_ps = sigmoid(Linear_ps(C_r/2 -> C_r/2)(Z))        (independent sigmoids, no softmax)
//   u   = Linear_nobias(C_r/2 -> C_r)(sum_ps a_ps * c_ps)
//   o   = Linear(C_r -> C_out)(ReLU(Linear_nobias(2 C_r -> C_r)([r, u])))
// The downsampling that follows SGFE in LBSCNet (scatter-max through the points) is not part
// of this op. Weights are PyTorch Linear [out][in] row-major, biases [out].
//
// Lifecycle: create (validate, copy weights) -> prepare (groups of the coordinate set, buffers:
// allocates only when the set is larger than any before) -> run (noexcept, no allocation).
// Variants: sgfe_f32_avx512 (AVX-512 CPUs: register-tiled row kernels, 4 rows x 64 outputs),
// sgfe_f32_gemm (Eigen GEMMs over row chunks) - both thread over row chunks - and sgfe_f64_ref
// (ctx.force_reference: plain loops in double, the oracle).
#include <cstdint>
#include <memory>
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/sparse_tensor.hpp"

namespace henav::ssc {

struct HENAV_API SgfeParams {
  int in_channels = 32;
  int reduce_channels = 32;  // even
  int out_channels = 64;
  std::vector<int> pool_scales{2, 4, 6, 8};  // 1..8 entries, each >= 1
  Status validate() const;
};

struct SgfeWeights {
  std::vector<float> reduce_w, reduce_b;                 // feature_reduce [Cr][Cin], [Cr]
  std::vector<std::vector<float>> ctx_w, ctx_b;          // fc_list.i.0 [h][Cr], [h] per scale
  std::vector<std::vector<float>> gate_w, gate_b;        // fcs.i.0 [h][h], [h] per scale
  std::vector<float> fc_w;                               // fc.0 [h][h], no bias
  std::vector<float> out_fc_w;                           // out_fc [Cr][h], no bias
  std::vector<float> lin0_w;                             // linear_output.0 [Cr][2 Cr], no bias
  std::vector<float> lin2_w, lin2_b;                     // linear_output.2 [Cout][Cr], [Cout]
};

class HENAV_API Sgfe {
 public:
  // Throws henav::Error(InvalidArgument) naming the bad field or weight size.
  static Sgfe create(const SgfeParams& params, SgfeWeights weights);

  const SgfeParams& params() const noexcept { return params_; }
  // Groups the voxels of `coords` for every pool scale and sizes the buffers.
  void prepare(const Context& ctx, const std::shared_ptr<const CoordSet>& coords);
  // input [N, C_in] -> output [N, C_out], N = coords->size(); must not alias.
  void bind(const float* input, float* output) noexcept;
  void run() noexcept;
  const char* variant() const noexcept {
    return reference_ ? "sgfe_f64_ref" : avx512_ ? "sgfe_f32_avx512" : "sgfe_f32_gemm";
  }
  std::int64_t macs() const noexcept;

 private:
  void run_reference() noexcept;
  void run_fast() noexcept;

  SgfeParams params_{};
  SgfeWeights w_{};
  SgfeWeights t_{};  // the same matrices transposed to [in][out] (AVX-512 kernel)
  bool avx512_ = false;
  std::int64_t rows_ = 0;
  int threads_ = 1;
  bool reference_ = false;
  std::vector<std::vector<std::int32_t>> group_;  // per scale: row -> group
  std::vector<std::int32_t> groups_;              // per scale: group count
  std::vector<std::int32_t> slot_;                // scratch: dense cell -> group
  std::vector<float> r_, s_, z_, u_, cat_, mean_, cnt_;
  std::vector<float> gctx_;  // per pool scale: [groups][Cr/2] context of each group
  const float* in_ = nullptr;
  float* out_ = nullptr;
};

}  // namespace henav::ssc
