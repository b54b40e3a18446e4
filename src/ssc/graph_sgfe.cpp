// SGFE (CSGA): see include/henav/ssc/ops/sgfe.hpp. The fast variant runs every linear as an
// Eigen GEMM over chunks of rows (threads take chunks); the reference is plain double loops.
#define EIGEN_DONT_PARALLELIZE  // threads are ours (Context::threads), never Eigen's
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/detail/sparse_kernels.hpp"
#include "henav/ssc/ops/sgfe.hpp"

namespace henav::ssc {
namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Stride = Eigen::OuterStride<>;

[[noreturn]] void bad(const std::string& msg) { throw Error(ErrorCode::InvalidArgument, "Sgfe: " + msg, "Sgfe"); }

void need(const std::vector<float>& v, std::size_t n, const std::string& name) {
  if (v.size() != n)
    bad(name + " has " + std::to_string(v.size()) + " values, expected " + std::to_string(n));
}

enum class Act { None, Relu, Sigmoid };

float sigmoid(float v) { return 1.0f / (1.0f + std::exp(-v)); }

// y[r][o] (stride ldy) = act(x[r][:] (stride ldx) . w[o][:] + b[o]) for rows [r0, r1).
// `wt` (w transposed, [in][out]) selects the AVX-512 kernel.
void linear(const float* x, int ldx, int in, const float* w, const float* b, int out, float* y, int ldy,
            std::int64_t r0, std::int64_t r1, Act act, const float* wt = nullptr) {
  const std::int64_t n = r1 - r0;
  if (n <= 0) return;
#if defined(HENAV_SSC_X86_KERNELS)
  if (wt) {
    detail::linear_rows_f32_avx512(x + r0 * ldx, ldx, in, wt, b, out, y + r0 * ldy, ldy, n,
                                   act == Act::Relu ? 1 : act == Act::Sigmoid ? 2 : 0);
    return;
  }
#else
  (void)wt;
#endif
  const Eigen::Map<const RowMat, 0, Stride> X(x + r0 * ldx, n, in, Stride(ldx));
  const Eigen::Map<const RowMat> W(w, out, in);
  Eigen::Map<RowMat, 0, Stride> Y(y + r0 * ldy, n, out, Stride(ldy));
  Y.noalias() = X * W.transpose();
  if (b) Y.rowwise() += Eigen::Map<const Eigen::RowVectorXf>(b, out);
  if (act == Act::Relu) Y = Y.cwiseMax(0.0f);
  if (act == Act::Sigmoid)
    for (std::int64_t r = 0; r < n; ++r)
      for (int o = 0; o < out; ++o) Y(r, o) = sigmoid(Y(r, o));
}

// The same in double for the reference (x and y double).
void linear_d(const double* x, int ldx, int in, const std::vector<float>& w, const std::vector<float>* b, int out,
              double* y, int ldy, std::int64_t n, Act act) {
  for (std::int64_t r = 0; r < n; ++r)
    for (int o = 0; o < out; ++o) {
      double acc = b ? static_cast<double>((*b)[static_cast<std::size_t>(o)]) : 0.0;
      for (int i = 0; i < in; ++i)
        acc += x[r * ldx + i] * static_cast<double>(w[static_cast<std::size_t>(o) * static_cast<std::size_t>(in) +
                                                      static_cast<std::size_t>(i)]);
      if (act == Act::Relu) acc = std::max(acc, 0.0);
      if (act == Act::Sigmoid) acc = 1.0 / (1.0 + std::exp(-acc));
      y[r * ldy + o] = acc;
    }
}

constexpr std::int64_t kChunk = 256;  // rows per GEMM: keeps the chunk's activations in L2

template <class F>
void for_chunks(std::int64_t n, int threads, F&& f) {
  const std::int64_t chunks = (n + kChunk - 1) / kChunk;
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1 && chunks > 1)
  for (std::int64_t c = 0; c < chunks; ++c) f(c * kChunk, std::min(n, (c + 1) * kChunk));
}

}  // namespace

Status SgfeParams::validate() const {
  if (in_channels < 1 || in_channels > 4096) return Status::failure("in_channels must be in [1, 4096]");
  if (reduce_channels < 2 || reduce_channels > 4096 || reduce_channels % 2)
    return Status::failure("reduce_channels must be even and in [2, 4096]");
  if (out_channels < 1 || out_channels > 8192) return Status::failure("out_channels must be in [1, 8192]");
  if (pool_scales.empty() || pool_scales.size() > 8) return Status::failure("pool_scales needs 1..8 entries");
  for (int p : pool_scales)
    if (p < 1 || p > 64) return Status::failure("pool_scales entries must be in [1, 64], got " + std::to_string(p));
  return Status::ok();
}

