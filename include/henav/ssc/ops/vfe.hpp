#pragma once
// Point features and voxel feature encoding of LBSCNet's preprocess (lbscnet-spec.md §1.2):
//  per scale s in {0.5, 1}: 10 features per kept point = (x, y, z, r, xyz - voxel mean xyz,
//    xyz - "grid centre"), centre = (index + 0.5) * 0.2 + lim_min with 0.2 m at EVERY scale (the
//    inherited bug at 0.5, replicated); the last 6 values are the "mean" vector.
//  VFELayerMinus per scale: h = Linear(10->16)(feat) * Linear(6->16)(mean); out = [h, voxelmax(h)].
//  f = [VFE_0.5, VFE_1] (64); g = ReLU(Lin(6->32)(mean_1)) * ReLU(Lin(64->32)(f)); g = Lin(32->32)(g);
//  voxel features = scatter-max of g over the scale-1 voxels -> [M1, 32], rows in the sorted
//  scale-1 voxel order of the Voxelization.
// Linear weights are PyTorch's [out][in] row-major plus bias [out]; all float32, sums in float.
#include <cstdint>
#include <vector>

#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/ops/voxelize.hpp"

namespace henav::ssc {

struct LinearView {
  const float* weight = nullptr;  // [out][in]
  const float* bias = nullptr;    // [out]
};

struct VfeWeights {
  LinearView linear[2];         // multi_scale_top_layers.{5,1}.linear        [H, 10]
  LinearView weight_linear[2];  // multi_scale_top_layers.{5,1}.weight_linear [H, 6]
  LinearView mean_proj;         // aggtopmeanproj [S, 6]
  LinearView proj;              // aggtopproj     [S, 4H]
  LinearView fusion;            // aggfusion      [S, S]
  int hidden = 16;              // H (VFELayerMinus width; its output is 2H)
  int out_channels = 32;        // S (SemanticKITTI: 32; robot-local: 16)
};

inline constexpr int kPointFeatures = 10;
inline constexpr int kVfeOutChannels = 32;

// Per-point 10-D features of one scale (x, y, z, r, xyz - mean, xyz - centre) for the kept points
// of `vox`, written to out [kept][10]. `centre_voxel_size` is 0.2 for parity (see above).
HENAV_API void compute_point_features(const float* points, const Voxelization& vox, int scale_index,
                                      const VoxelizeParams& params, float centre_voxel_size, float* out);

// Hot class: run() allocates nothing once prepare() sized its buffers for the cloud (it grows
// them otherwise). The default path runs on chunks of points, with ctx.threads threads and the
// AVX-512 linear kernel where the CPU has it; ctx.force_reference selects plain loops.
class HENAV_API VoxelFeatureEncoder {
 public:
  // Copies the weights; throws henav::Error(InvalidArgument) naming a null tensor.
  explicit VoxelFeatureEncoder(const VfeWeights& weights, float centre_voxel_size = 0.2f);

  // Sizes point buffers for up to max_points kept points (run() grows them otherwise) and takes
  // the thread count, ISA and reference choice from ctx (the defaults without it: 1 thread, fast).
  void prepare(const Context& ctx, std::size_t max_points);

  // Needs scales 0.5 and 1 in `vox` (throws henav::Error(InvalidArgument) otherwise). Writes
  // [M1, out_channels] into `out` (M1 = vox.scales[scale 1].voxels.size()).
  void run(const float* points, const Voxelization& vox, const VoxelizeParams& params, float* out);

 private:
  void run_reference(const float* points, const Voxelization& vox, const VoxelizeParams& params, const int si[2],
                     float* out);
  void run_fast(const float* points, const Voxelization& vox, const VoxelizeParams& params, const int si[2],
                float* out);
  std::size_t scratch_per_thread() const noexcept;

  std::vector<float> w_[7];  // lin0.5, wlin0.5, lin1, wlin1, mean_proj, proj, fusion (weights)
  std::vector<float> b_[7];
  std::vector<float> wt_[7];  // the same transposed, [in][out]
  int in_[7] = {}, out_[7] = {};
  float centre_ = 0.2f;
  bool reference_ = false, avx512_ = false;
  int threads_ = 1;
  std::vector<float> feat_[2], vfe_, tmp_a_, tmp_b_, vmax_;  // reference
  std::vector<float> proj_h_, proj_h_t_, proj_v_[2], proj_v_t_[2];  // proj split: [h_0.5, h_1] | vmax_0.5 | vmax_1
  std::vector<float> h_, g_, mean_[2], cnt_[2], vmax_s_[2], vproj_[2], scratch_;  // fast path
};

}  // namespace henav::ssc
