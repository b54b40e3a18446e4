// Reference BEV max projection: per row and channel, compare into the NCHW map with a seen flag.
#include <algorithm>
#include <vector>

#include "henav/ssc/detail/sparse_kernels.hpp"

namespace henav::ssc::detail {

void bev_max_projection_f32_ref(const CoordSet& cs, const float* feat, int channels, float* out) noexcept {
  const GridExtent& e = cs.extent();
  const std::size_t hw = static_cast<std::size_t>(e.y) * e.x;
  std::fill(out, out + static_cast<std::size_t>(e.batch) * channels * hw, 0.0f);
  std::vector<unsigned char> seen;  // the reference may allocate; the default path does not
  try {
    seen.assign(static_cast<std::size_t>(e.batch) * hw, 0);
  } catch (...) {
    return;
  }
  for (std::int64_t r = 0; r < cs.size(); ++r) {
    const Coord& c = cs.coord(r);
    const std::size_t cell = static_cast<std::size_t>(c.y) * e.x + c.x;
    const bool first = !seen[static_cast<std::size_t>(c.b) * hw + cell];
    seen[static_cast<std::size_t>(c.b) * hw + cell] = 1;
    for (int ch = 0; ch < channels; ++ch) {
      float& dst = out[(static_cast<std::size_t>(c.b) * channels + ch) * hw + cell];
      const float v = feat[static_cast<std::size_t>(r) * channels + ch];
      dst = first ? v : std::max(dst, v);
    }
  }
}

}  // namespace henav::ssc::detail
