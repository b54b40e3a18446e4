// Default BEV projection: rows are grouped by BEV cell at prepare time (counting sort, stable, so
// max order is row order), then each used column's max over its rows is computed contiguously in
// channel space and written out as one strided store per channel.
#include <algorithm>
#include <cstring>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/detail/sparse_kernels.hpp"
#include "henav/ssc/ops/bev_projection.hpp"
#include "thread_id.hpp"

namespace henav::ssc {

Status BevProjectionParams::validate() const {
  if (channels < 1) return Status::failure("BevProjectionParams.channels must be >= 1, got " + std::to_string(channels));
  return Status::ok();
}

BevProjection::BevProjection(const BevProjectionParams& params) : params_(params) {
  if (const Status s = params.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "BevProjection");
}

void BevProjection::prepare(const Context& ctx, const std::shared_ptr<const CoordSet>& coords) {
  if (!coords) throw Error(ErrorCode::InvalidArgument, "coordinate set is null", "BevProjection::prepare");
  coords_ = coords;
  reference_ = ctx.force_reference;
  const GridExtent& e = coords->extent();
  const std::uint64_t cells = static_cast<std::uint64_t>(e.batch) * e.y * e.x;
  if (cells > 0x7fffffffull)
    throw Error(ErrorCode::InvalidArgument, "BEV map too large for int32 cell indices", "BevProjection::prepare");
  out_size_ = static_cast<std::size_t>(cells) * static_cast<std::size_t>(params_.channels);
  const std::size_t n = static_cast<std::size_t>(coords->size());
  cell_.resize(n);
  std::vector<std::int32_t> count(static_cast<std::size_t>(cells) + 1, 0);
  for (std::size_t r = 0; r < n; ++r) {
    const Coord& c = coords->coord(static_cast<std::int64_t>(r));
    cell_[r] = static_cast<std::int32_t>((static_cast<std::int64_t>(c.b) * e.y + c.y) * e.x + c.x);
    ++count[static_cast<std::size_t>(cell_[r]) + 1];
  }
  used_cells_.clear();
  cell_begin_.clear();
  for (std::size_t c = 0; c < cells; ++c) {
    if (count[c + 1] > 0) {
      used_cells_.push_back(static_cast<std::int32_t>(c));
      cell_begin_.push_back(count[c]);
    }
    count[c + 1] += count[c];
  }
  cell_begin_.push_back(static_cast<std::int32_t>(n));
  order_.resize(n);
  for (std::size_t r = 0; r < n; ++r) order_[static_cast<std::size_t>(count[static_cast<std::size_t>(cell_[r])]++)] = static_cast<std::int32_t>(r);
  threads_ = std::max(1, ctx.threads);
  column_.assign(static_cast<std::size_t>(params_.channels) * static_cast<std::size_t>(threads_), 0.0f);
}

void BevProjection::bind(const float* features, float* output) noexcept {
  in_ = features;
  out_ = output;
}

void BevProjection::run() noexcept {
  if (!coords_ || !out_) return;
  const int ch = params_.channels;
  if (reference_) {
    detail::bev_max_projection_f32_ref(*coords_, in_, ch, out_);
    return;
  }
  const GridExtent& e = coords_->extent();
  const std::size_t hw = static_cast<std::size_t>(e.y) * e.x;
  const std::int64_t planes = static_cast<std::int64_t>(e.batch) * ch;
  const std::int64_t used = static_cast<std::int64_t>(used_cells_.size());
  const int threads = threads_;
  // Threads split the zero fill by planes and the used cells into contiguous ranges (each cell
  // writes only its own outputs, so the result does not depend on the split).
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel num_threads(threads) if (threads > 1)
#endif
  {
#if defined(HENAV_HAVE_OPENMP)
#pragma omp for schedule(static)
#endif
    for (std::int64_t pl = 0; pl < planes; ++pl)
      std::memset(out_ + static_cast<std::size_t>(pl) * hw, 0, hw * sizeof(float));
    float* col = column_.data() + static_cast<std::size_t>(detail::thread_id()) * static_cast<std::size_t>(ch);
#if defined(HENAV_HAVE_OPENMP)
#pragma omp for schedule(static)
#endif
    for (std::int64_t u = 0; u < used; ++u) {
      const std::int32_t* rows = order_.data() + cell_begin_[static_cast<std::size_t>(u)];
      const std::int32_t cnt = cell_begin_[static_cast<std::size_t>(u) + 1] - cell_begin_[static_cast<std::size_t>(u)];
      std::memcpy(col, in_ + static_cast<std::size_t>(rows[0]) * ch, sizeof(float) * static_cast<std::size_t>(ch));
      for (std::int32_t j = 1; j < cnt; ++j) {
        const float* f = in_ + static_cast<std::size_t>(rows[j]) * ch;
        for (int c = 0; c < ch; ++c) col[c] = std::max(col[c], f[c]);
      }
      const std::size_t cell = static_cast<std::size_t>(used_cells_[static_cast<std::size_t>(u)]);
      const std::size_t b = cell / hw, yx = cell % hw;
      float* dst = out_ + b * static_cast<std::size_t>(ch) * hw + yx;
      for (int c = 0; c < ch; ++c) dst[static_cast<std::size_t>(c) * hw] = col[c];
    }
  }
  (void)threads;
}

}  // namespace henav::ssc
