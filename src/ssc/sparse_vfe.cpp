// VFE: see include/henav/ssc/ops/vfe.hpp. The reference runs every stage over all points with
// plain loops. The fast path works on chunks of kChunk points (threads take chunks) so a chunk's
// features and activations stay in L1/L2: per-voxel means once, then per chunk the point
// features and both VFELayerMinus products, a serial voxel max, then per chunk the aggregation
// MLP, and a serial scatter-max. The aggregation's projection of the voxel-max half of f is
// done once per voxel (a scan has tens of points per voxel), not once per point; that changes
// only the float summation order. Linears use the AVX-512 row kernel where the CPU has it, else
// Eigen on the chunk. No allocation per frame once prepare() sized the buffers.
#define EIGEN_DONT_PARALLELIZE  // threads are ours (Context::threads), never Eigen's
#include <Eigen/Core>
#include <algorithm>
#include <limits>
#include <string>
#if defined(HENAV_HAVE_OPENMP)
#include <omp.h>
#endif

#include "henav/core/error.hpp"
#include "henav/ssc/detail/sparse_kernels.hpp"
#include "henav/ssc/ops/vfe.hpp"
#include "thread_id.hpp"

namespace henav::ssc {
namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;


// y[n][out] = x[n][in] (stride ldx) * W^T + b, plain loops (the reference).
void linear(const float* x, std::int64_t n, int ldx, int in, const std::vector<float>& w, const std::vector<float>& b,
            int out, float* y) {
  for (std::int64_t r = 0; r < n; ++r)
    for (int o = 0; o < out; ++o) {
      float acc = 0.0f;
      for (int i = 0; i < in; ++i) acc += x[r * ldx + i] * w[static_cast<std::size_t>(o * in + i)];
      y[r * out + o] = acc + b[static_cast<std::size_t>(o)];
    }
}

// y[r][o] (stride ldy) = act(x[r] . w[o] + b[o]) for `rows` rows (b may be null); act 0 none, 1 ReLU. `wt`
// (w transposed, [in][out]) selects the AVX-512 kernel, null the Eigen product.
void linear_chunk(const float* x, int ldx, int in, const float* w, const float* wt, const float* b, int out, float* y,
                  int ldy, std::int64_t rows, int act) {
  if (rows <= 0) return;
#if defined(HENAV_SSC_X86_KERNELS)
  if (wt) {
    detail::linear_rows_f32_avx512(x, ldx, in, wt, b, out, y, ldy, rows, act);
    return;
  }
#else
  (void)wt;
#endif
  using Stride = Eigen::OuterStride<>;
  const Eigen::Map<const RowMat, 0, Stride> X(x, rows, in, Stride(ldx));
  const Eigen::Map<const RowMat> W(w, out, in);
  Eigen::Map<RowMat, 0, Stride> Y(y, rows, out, Stride(ldy));
  Y.noalias() = X * W.transpose();
  if (b) Y.rowwise() += Eigen::Map<const Eigen::RowVectorXf>(b, out);
  if (act == 1) Y = Y.cwiseMax(0.0f);
}

constexpr std::int64_t kChunk = 128;  // points per chunk
constexpr float kLowest = -std::numeric_limits<float>::infinity();

using detail::thread_id;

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
    wt_[t].resize(w_[t].size());  // [in][out] for the AVX-512 kernel
    for (int o = 0; o < kOut[t]; ++o)
      for (int k = 0; k < kIn[t]; ++k)
        wt_[t][static_cast<std::size_t>(k * kOut[t] + o)] = w_[t][static_cast<std::size_t>(o * kIn[t] + k)];
  }
  // proj's input is [h_0.5, vmax_0.5, h_1, vmax_1]: split its columns into the per-point part
  // (h_0.5, h_1) and the two per-voxel parts, so vmax rows are projected once per voxel.
  const auto uH = static_cast<std::size_t>(H), uS = static_cast<std::size_t>(S);
  const auto cols = [&](std::vector<float>& m, std::vector<float>& mt, std::size_t c0, std::size_t c1) {
    m.clear();
    for (std::size_t o = 0; o < uS; ++o) {
      const float* r = w_[5].data() + o * 4 * uH;
      m.insert(m.end(), r + c0, r + c0 + uH);
      if (c1 != c0) m.insert(m.end(), r + c1, r + c1 + uH);
    }
    const std::size_t in = m.size() / uS;
    mt.resize(m.size());
    for (std::size_t o = 0; o < uS; ++o)
      for (std::size_t k = 0; k < in; ++k) mt[k * uS + o] = m[o * in + k];
  };
  cols(proj_h_, proj_h_t_, 0, 2 * uH);
  cols(proj_v_[0], proj_v_t_[0], uH, uH);
  cols(proj_v_[1], proj_v_t_[1], 3 * uH, 3 * uH);
}

