// Default BEV projection: rows are grouped by BEV cell at prepare time (counting sort, stable, so
// max order is row order). Per map line (b, y), each used column's max over its rows is computed
// contiguously in channel space into a [x][channel] buffer (zero for empty columns), and the
// line is then written once per channel plane, sequentially. (One strided store per channel and
// cell, into a zeroed map, took ~70 % of the op in read-for-ownership misses.)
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
  const std::size_t lines = static_cast<std::size_t>(e.batch) * static_cast<std::size_t>(e.y);
  line_begin_.assign(lines + 1, 0);
  for (std::size_t u = 0, l = 0; l <= lines; ++l) {  // used cells are ascending, so lines are contiguous
    while (u < used_cells_.size() && static_cast<std::size_t>(used_cells_[u]) / static_cast<std::size_t>(e.x) < l) ++u;
    line_begin_[l] = static_cast<std::int32_t>(u);
  }
  order_.resize(n);
  for (std::size_t r = 0; r < n; ++r) order_[static_cast<std::size_t>(count[static_cast<std::size_t>(cell_[r])]++)] = static_cast<std::int32_t>(r);
  threads_ = std::max(1, ctx.threads);
  line_.assign(static_cast<std::size_t>(params_.channels) * static_cast<std::size_t>(e.x) * static_cast<std::size_t>(threads_), 0.0f);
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
  const std::size_t X = static_cast<std::size_t>(e.x), hw = static_cast<std::size_t>(e.y) * X;
  const std::int64_t lines = static_cast<std::int64_t>(e.batch) * e.y;
  const int threads = threads_;
  // Threads take contiguous ranges of lines; each line writes only its own outputs, so the
  // result does not depend on the split.
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
#endif
  for (std::int64_t l = 0; l < lines; ++l) {
    float* buf = line_.data() + static_cast<std::size_t>(detail::thread_id()) * X * static_cast<std::size_t>(ch);
    const std::int32_t u0 = line_begin_[static_cast<std::size_t>(l)], u1 = line_begin_[static_cast<std::size_t>(l) + 1];
    const std::size_t b = static_cast<std::size_t>(l) / static_cast<std::size_t>(e.y), y = static_cast<std::size_t>(l) % static_cast<std::size_t>(e.y);
    float* dst = out_ + b * static_cast<std::size_t>(ch) * hw + y * X;
    if (u0 == u1) {  // an empty line
      for (int c = 0; c < ch; ++c) std::memset(dst + static_cast<std::size_t>(c) * hw, 0, X * sizeof(float));
      continue;
    }
    std::memset(buf, 0, X * static_cast<std::size_t>(ch) * sizeof(float));
    for (std::int32_t u = u0; u < u1; ++u) {
      const std::int32_t* rows = order_.data() + cell_begin_[static_cast<std::size_t>(u)];
      const std::int32_t cnt = cell_begin_[static_cast<std::size_t>(u) + 1] - cell_begin_[static_cast<std::size_t>(u)];
      float* col = buf + static_cast<std::size_t>(used_cells_[static_cast<std::size_t>(u)]) % X * static_cast<std::size_t>(ch);
      std::memcpy(col, in_ + static_cast<std::size_t>(rows[0]) * ch, sizeof(float) * static_cast<std::size_t>(ch));
      for (std::int32_t j = 1; j < cnt; ++j) {
        const float* f = in_ + static_cast<std::size_t>(rows[j]) * ch;
        for (int c = 0; c < ch; ++c) col[c] = std::max(col[c], f[c]);
      }
    }
    for (int c = 0; c < ch; ++c) {
      float* d = dst + static_cast<std::size_t>(c) * hw;
      for (std::size_t x = 0; x < X; ++x) d[x] = buf[x * static_cast<std::size_t>(ch) + static_cast<std::size_t>(c)];
    }
  }
  (void)threads;
}

}  // namespace henav::ssc
