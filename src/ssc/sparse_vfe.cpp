#define EIGEN_DONT_PARALLELIZE
#include <Eigen/Core>
#include <algorithm>
#include <limits>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/vfe.hpp"

namespace henav::ssc {
namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;


// y[n][out] = x[n][in] (stride ldx) * W^T + b. Reference: plain loops; default: Eigen GEMM.
void linear(const float* x, std::int64_t n, int ldx, int in, const std::vector<float>& w, const std::vector<float>& b,
            int out, float* y, bool reference) {
  if (reference) {
    for (std::int64_t r = 0; r < n; ++r)
      for (int o = 0; o < out; ++o) {
        float acc = 0.0f;
        for (int i = 0; i < in; ++i) acc += x[r * ldx + i] * w[static_cast<std::size_t>(o * in + i)];
        y[r * out + o] = acc + b[static_cast<std::size_t>(o)];
      }
    return;
  }
  using Stride = Eigen::OuterStride<>;
  const Eigen::Map<const RowMat, 0, Stride> X(x, n, in, Stride(ldx));
  const Eigen::Map<const RowMat> W(w.data(), out, in);
  Eigen::Map<RowMat> Y(y, n, out);
  Y.noalias() = X * W.transpose();
  Y.rowwise() += Eigen::Map<const Eigen::RowVectorXf>(b.data(), out);
}

}  // namespace

void compute_point_features(const float* points, const Voxelization& vox, int scale_index, const VoxelizeParams& params,
                            float centre_voxel_size, float* out) {
  if (scale_index < 0 || scale_index >= static_cast<int>(vox.scales.size()))
    throw Error(ErrorCode::InvalidArgument, "scale index out of range", "compute_point_features");
  const VoxelScale& vs = vox.scales[static_cast<std::size_t>(scale_index)];
  const std::size_t m = vs.voxels.size(), n = vox.kept.size();
  std::vector<float> sum(m * 3, 0.0f);
  std::vector<float> cnt(m, 0.0f);
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = points + 4 * static_cast<std::size_t>(vox.kept[i]);
    const std::size_t v = static_cast<std::size_t>(vs.point_voxel[i]);
    for (int a = 0; a < 3; ++a) sum[v * 3 + static_cast<std::size_t>(a)] += p[a];
    cnt[v] += 1.0f;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = points + 4 * static_cast<std::size_t>(vox.kept[i]);
    const std::size_t v = static_cast<std::size_t>(vs.point_voxel[i]);
    const Coord& c = vs.voxels[v];
    const float idx[3] = {static_cast<float>(c.x), static_cast<float>(c.y), static_cast<float>(c.z)};
    float* f = out + i * kPointFeatures;
    for (int a = 0; a < 4; ++a) f[a] = p[a];
    for (int a = 0; a < 3; ++a) {
      f[4 + a] = p[a] - sum[v * 3 + static_cast<std::size_t>(a)] / cnt[v];
      f[7 + a] = p[a] - ((idx[a] + 0.5f) * centre_voxel_size + params.lim_min[static_cast<std::size_t>(a)]);
    }
  }
}

VoxelFeatureEncoder::VoxelFeatureEncoder(const VfeWeights& w, float centre_voxel_size) : centre_(centre_voxel_size) {
  if (w.hidden < 1 || w.hidden > 1024 || w.out_channels < 1 || w.out_channels > 4096)
    throw Error(ErrorCode::InvalidArgument, "VfeWeights.hidden must be in [1, 1024] and out_channels in [1, 4096]",
                "VoxelFeatureEncoder");
  const int H = w.hidden, S = w.out_channels;
  const int kIn[7] = {10, 6, 10, 6, 6, 4 * H, S};
  const int kOut[7] = {H, H, H, H, S, S, S};
  std::copy(kIn, kIn + 7, in_);
  std::copy(kOut, kOut + 7, out_);
  const LinearView views[7] = {w.linear[0], w.weight_linear[0], w.linear[1], w.weight_linear[1], w.mean_proj, w.proj, w.fusion};
  static const char* const kNames[7] = {"linear[0]", "weight_linear[0]", "linear[1]", "weight_linear[1]",
                                        "mean_proj", "proj", "fusion"};
  for (int t = 0; t < 7; ++t) {
    if (!views[t].weight || !views[t].bias)
      throw Error(ErrorCode::InvalidArgument, std::string("VfeWeights.") + kNames[t] + " has a null weight or bias",
                  "VoxelFeatureEncoder");
    w_[t].assign(views[t].weight, views[t].weight + kIn[t] * kOut[t]);
    b_[t].assign(views[t].bias, views[t].bias + kOut[t]);
  }
}