void VoxelFeatureEncoder::prepare(const Context& ctx, std::size_t max_points) {
  reference_ = ctx.force_reference;
  threads_ = std::max(1, ctx.threads);
  avx512_ = ctx.isa() == Isa::Avx512;
  if (reference_) {
    for (auto& f : feat_) f.resize(max_points * kPointFeatures);
    vfe_.resize(max_points * static_cast<std::size_t>(in_[5]));
    tmp_a_.resize(max_points * static_cast<std::size_t>(std::max(out_[4], out_[0])));
    tmp_b_.resize(max_points * static_cast<std::size_t>(std::max(out_[4], out_[0])));
  } else {
    // voxels never outnumber points: per-voxel buffers are sized by max_points too
    h_.resize(max_points * 2 * static_cast<std::size_t>(out_[0]));
    g_.resize(max_points * static_cast<std::size_t>(out_[4]));
    for (int s = 0; s < 2; ++s) {
      mean_[s].resize(max_points * 6);
      cnt_[s].resize(max_points);
      vmax_s_[s].resize(max_points * static_cast<std::size_t>(out_[0]));
      vproj_[s].resize(max_points * static_cast<std::size_t>(out_[4]));
    }
    scratch_.resize(static_cast<std::size_t>(threads_) * scratch_per_thread());
  }
}

std::size_t VoxelFeatureEncoder::scratch_per_thread() const noexcept {
  const std::size_t w = static_cast<std::size_t>(std::max(out_[0], out_[4]));
  return static_cast<std::size_t>(kChunk) * (kPointFeatures + 2 * w);
}

void VoxelFeatureEncoder::run(const float* points, const Voxelization& vox, const VoxelizeParams& params, float* out) {
  int si[2] = {-1, -1};
  for (std::size_t s = 0; s < vox.scales.size(); ++s) {
    if (vox.scales[s].scale == 0.5f) si[0] = static_cast<int>(s);
    if (vox.scales[s].scale == 1.0f) si[1] = static_cast<int>(s);
  }
  if (si[0] < 0 || si[1] < 0)
    throw Error(ErrorCode::InvalidArgument, "the voxelization needs scales 0.5 and 1", "VoxelFeatureEncoder::run");
  if (reference_)
    run_reference(points, vox, params, si, out);
  else
    run_fast(points, vox, params, si, out);
}

