// Optimised submanifold conv: centre offset as a GEMM straight on the input rows (no gather),
// every other offset as gather -> GEMM -> scatter-add in tiles of kTileRows pairs.
//
// Threads split the rows (centre, epilogue) or the pairs of one offset (others). Within one
// offset every output row occurs at most once, so threads never write the same row; a barrier
// separates offsets. Each output element is accumulated in a fixed order (centre, then offsets
// in KRSC order), so one-thread results are bit-reproducible and both rulebook variants agree.
#define EIGEN_DONT_PARALLELIZE  // threads are ours (Context::threads), never Eigen's
#include <Eigen/Core>
#include <algorithm>
#include <cstring>
#if defined(HENAV_HAVE_OPENMP)
#include <omp.h>
#endif

#include "henav/ssc/detail/sparse_kernels.hpp"

namespace henav::ssc::detail {
namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMap = Eigen::Map<const RowMat>;
using Map = Eigen::Map<RowMat>;

// Small tiles keep the gather/product buffers in L1/L2 and Eigen's packing workspace on the
// stack (below EIGEN_STACK_ALLOCATION_LIMIT), so run() never allocates.
constexpr std::int64_t kTileRows = 128;

void range(std::int64_t n, int tid, int nt, std::int64_t& b, std::int64_t& e) {
  b = n * tid / nt;
  e = n * (tid + 1) / nt;
}

void body(const SubmConvArgs& a, int tid, int nt, float* gather, float* product) {
  const Rulebook& rb = *a.rulebook;
  const int cin = a.cin, cout = a.cout;
  const int centre = rb.centre();
  const std::int64_t wsz = static_cast<std::int64_t>(cin) * cout;
  std::int64_t r0, r1;
  range(a.rows, tid, nt, r0, r1);

  {  // centre: identity pairs, so a plain GEMM on the rows
    const ConstMap w(a.weight + centre * wsz, cin, cout);
    for (std::int64_t t = r0; t < r1; t += kTileRows) {
      const std::int64_t m = std::min(kTileRows, r1 - t);
      Map(a.output + t * cout, m, cout).noalias() = ConstMap(a.input + t * cin, m, cin) * w;
    }
  }
  for (int k = 0; k < rb.kernel_volume(); ++k) {
    const std::int64_t n = rb.pair_count(k);
    if (k == centre || n == 0) continue;
#if defined(HENAV_HAVE_OPENMP)
    if (nt > 1) {
#pragma omp barrier
    }
#endif
    std::int64_t p0, p1;
    range(n, tid, nt, p0, p1);
    const std::int32_t* ir = rb.in_rows(k);
    const std::int32_t* orow = rb.out_rows(k);
    const ConstMap w(a.weight + k * wsz, cin, cout);
    for (std::int64_t t = p0; t < p1; t += kTileRows) {
      const std::int64_t m = std::min(kTileRows, p1 - t);
      for (std::int64_t p = 0; p < m; ++p)
        std::memcpy(gather + p * cin, a.input + static_cast<std::int64_t>(ir[t + p]) * cin,
                    sizeof(float) * static_cast<std::size_t>(cin));
      Map(product, m, cout).noalias() = ConstMap(gather, m, cin) * w;
      for (std::int64_t p = 0; p < m; ++p) {
        float* __restrict y = a.output + static_cast<std::int64_t>(orow[t + p]) * cout;
        const float* __restrict src = product + p * cout;
        for (int o = 0; o < cout; ++o) y[o] += src[o];
      }
    }
  }
#if defined(HENAV_HAVE_OPENMP)
  if (nt > 1) {
#pragma omp barrier
  }
#endif
  if (a.bias || a.residual || a.activation != 0) {
    for (std::int64_t r = r0; r < r1; ++r) {
      float* __restrict y = a.output + r * cout;
      if (a.bias)
        for (int o = 0; o < cout; ++o) y[o] += a.bias[o];
      if (a.residual) {
        const float* __restrict res = a.residual + r * cout;
        for (int o = 0; o < cout; ++o) y[o] += res[o];
      }
      if (a.activation == 1)
        for (int o = 0; o < cout; ++o) y[o] = y[o] > 0.0f ? y[o] : 0.0f;
      else if (a.activation == 2)
        for (int o = 0; o < cout; ++o) y[o] = y[o] > 0.0f ? y[o] : y[o] * a.negative_slope;
    }
  }
}

}  // namespace

std::int64_t subm_conv3d_gemm_tile_rows() noexcept { return kTileRows; }

void subm_conv3d_f32_gemm(const SubmConvArgs& a, int threads, float* gather, float* product,
                          std::int64_t chunk) noexcept {
  const int nt = std::max(1, threads);
#if defined(HENAV_HAVE_OPENMP)
  if (nt > 1) {
#pragma omp parallel num_threads(nt)
    {
      const int tid = omp_get_thread_num();
      const int got = omp_get_num_threads();  // the runtime may give fewer threads
      body(a, tid, got, gather + tid * chunk * a.cin, product + tid * chunk * a.cout);
    }
    return;
  }
#endif
  body(a, 0, 1, gather, product);
}

}  // namespace henav::ssc::detail
