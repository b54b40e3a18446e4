#pragma once
// Sparse -> BEV max projection (lbscnet-spec.md §2.1 "Semantic BEV projection", used by §2.3):
// rows sharing (b, y, x) are reduced by max over z into a caller-provided dense buffer laid out
// NCHW = [batch][channels][H = extent.y][W = extent.x] (channel planes, x fastest). Empty columns
// are 0 (spconv densify into zeros); non-empty maxima may be negative. NaN features propagate
// like torch amax only if they come first in a column; do not feed NaN.
#include <cstdint>
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/sparse_tensor.hpp"

namespace henav::ssc {

struct HENAV_API BevProjectionParams {
  int channels = 0;
  Status validate() const;
};

class HENAV_API BevProjection {
 public:
  explicit BevProjection(const BevProjectionParams& params);  // throws henav::Error(InvalidArgument)

  // Sizes the column buffers for `coords`; output_size() floats are then expected.
  void prepare(const Context& ctx, const std::shared_ptr<const CoordSet>& coords);
  std::size_t output_size() const noexcept { return out_size_; }

  // features [N, channels] row-major; output NCHW as above (fully overwritten).
  void bind(const float* features, float* output) noexcept;
  void run() noexcept;

 private:
  BevProjectionParams params_;
  std::shared_ptr<const CoordSet> coords_;
  bool reference_ = false;
  std::size_t out_size_ = 0;
  std::vector<std::int32_t> cell_;   // per row: b*H*W + y*W + x
  std::vector<std::int32_t> order_;  // rows grouped by cell (counting sort), cells ascending
  std::vector<std::int32_t> cell_begin_;  // per used cell
  std::vector<std::int32_t> used_cells_;
  std::vector<std::int32_t> line_begin_;  // per (b, y) line of the map: its first used cell
  std::vector<float> line_;          // one line's maxima [x][channel], per thread
  int threads_ = 1;                  // ctx.threads: the map's lines are split across them
  const float* in_ = nullptr;
  float* out_ = nullptr;
};

}  // namespace henav::ssc