void VoxelFeatureEncoder::run_fast(const float* points, const Voxelization& vox, const VoxelizeParams& params,
                                   const int si[2], float* out) {
  const std::size_t n = vox.kept.size();
  const int H = out_[0], S = out_[4];
  const auto uH = static_cast<std::size_t>(H), uS = static_cast<std::size_t>(S);
  const VoxelScale* vs[2] = {&vox.scales[static_cast<std::size_t>(si[0])], &vox.scales[static_cast<std::size_t>(si[1])]};
  if (h_.size() < n * 2 * uH) h_.resize(n * 2 * uH);
  if (g_.size() < n * uS) g_.resize(n * uS);
  if (scratch_.size() < static_cast<std::size_t>(threads_) * scratch_per_thread())
    scratch_.resize(static_cast<std::size_t>(threads_) * scratch_per_thread());
  // Per voxel: mean xyz (summed in point order, as compute_point_features does, so the same
  // floats) and the "grid centre" xyz, side by side in mean_[s] [M][6]. Buffers were sized
  // above or by prepare(), so the parallel scales do not allocate.
  for (int s = 0; s < 2; ++s) {
    const std::size_t m = vs[s]->voxels.size();
    if (mean_[s].size() < m * 6) mean_[s].resize(m * 6);
    if (cnt_[s].size() < m) cnt_[s].resize(m);
    if (vmax_s_[s].size() < m * uH) vmax_s_[s].resize(m * uH);
    if (vproj_[s].size() < m * uS) vproj_[s].resize(m * uS);
  }
#pragma omp parallel for schedule(static) num_threads(threads_) if (threads_ > 1)
  for (int s = 0; s < 2; ++s) {
    const std::size_t m = vs[s]->voxels.size();
    float* mc = mean_[s].data();
    float* cnt = cnt_[s].data();
    std::fill(mc, mc + m * 6, 0.0f);
    std::fill(cnt, cnt + m, 0.0f);
    const std::int32_t* pv = vs[s]->point_voxel.data();
    for (std::size_t i = 0; i < n; ++i) {
      const float* p = points + 4 * static_cast<std::size_t>(vox.kept[i]);
      const std::size_t v = static_cast<std::size_t>(pv[i]);
      for (std::size_t a = 0; a < 3; ++a) mc[v * 6 + a] += p[a];
      cnt[v] += 1.0f;
    }
    const Coord* vc = vs[s]->voxels.data();
    for (std::size_t v = 0; v < m; ++v) {
      const float idx[3] = {static_cast<float>(vc[v].x), static_cast<float>(vc[v].y), static_cast<float>(vc[v].z)};
      for (std::size_t a = 0; a < 3; ++a) {
        mc[v * 6 + a] /= cnt[v];
        mc[v * 6 + 3 + a] = (idx[a] + 0.5f) * centre_ + params.lim_min[a];
      }
    }
  }
  // The 10 point features of rows [a, b) at scale s (as compute_point_features).
  const auto features = [&](int s, std::int64_t a, std::int64_t b, float* f) {
    const float* mc = mean_[s].data();
    const std::int32_t* pv = vs[s]->point_voxel.data();
    const std::int32_t* kept = vox.kept.data();
    for (std::int64_t i = a; i < b; ++i, f += kPointFeatures) {
      const float* p = points + 4 * static_cast<std::size_t>(kept[i]);
      const float* m = mc + 6 * static_cast<std::size_t>(pv[i]);
      for (int k = 0; k < 4; ++k) f[k] = p[k];
      for (int k = 0; k < 3; ++k) {
        f[4 + k] = p[k] - m[k];
        f[7 + k] = p[k] - m[3 + k];
      }
    }
  };
  const auto W = [&](int t) { return avx512_ ? wt_[t].data() : nullptr; };
  const std::int64_t chunks = (static_cast<std::int64_t>(n) + kChunk - 1) / kChunk;
  const std::size_t tw = std::max(uH, uS);
  // Chunk ch: points [a, b), and this thread's scratch: features f, then two activations ta, tb.
  struct Chunk {
    std::int64_t a, b, rows;
    float *f, *ta, *tb;
  };
  const auto chunk_at = [&](std::int64_t ch) {
    Chunk c;
    c.a = ch * kChunk;
    c.b = std::min(static_cast<std::int64_t>(n), c.a + kChunk);
    c.rows = c.b - c.a;
    c.f = scratch_.data() + static_cast<std::size_t>(thread_id()) * scratch_per_thread();
    c.ta = c.f + kChunk * kPointFeatures;
    c.tb = c.ta + static_cast<std::size_t>(kChunk) * tw;
    return c;
  };
  // 1) h = Linear(10->H)(feat) * Linear(6->H)(mean) per scale -> h_ [n][2H] (scale 0.5, then 1)
#pragma omp parallel for schedule(static) num_threads(threads_) if (threads_ > 1 && chunks > 1)
  for (std::int64_t ch = 0; ch < chunks; ++ch) {
    const auto [a, b, rows, f, ta, tb] = chunk_at(ch);
    for (int s = 0; s < 2; ++s) {
      features(s, a, b, f);
      linear_chunk(f, kPointFeatures, 10, w_[2 * s].data(), W(2 * s), b_[2 * s].data(), H, ta, H, rows, 0);
      linear_chunk(f + 4, kPointFeatures, 6, w_[2 * s + 1].data(), W(2 * s + 1), b_[2 * s + 1].data(), H, tb, H, rows, 0);
      for (std::int64_t r = 0; r < rows; ++r) {
        float* h = h_.data() + static_cast<std::size_t>(a + r) * 2 * uH + static_cast<std::size_t>(s) * uH;
        for (std::size_t c = 0; c < uH; ++c) h[c] = ta[static_cast<std::size_t>(r) * uH + c] * tb[static_cast<std::size_t>(r) * uH + c];
      }
    }
    // ReLU(Lin(6->S)(mean_1)) while scale 1's features are at hand; g_ holds it until step 4
    linear_chunk(f + 4, kPointFeatures, 6, w_[4].data(), W(4), b_[4].data(), S, g_.data() + static_cast<std::size_t>(a) * uS,
                 S, rows, 1);
  }
  // 2) voxel max of h per scale (serial per scale, the two scales in parallel)
#pragma omp parallel for schedule(static) num_threads(threads_) if (threads_ > 1)
  for (int s = 0; s < 2; ++s) {
    float* vmax = vmax_s_[s].data();
    const std::int32_t* pv = vs[s]->point_voxel.data();
    std::fill(vmax, vmax + vs[s]->voxels.size() * uH, kLowest);
    for (std::size_t i = 0; i < n; ++i) {
      const float* h = h_.data() + i * 2 * uH + static_cast<std::size_t>(s) * uH;
      float* vm = vmax + static_cast<std::size_t>(pv[i]) * uH;
      for (std::size_t c = 0; c < uH; ++c) vm[c] = std::max(vm[c], h[c]);
    }
  }
  // 3) the voxel half of proj, once per voxel: P_s = W_vmax_s . vmax_s (no bias)
  for (int s = 0; s < 2; ++s)
    linear_chunk(vmax_s_[s].data(), H, H, proj_v_[s].data(), avx512_ ? proj_v_t_[s].data() : nullptr, nullptr, S,
                 vproj_[s].data(), S, static_cast<std::int64_t>(vs[s]->voxels.size()), 0);
  // 4) proj(f) = W_h . [h_0.5, h_1] + b + P_0.5[voxel] + P_1[voxel];
  //    g = Lin(S->S)(ReLU(Lin(6->S)(mean_1)) * ReLU(proj(f)))
#pragma omp parallel for schedule(static) num_threads(threads_) if (threads_ > 1 && chunks > 1)
  for (std::int64_t ch = 0; ch < chunks; ++ch) {
    const auto [a, b, rows, f, ta, tb] = chunk_at(ch);
    linear_chunk(h_.data() + static_cast<std::size_t>(a) * 2 * uH, 2 * H, 2 * H, proj_h_.data(),
                 avx512_ ? proj_h_t_.data() : nullptr, b_[5].data(), S, tb, S, rows, 0);
    for (std::int64_t r = 0; r < rows; ++r) {
      const std::size_t i = static_cast<std::size_t>(a + r);
      const float* p0 = vproj_[0].data() + static_cast<std::size_t>(vs[0]->point_voxel[i]) * uS;
      const float* p1 = vproj_[1].data() + static_cast<std::size_t>(vs[1]->point_voxel[i]) * uS;
      const float* m = g_.data() + i * uS;  // ReLU(mean_proj), from step 1
      float* x = ta + static_cast<std::size_t>(r) * uS;
      const float* y = tb + static_cast<std::size_t>(r) * uS;
      for (std::size_t c = 0; c < uS; ++c) x[c] = m[c] * std::max(y[c] + p0[c] + p1[c], 0.0f);
    }
    linear_chunk(ta, S, S, w_[6].data(), W(6), b_[6].data(), S, g_.data() + static_cast<std::size_t>(a) * uS, S, rows, 0);
  }
  // 5) scatter-max of g over the scale-1 voxels
  std::fill(out, out + vs[1]->voxels.size() * uS, kLowest);
  for (std::size_t i = 0; i < n; ++i) {
    float* o = out + static_cast<std::size_t>(vs[1]->point_voxel[i]) * uS;
    const float* g = g_.data() + i * uS;
    for (std::size_t c = 0; c < uS; ++c) o[c] = std::max(o[c], g[c]);
  }
}