Sgfe Sgfe::create(const SgfeParams& params, SgfeWeights w) {
  if (const Status s = params.validate(); !s) bad(s.message());
  const auto ci = static_cast<std::size_t>(params.in_channels), cr = static_cast<std::size_t>(params.reduce_channels),
             co = static_cast<std::size_t>(params.out_channels), h = cr / 2, np = params.pool_scales.size();
  need(w.reduce_w, cr * ci, "reduce_w");
  need(w.reduce_b, cr, "reduce_b");
  if (w.ctx_w.size() != np || w.ctx_b.size() != np || w.gate_w.size() != np || w.gate_b.size() != np)
    bad("ctx_w/ctx_b/gate_w/gate_b need one entry per pool scale (" + std::to_string(np) + ")");
  for (std::size_t i = 0; i < np; ++i) {
    const std::string k = "[" + std::to_string(i) + "]";
    need(w.ctx_w[i], h * cr, "ctx_w" + k);
    need(w.ctx_b[i], h, "ctx_b" + k);
    need(w.gate_w[i], h * h, "gate_w" + k);
    need(w.gate_b[i], h, "gate_b" + k);
  }
  need(w.fc_w, h * h, "fc_w");
  need(w.out_fc_w, cr * h, "out_fc_w");
  need(w.lin0_w, cr * 2 * cr, "lin0_w");
  need(w.lin2_w, co * cr, "lin2_w");
  need(w.lin2_b, co, "lin2_b");
  Sgfe op;
  op.params_ = params;
  op.w_ = std::move(w);
  auto tr = [](const std::vector<float>& m, std::size_t out, std::size_t in) {
    std::vector<float> t(m.size());
    for (std::size_t o = 0; o < out; ++o)
      for (std::size_t i = 0; i < in; ++i) t[i * out + o] = m[o * in + i];
    return t;
  };
  op.t_.reduce_w = tr(op.w_.reduce_w, cr, ci);
  for (std::size_t i = 0; i < np; ++i) {
    op.t_.ctx_w.push_back(tr(op.w_.ctx_w[i], h, cr));
    op.t_.gate_w.push_back(tr(op.w_.gate_w[i], h, h));
  }
  op.t_.fc_w = tr(op.w_.fc_w, h, h);
  op.t_.out_fc_w = tr(op.w_.out_fc_w, cr, h);
  op.t_.lin0_w = tr(op.w_.lin0_w, cr, 2 * cr);
  op.t_.lin2_w = tr(op.w_.lin2_w, co, cr);
  return op;
}

void Sgfe::prepare(const Context& ctx, const std::shared_ptr<const CoordSet>& coords) {
  if (!coords) bad("prepare: null coordinate set");
  threads_ = std::max(1, ctx.threads);
  reference_ = ctx.force_reference;
#if defined(HENAV_SSC_X86_KERNELS)
  avx512_ = !reference_ && ctx.isa() == Isa::Avx512;
#endif
  rows_ = coords->size();
  const GridExtent& e = coords->extent();
  const std::size_t np = params_.pool_scales.size(), n = static_cast<std::size_t>(rows_);
  group_.resize(np);
  groups_.assign(np, 0);
  for (std::size_t i = 0; i < np; ++i) {
    const int ps = params_.pool_scales[i];
    const std::int64_t gx = (e.x + ps - 1) / ps, gy = (e.y + ps - 1) / ps, gz = (e.z + ps - 1) / ps;
    const auto cells = static_cast<std::size_t>(e.batch * gx * gy * gz);
    slot_.assign(cells, -1);  // capacity reused across frames
    auto& g = group_[i];
    g.resize(n);
    std::int32_t next = 0;
    for (std::size_t r = 0; r < n; ++r) {
      const Coord& c = coords->coord(static_cast<std::int64_t>(r));
      const auto cell = static_cast<std::size_t>(((c.b * gx + c.x / ps) * gy + c.y / ps) * gz + c.z / ps);
      if (slot_[cell] < 0) slot_[cell] = next++;
      g[r] = slot_[cell];
    }
    groups_[i] = next;
  }
  const std::size_t cr = static_cast<std::size_t>(params_.reduce_channels), h = cr / 2;
  std::size_t gmax = 0;
  for (auto gc : groups_) gmax = std::max(gmax, static_cast<std::size_t>(gc));
  if (reference_) return;  // the reference keeps its own double buffers (allocates; oracle only)
  std::size_t gsum = 0;
  for (auto gc : groups_) gsum += static_cast<std::size_t>(gc);
  s_.resize(n * h);
  z_.resize(n * h);
  u_.resize(n * h);
  cat_.resize(n * 2 * cr);
  r_.resize(n * cr);
  mean_.resize(gmax * cr);
  cnt_.resize(gmax);
  gctx_.resize(gsum * h);
}

