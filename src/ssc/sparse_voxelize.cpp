#include <algorithm>
#include <cmath>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/ops/voxelize.hpp"

namespace henav::ssc {

Status VoxelizeParams::validate() const {
  static const char* const kAxis[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    if (!(lim_max[static_cast<std::size_t>(a)] > lim_min[static_cast<std::size_t>(a)]))
      return Status::failure(std::string("VoxelizeParams.lim_max[") + kAxis[a] + "] must exceed lim_min");
    if (size[static_cast<std::size_t>(a)] < 1)
      return Status::failure(std::string("VoxelizeParams.size[") + kAxis[a] + "] must be >= 1");
  }
  if (!(crop_margin >= 0.0f)) return Status::failure("VoxelizeParams.crop_margin must be >= 0");
  if (scales.empty()) return Status::failure("VoxelizeParams.scales must not be empty");
  for (float s : scales) {
    if (!(s > 0.0f) || !std::isfinite(s)) return Status::failure("VoxelizeParams.scales must be positive");
    for (int a = 0; a < 3; ++a)
      if (std::floor(static_cast<double>(size[static_cast<std::size_t>(a)]) / s) < 1.0 ||
          static_cast<double>(size[static_cast<std::size_t>(a)]) / s > 1 << 20)
        return Status::failure("VoxelizeParams.scales: scale " + std::to_string(s) + " gives an empty or huge grid");
  }
  return Status::ok();
}

Voxelizer::Voxelizer(VoxelizeParams params) : params_(std::move(params)) {
  if (const Status s = params_.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "Voxelizer");
  result_.scales.resize(params_.scales.size());
  bitmaps_.resize(params_.scales.size());
  for (std::size_t i = 0; i < params_.scales.size(); ++i) {
    VoxelScale& vs = result_.scales[i];
    vs.scale = params_.scales[i];
    const auto dim = [&](int a) {
      return static_cast<std::int32_t>(std::floor(static_cast<double>(params_.size[static_cast<std::size_t>(a)]) / vs.scale));
    };
    vs.extent = GridExtent{1, dim(0), dim(1), dim(2)};
  }
}

int Voxelizer::scale_index(float scale) const noexcept {
  for (std::size_t i = 0; i < params_.scales.size(); ++i)
    if (params_.scales[i] == scale) return static_cast<int>(i);
  return -1;
}

void Voxelizer::prepare(const Context& ctx, std::size_t max_points) {
  reference_ = ctx.force_reference;
  result_.kept.reserve(max_points);
  keys_.reserve(max_points);
  for (std::size_t i = 0; i < result_.scales.size(); ++i) {
    VoxelScale& vs = result_.scales[i];
    vs.point_voxel.reserve(max_points);
    vs.voxels.reserve(std::min<std::size_t>(max_points, vs.extent.volume()));
    if (!reference_) bitmaps_[i].assign(static_cast<std::size_t>((vs.extent.volume() + 63) / 64), 0);
  }
  if (reference_) sort_buf_.reserve(max_points);
}

namespace {

// Unique sorted keys with inverse, by sorting (the reference).
void unique_sort(const std::vector<std::uint64_t>& keys, const GridExtent& e, VoxelScale& vs,
                 std::vector<std::pair<std::uint64_t, std::int32_t>>& buf) {
  buf.resize(keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) buf[i] = {keys[i], static_cast<std::int32_t>(i)};
  std::sort(buf.begin(), buf.end());
  vs.voxels.clear();
  vs.point_voxel.resize(keys.size());
  for (std::size_t i = 0; i < buf.size(); ++i) {
    if (i == 0 || buf[i].first != buf[i - 1].first) vs.voxels.push_back(e.unkey(buf[i].first));
    vs.point_voxel[static_cast<std::size_t>(buf[i].second)] = static_cast<std::int32_t>(vs.voxels.size() - 1);
  }
}

// Unique sorted keys with inverse via an occupancy bitmap over the grid and popcount ranks.
void unique_bitmap(const std::vector<std::uint64_t>& keys, const GridExtent& e, VoxelScale& vs,
                   std::vector<std::uint64_t>& bits, std::vector<std::uint32_t>& ranks) {
  const std::size_t words = static_cast<std::size_t>((e.volume() + 63) / 64);
  if (bits.size() != words) bits.assign(words, 0);  // only when prepare() was skipped
  for (std::uint64_t k : keys) bits[k >> 6] |= std::uint64_t{1} << (k & 63);
  ranks.resize(words);
  std::uint32_t total = 0;
  vs.voxels.clear();
  for (std::size_t w = 0; w < words; ++w) {
    ranks[w] = total;
    std::uint64_t b = bits[w];
    total += static_cast<std::uint32_t>(__builtin_popcountll(b));
    while (b) {
      const int t = __builtin_ctzll(b);
      vs.voxels.push_back(e.unkey((static_cast<std::uint64_t>(w) << 6) | static_cast<std::uint64_t>(t)));
      b &= b - 1;
    }
  }
  vs.point_voxel.resize(keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const std::uint64_t k = keys[i];
    const std::uint64_t below = bits[k >> 6] & ((std::uint64_t{1} << (k & 63)) - 1);
    vs.point_voxel[i] = static_cast<std::int32_t>(ranks[k >> 6] + static_cast<std::uint32_t>(__builtin_popcountll(below)));
  }
  for (std::uint64_t k : keys) bits[k >> 6] = 0;  // leave the bitmap clean for the next frame
}

}  // namespace

const Voxelization& Voxelizer::run(const float* points, std::size_t n) {
  for (std::size_t i = 0; i < n * 4; ++i)
    if (!std::isfinite(points[i]))
      throw Error(ErrorCode::InvalidInput,
                  "point " + std::to_string(i / 4) + " has a NaN or infinite value in column " + std::to_string(i % 4),
                  "Voxelizer::run");
  std::array<float, 3> lo{}, hi{}, span{};
  for (std::size_t a = 0; a < 3; ++a) {
    lo[a] = static_cast<float>(static_cast<double>(params_.lim_min[a]) + params_.crop_margin);
    hi[a] = static_cast<float>(static_cast<double>(params_.lim_max[a]) - params_.crop_margin);
    span[a] = params_.lim_max[a] - params_.lim_min[a];
  }
  result_.kept.clear();
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = points + 4 * i;
    if (p[0] > lo[0] && p[0] < hi[0] && p[1] > lo[1] && p[1] < hi[1] && p[2] > lo[2] && p[2] < hi[2])
      result_.kept.push_back(static_cast<std::int32_t>(i));
  }
  // Quantise per scale; a kept point whose index still falls outside (float edge cases, or a
  // zero crop margin) is dropped at every scale so all scales share one point list.
  for (std::size_t s = 0; s < result_.scales.size(); ++s) {
    const GridExtent& e = result_.scales[s].extent;
    const float g[3] = {static_cast<float>(e.x), static_cast<float>(e.y), static_cast<float>(e.z)};
    std::size_t w = 0;
    for (std::int32_t idx : result_.kept) {
      const float* p = points + 4 * static_cast<std::size_t>(idx);
      bool inside = true;
      std::int64_t q[3];
      for (int a = 0; a < 3; ++a) {
        const float t = ((p[a] - params_.lim_min[static_cast<std::size_t>(a)]) / span[static_cast<std::size_t>(a)]) * g[a];
        q[a] = static_cast<std::int64_t>(t);  // truncation toward zero, as the int64 cast in torch
        inside = inside && t >= 0.0f && q[a] < static_cast<std::int64_t>(g[a]);
      }
      if (inside) result_.kept[w++] = idx;
    }
    result_.kept.resize(w);
  }
  result_.dropped = static_cast<std::int64_t>(n) - static_cast<std::int64_t>(result_.kept.size());
  for (std::size_t s = 0; s < result_.scales.size(); ++s) {
    VoxelScale& vs = result_.scales[s];
    const GridExtent& e = vs.extent;
    const float g[3] = {static_cast<float>(e.x), static_cast<float>(e.y), static_cast<float>(e.z)};
    keys_.resize(result_.kept.size());
    for (std::size_t i = 0; i < result_.kept.size(); ++i) {
      const float* p = points + 4 * static_cast<std::size_t>(result_.kept[i]);
      Coord c;
      c.x = static_cast<std::int32_t>(((p[0] - params_.lim_min[0]) / span[0]) * g[0]);
      c.y = static_cast<std::int32_t>(((p[1] - params_.lim_min[1]) / span[1]) * g[1]);
      c.z = static_cast<std::int32_t>(((p[2] - params_.lim_min[2]) / span[2]) * g[2]);
      keys_[i] = e.key(c);
    }
    if (reference_)
      unique_sort(keys_, e, vs, sort_buf_);
    else
      unique_bitmap(keys_, e, vs, bitmaps_[s], ranks_);
  }
  return result_;
}

}  // namespace henav::ssc