void VoxelFeatureEncoder::prepare(const Context& ctx, std::size_t max_points) {
  reference_ = ctx.force_reference;
  for (auto& f : feat_) f.resize(max_points * kPointFeatures);
  vfe_.resize(max_points * static_cast<std::size_t>(in_[5]));
  tmp_a_.resize(max_points * static_cast<std::size_t>(std::max(out_[4], out_[0])));
  tmp_b_.resize(max_points * static_cast<std::size_t>(std::max(out_[4], out_[0])));
}

void VoxelFeatureEncoder::run(const float* points, const Voxelization& vox, const VoxelizeParams& params, float* out) {
  int si[2] = {-1, -1};
  for (std::size_t s = 0; s < vox.scales.size(); ++s) {
    if (vox.scales[s].scale == 0.5f) si[0] = static_cast<int>(s);
    if (vox.scales[s].scale == 1.0f) si[1] = static_cast<int>(s);
  }
  if (si[0] < 0 || si[1] < 0)
    throw Error(ErrorCode::InvalidArgument, "the voxelization needs scales 0.5 and 1", "VoxelFeatureEncoder::run");
  const std::size_t n = vox.kept.size();
  const auto ni = static_cast<std::int64_t>(n);
  const int H = out_[0], F = in_[5], S = out_[4];
  const auto uH = static_cast<std::size_t>(H), uF = static_cast<std::size_t>(F), uS = static_cast<std::size_t>(S);
  const std::size_t tw = std::max(uS, uH);
  for (auto& f : feat_)
    if (f.size() < n * kPointFeatures) f.resize(n * kPointFeatures);
  if (vfe_.size() < n * uF) vfe_.resize(n * uF);
  if (tmp_a_.size() < n * tw) tmp_a_.resize(n * tw);
  if (tmp_b_.size() < n * tw) tmp_b_.resize(n * tw);
  constexpr float kLowest = -std::numeric_limits<float>::infinity();

  for (int s = 0; s < 2; ++s) {
    const VoxelScale& vs = vox.scales[static_cast<std::size_t>(si[s])];
    compute_point_features(points, vox, si[s], params, centre_, feat_[s].data());
    // h = Linear(10->H)(feat) * Linear(6->H)(mean)
    linear(feat_[s].data(), ni, kPointFeatures, 10, w_[2 * s], b_[2 * s], H, tmp_a_.data(), reference_);
    linear(feat_[s].data() + 4, ni, kPointFeatures, 6, w_[2 * s + 1], b_[2 * s + 1], H, tmp_b_.data(), reference_);
    vmax_.assign(vs.voxels.size() * uH, kLowest);
    for (std::size_t i = 0; i < n; ++i) {
      float* h = vfe_.data() + i * uF + static_cast<std::size_t>(s) * 2 * uH;
      float* vm = vmax_.data() + static_cast<std::size_t>(vs.point_voxel[i]) * uH;
      for (std::size_t c = 0; c < uH; ++c) {
        h[c] = tmp_a_[i * uH + c] * tmp_b_[i * uH + c];
        vm[c] = std::max(vm[c], h[c]);
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      float* h = vfe_.data() + i * uF + static_cast<std::size_t>(s) * 2 * uH;
      const float* vm = vmax_.data() + static_cast<std::size_t>(vs.point_voxel[i]) * uH;
      std::copy(vm, vm + uH, h + uH);
    }
  }
  // g = ReLU(Lin(6->S)(mean_1)) * ReLU(Lin(4H->S)(f)); g = Lin(S->S)(g)
  linear(feat_[1].data() + 4, ni, kPointFeatures, 6, w_[4], b_[4], S, tmp_a_.data(), reference_);
  linear(vfe_.data(), ni, F, F, w_[5], b_[5], S, tmp_b_.data(), reference_);
  for (std::size_t i = 0; i < n * uS; ++i)
    tmp_a_[i] = std::max(tmp_a_[i], 0.0f) * std::max(tmp_b_[i], 0.0f);
  linear(tmp_a_.data(), ni, S, S, w_[6], b_[6], S, tmp_b_.data(), reference_);
  const VoxelScale& v1 = vox.scales[static_cast<std::size_t>(si[1])];
  std::fill(out, out + v1.voxels.size() * uS, kLowest);
  for (std::size_t i = 0; i < n; ++i) {
    float* o = out + static_cast<std::size_t>(v1.point_voxel[i]) * uS;
    const float* g = tmp_b_.data() + i * uS;
    for (std::size_t c = 0; c < uS; ++c) o[c] = std::max(o[c], g[c]);
  }
}

}  // namespace henav::ssc