void Sgfe::bind(const float* input, float* output) noexcept {
  in_ = input;
  out_ = output;
}

std::int64_t Sgfe::macs() const noexcept {
  const std::int64_t ci = params_.in_channels, cr = params_.reduce_channels, co = params_.out_channels, h = cr / 2;
  const auto np = static_cast<std::int64_t>(params_.pool_scales.size());
  std::int64_t g = 0;
  for (auto gc : groups_) g += gc;
  return rows_ * (ci * cr + h * h + np * h * h + h * cr + 2 * cr * cr + cr * co) + g * cr * h;
}

void Sgfe::run() noexcept {
  if (rows_ == 0) return;
  if (reference_)
    run_reference();
  else
    run_fast();
}

void Sgfe::run_fast() noexcept {
  // the AVX-512 kernel takes the transposed weights; null selects the Eigen path
  const auto T = [this](const std::vector<float>& t) { return avx512_ ? t.data() : nullptr; };
  const int ci = params_.in_channels, cr = params_.reduce_channels, co = params_.out_channels, h = cr / 2;
  const std::int64_t n = rows_;
  const std::size_t np = params_.pool_scales.size();
  float* cat = cat_.data();
  // r straight into the left half of [r, u]
  for_chunks(n, threads_, [&](std::int64_t a, std::int64_t b) {
    linear(in_, ci, ci, w_.reduce_w.data(), w_.reduce_b.data(), cr, cat, 2 * cr, a, b, Act::Relu, T(t_.reduce_w));
  });
  std::size_t goff = 0;  // scale i's group contexts start at gctx_ + goff * h
  std::array<std::size_t, 8> gbase{};  // pool_scales has at most 8 entries (validate)
  for (std::size_t i = 0; i < np; ++i) {
    const std::int32_t G = groups_[i];
    const std::int32_t* g = group_[i].data();
    float* mean = mean_.data();
    float* cnt = cnt_.data();
    std::fill(mean, mean + static_cast<std::ptrdiff_t>(G) * cr, 0.0f);
    std::fill(cnt, cnt + G, 0.0f);
    for (std::int64_t r = 0; r < n; ++r) {  // serial: N*Cr adds, cheap next to the GEMMs
      float* m = mean + static_cast<std::size_t>(g[r]) * static_cast<std::size_t>(cr);
      const float* x = cat + r * 2 * cr;
      for (int c = 0; c < cr; ++c) m[c] += x[c];
      cnt[g[r]] += 1.0f;
    }
    for (std::int32_t k = 0; k < G; ++k) {
      float* m = mean + static_cast<std::size_t>(k) * static_cast<std::size_t>(cr);
      const float cn = cnt[k];
      for (int c = 0; c < cr; ++c) m[c] /= cn;
    }
    gbase[i] = goff;
    float* gc = gctx_.data() + goff * static_cast<std::size_t>(h);
    for_chunks(G, threads_, [&](std::int64_t a, std::int64_t b) {
      linear(mean, cr, cr, w_.ctx_w[i].data(), w_.ctx_b[i].data(), h, gc, h, a, b, Act::Relu, T(t_.ctx_w[i]));
    });
    goff += static_cast<std::size_t>(G);
  }
  // The voxels read their groups' contexts in place (no per-voxel copy of them).
  auto context = [&](std::size_t i, std::int64_t r) {
    return gctx_.data() + (gbase[i] + static_cast<std::size_t>(group_[i][static_cast<std::size_t>(r)])) * static_cast<std::size_t>(h);
  };
  for_chunks(n, threads_, [&](std::int64_t a, std::int64_t b) {
    float* s = s_.data();
    for (std::int64_t r = a; r < b; ++r) {
      float* sr = s + r * h;
      for (int c = 0; c < h; ++c) sr[c] = 0.0f;  // sum in pool-scale order, like Python's sum()
      for (std::size_t i = 0; i < np; ++i) {
        const float* cx = context(i, r);
        for (int c = 0; c < h; ++c) sr[c] += cx[c];
      }
    }
    linear(s, h, h, w_.fc_w.data(), nullptr, h, z_.data(), h, a, b, Act::Relu, T(t_.fc_w));
    float* u = u_.data();
    for (std::size_t i = 0; i < np; ++i) {
      linear(z_.data(), h, h, w_.gate_w[i].data(), w_.gate_b[i].data(), h, s, h, a, b, Act::Sigmoid, T(t_.gate_w[i]));
      for (std::int64_t r = a; r < b; ++r) {
        const float* cx = context(i, r);
        const float* sr = s + r * h;
        float* ur = u + r * h;
        if (i == 0)
          for (int c = 0; c < h; ++c) ur[c] = sr[c] * cx[c];
        else
          for (int c = 0; c < h; ++c) ur[c] += sr[c] * cx[c];
      }
    }
    linear(u, h, h, w_.out_fc_w.data(), nullptr, cr, cat + cr, 2 * cr, a, b, Act::None, T(t_.out_fc_w));
    linear(cat, 2 * cr, 2 * cr, w_.lin0_w.data(), nullptr, cr, r_.data(), cr, a, b, Act::Relu, T(t_.lin0_w));
    linear(r_.data(), cr, cr, w_.lin2_w.data(), w_.lin2_b.data(), co, out_, co, a, b, Act::None, T(t_.lin2_w));
  });
}