// Every stage over all points, plain loops (the oracle).
void VoxelFeatureEncoder::run_reference(const float* points, const Voxelization& vox, const VoxelizeParams& params,
                                        const int si[2], float* out) {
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
  for (int s = 0; s < 2; ++s) {
    const VoxelScale& vs = vox.scales[static_cast<std::size_t>(si[s])];
    compute_point_features(points, vox, si[s], params, centre_, feat_[s].data());
    // h = Linear(10->H)(feat) * Linear(6->H)(mean)
    linear(feat_[s].data(), ni, kPointFeatures, 10, w_[2 * s], b_[2 * s], H, tmp_a_.data());
    linear(feat_[s].data() + 4, ni, kPointFeatures, 6, w_[2 * s + 1], b_[2 * s + 1], H, tmp_b_.data());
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
  linear(feat_[1].data() + 4, ni, kPointFeatures, 6, w_[4], b_[4], S, tmp_a_.data());
  linear(vfe_.data(), ni, F, F, w_[5], b_[5], S, tmp_b_.data());
  for (std::size_t i = 0; i < n * uS; ++i)
    tmp_a_[i] = std::max(tmp_a_[i], 0.0f) * std::max(tmp_b_[i], 0.0f);
  linear(tmp_a_.data(), ni, S, S, w_[6], b_[6], S, tmp_b_.data());
  const VoxelScale& v1 = vox.scales[static_cast<std::size_t>(si[1])];
  std::fill(out, out + v1.voxels.size() * uS, kLowest);
  for (std::size_t i = 0; i < n; ++i) {
    float* o = out + static_cast<std::size_t>(v1.point_voxel[i]) * uS;
    const float* g = tmp_b_.data() + i * uS;
    for (std::size_t c = 0; c < uS; ++c) o[c] = std::max(o[c], g[c]);
  }
}

}  // namespace henav::ssc
