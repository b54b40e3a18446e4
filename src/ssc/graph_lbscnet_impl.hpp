#pragma once
// Internal: the LBSCNet graph behind henav::ssc::Lbscnet (include/henav/ssc/lbscnet.hpp).
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "henav/ssc/arena.hpp"
#include "henav/ssc/lbscnet.hpp"
#include "henav/ssc/ops/activation.hpp"
#include "henav/ssc/ops/batch_norm.hpp"
#include "henav/ssc/ops/bev_projection.hpp"
#include "henav/ssc/ops/conv2d.hpp"
#include "henav/ssc/ops/conv3d.hpp"
#include "henav/ssc/ops/criss_cross_attention.hpp"
#include "henav/ssc/ops/elementwise.hpp"
#include "henav/ssc/ops/head_argmax.hpp"
#include "henav/ssc/ops/scb_fusion.hpp"
#include "henav/ssc/ops/sgfe.hpp"
#include "henav/ssc/ops/subm_conv3d.hpp"
#include "henav/ssc/ops/vfe.hpp"
#include "henav/ssc/ops/voxelize.hpp"
#include "henav/ssc/rulebook.hpp"

namespace henav::ssc::detail {

// Every tensor the graph binds, with its shape, in the export naming rule.
std::vector<TensorSpec> lbscnet_tensor_specs(const LbscnetConfig& config);

// A producer's output that may have to be copied into a concat buffer: when the channel
// slice is aligned to the 16-channel blocks the producer writes straight into it (zero copy),
// otherwise into `own` and copy() moves it.
struct Placed {
  TensorView write;   // where the producer writes
  TensorView cat;     // the concat buffer
  int c0 = 0;         // first channel of the slice in `cat`
  bool needs_copy = false;
};

class LbscnetGraph {
 public:
  LbscnetGraph(const WeightFile& file, const LbscnetOptions& options);

  void prepare_dense();  // (re)binds every dense op; allocates the arena once
  void run(const float* points, std::size_t n, int stride, const std::uint8_t* occupancy);
  void run_voxels(const std::uint8_t* occupancy);

  LbscnetConfig cfg;
  GridGeometry geo;
  LbscnetOptions opt;
  LbscnetTimings timings;
  std::vector<std::uint8_t> labels, occ_in;
  std::vector<float> occ_prob;
  std::vector<LbscnetStage> stages;
  std::vector<Lbscnet::OpTiming> prof;
  std::size_t kept = 0, active = 0;
  Arena arena;
  std::int64_t macs = 0;

 private:
  void run_sparse(const float* pts4, std::size_t n);
  void run_dense();
  void keep_dense(const char* name, const TensorView& v);
  // Runs f and, with profile_ops, records its wall time under `op`.
  template <class F>
  void timed(const char* op, F&& f);
  void keep_sparse(const char* name, const CoordSet& coords, const float* f, int channels);

  // ---- sparse branch ----
  std::optional<Voxelizer> voxelizer_;
  std::optional<VoxelFeatureEncoder> vfe_;
  std::vector<SubmConv3d> sfe_in_, sfe_a_, sfe_b_;  // per block: 1x1 identity, 3x3 + LReLU, 3x3 + res + LReLU
  std::vector<Sgfe> sgfe_;
  std::vector<BevProjection> bevproj_;               // 0: voxel features, 1..3: SGFE outputs
  RulebookCache rulebooks_;
  std::vector<float> pts_, voxel_cloud_, feat_[4], t1_, t2_, t3_, sgo_;
  std::vector<std::uint8_t> slab_;  // per thread: one y row of the occupancy, [x][z]
  std::vector<std::int32_t> merged_;  // per voxel: the next-scale voxel its row was first merged into
  std::shared_ptr<const CoordSet> coords_[4];        // scales 1, 2, 4, 8
  double vox_ms_ = 0;

  // ---- dense ops ----
  Conv3dBinaryInput in_layer_;
  Conv3d red_[3], lay_[3];
  ActivationOp relu_;
  AddOp add_relu_[3];
  MaxPoolOp pool_;
  CrissCrossAttention cca_[3];
  Conv2d red1a_, red1b_, red2_;
  BatchNormOp inc_bn_;
  Conv2d dc_[9][2];
  ScbFusion fusion_[3];
  UpsampleBilinearOp up_[4];
  HeadArgmax head_;
  Conv2d outc_;  // keep_stages only: the logits
  ActivationOp relu_ops_[3];
  MaxPoolOp pool3_[2], pool2_[4];

  // ---- dense buffers (views into the arena) ----
  TensorView occ3d_, cx_, a_[3], t_[3], o_[3], p3_[2], fold_[3], r1a_, bev1_, bev2_;
  TensorView bevplain_[4], sem_[3];
  TensorView xin_, t0_, x1_, pool2out_[4], td_[4], d_[4], x5_, cat_[4], tu_[4], y_[4], logits_;
  Placed x1p_, xf_[3], upp_[4];
  void* binmask_ = nullptr;
  ArenaPlan plan_;
};

}  // namespace henav::ssc::detail