void Sgfe::run_reference() noexcept {
  const int ci = params_.in_channels, cr = params_.reduce_channels, co = params_.out_channels, h = cr / 2;
  const std::int64_t n = rows_;
  const std::size_t np = params_.pool_scales.size(), un = static_cast<std::size_t>(n);
  try {
    std::vector<double> x(un * static_cast<std::size_t>(ci)), cat(un * 2 * static_cast<std::size_t>(cr));
    for (std::size_t k = 0; k < x.size(); ++k) x[k] = in_[k];
    linear_d(x.data(), ci, ci, w_.reduce_w, &w_.reduce_b, cr, cat.data(), 2 * cr, n, Act::Relu);
    std::vector<double> ctx(np * un * static_cast<std::size_t>(h)), s(un * static_cast<std::size_t>(h), 0.0);
    for (std::size_t i = 0; i < np; ++i) {
      const auto G = static_cast<std::size_t>(groups_[i]);
      std::vector<double> mean(G * static_cast<std::size_t>(cr), 0.0), cnt(G, 0.0), gc(G * static_cast<std::size_t>(h));
      for (std::size_t r = 0; r < un; ++r) {
        const auto k = static_cast<std::size_t>(group_[i][r]);
        for (int c = 0; c < cr; ++c) mean[k * static_cast<std::size_t>(cr) + static_cast<std::size_t>(c)] += cat[r * 2 * static_cast<std::size_t>(cr) + static_cast<std::size_t>(c)];
        cnt[k] += 1.0;
      }
      for (std::size_t k = 0; k < G; ++k)
        for (int c = 0; c < cr; ++c) mean[k * static_cast<std::size_t>(cr) + static_cast<std::size_t>(c)] /= cnt[k];
      linear_d(mean.data(), cr, cr, w_.ctx_w[i], &w_.ctx_b[i], h, gc.data(), h, static_cast<std::int64_t>(G), Act::Relu);
      for (std::size_t r = 0; r < un; ++r)
        for (int c = 0; c < h; ++c) {
          const double v = gc[static_cast<std::size_t>(group_[i][r]) * static_cast<std::size_t>(h) + static_cast<std::size_t>(c)];
          ctx[(i * un + r) * static_cast<std::size_t>(h) + static_cast<std::size_t>(c)] = v;
          s[r * static_cast<std::size_t>(h) + static_cast<std::size_t>(c)] += v;
        }
    }
    std::vector<double> z(s.size()), a(s.size()), u(s.size(), 0.0);
    linear_d(s.data(), h, h, w_.fc_w, nullptr, h, z.data(), h, n, Act::Relu);
    for (std::size_t i = 0; i < np; ++i) {
      linear_d(z.data(), h, h, w_.gate_w[i], &w_.gate_b[i], h, a.data(), h, n, Act::Sigmoid);
      for (std::size_t k = 0; k < u.size(); ++k) u[k] += a[k] * ctx[i * un * static_cast<std::size_t>(h) + k];
    }
    linear_d(u.data(), h, h, w_.out_fc_w, nullptr, cr, cat.data() + cr, 2 * cr, n, Act::None);
    std::vector<double> t(un * static_cast<std::size_t>(cr)), o(un * static_cast<std::size_t>(co));
    linear_d(cat.data(), 2 * cr, 2 * cr, w_.lin0_w, nullptr, cr, t.data(), cr, n, Act::Relu);
    linear_d(t.data(), cr, cr, w_.lin2_w, &w_.lin2_b, co, o.data(), co, n, Act::None);
    for (std::size_t k = 0; k < o.size(); ++k) out_[k] = static_cast<float>(o[k]);
  } catch (...) {  // the oracle allocates; out of memory leaves NaN rather than escaping noexcept
    std::fill(out_, out_ + un * static_cast<std::size_t>(co), std::nanf(""));
  }
}

}  // namespace henav::ssc
