#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/detail/sparse_kernels.hpp"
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
    fast_ = fast_ && vs.extent.volume() <= (std::uint64_t{1} << 32);  // 32-bit keys
  }
  fast_ = fast_ && params_.scales.size() <= static_cast<std::size_t>(detail::kVoxelizeMaxFastScales);
  keys32_.resize(params_.scales.size());
}

int Voxelizer::scale_index(float scale) const noexcept {
  for (std::size_t i = 0; i < params_.scales.size(); ++i)
    if (params_.scales[i] == scale) return static_cast<int>(i);
  return -1;
}

void Voxelizer::prepare(const Context& ctx, std::size_t max_points) {
  reference_ = ctx.force_reference;
  avx512_ = ctx.isa() == Isa::Avx512;
  const bool fast = !reference_ && fast_;
  result_.kept.reserve(max_points);
  for (std::size_t i = 0; i < result_.scales.size(); ++i) {
    VoxelScale& vs = result_.scales[i];
    vs.point_voxel.reserve(max_points);
    vs.voxels.reserve(std::min<std::size_t>(max_points, vs.extent.volume()));
    if (fast) {
      bitmaps_[i].assign(static_cast<std::size_t>((vs.extent.volume() + 63) / 64), 0);
      keys32_[i].resize(max_points);
    }
  }
  if (fast) {
    t_.resize(3 * max_points);
  } else {
    keys_.reserve(max_points);
    sort_buf_.reserve(max_points);
  }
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

// True when any value is NaN or +-inf (exponent bits all set); branch-free so it vectorises.
bool any_non_finite(const float* v, std::size_t count) noexcept {
  std::uint32_t bad = 0;
  for (std::size_t i = 0; i < count; ++i) {
    std::uint32_t b;
    std::memcpy(&b, v + i, sizeof b);
    bad |= static_cast<std::uint32_t>((b & 0x7f800000u) == 0x7f800000u);
  }
  return bad != 0;
}

}  // namespace

const Voxelization& Voxelizer::run(const float* points, std::size_t n) {
  if (any_non_finite(points, n * 4))  // name the first bad value; nothing written yet
    for (std::size_t i = 0; i < n * 4; ++i)
      if (!std::isfinite(points[i]))
        throw Error(ErrorCode::InvalidInput,
                    "point " + std::to_string(i / 4) + " has a NaN or infinite value in column " + std::to_string(i % 4),
                    "Voxelizer::run");
  result_.kept.clear();
  if (reference_ || !fast_)
    run_reference(points, n);
  else
    run_fast(points, n);
  result_.dropped = static_cast<std::int64_t>(n) - static_cast<std::int64_t>(result_.kept.size());
  return result_;
}

// Crop, then per scale quantise every kept point (division per scale, as written in the spec),
// drop points outside any scale, and sort the keys.
void Voxelizer::run_reference(const float* points, std::size_t n) {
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
    unique_sort(keys_, e, vs, sort_buf_);
  }
}

// Same results without a division per scale or a sort: t = (p - lim_min) / span is the float
// every scale's index starts from, so it is computed once per point and axis; per scale only
// trunc(t * g) remains. Keys are 32-bit (fast_ needs every grid below 2^32 voxels); a voxel's
// coordinates are trunc(t * g) of any of its points, so keys are never decoded.
void Voxelizer::run_fast(const float* points, std::size_t n) {
  const std::size_t ns = result_.scales.size();
  detail::VoxelizeKeyArgs a;
  for (std::size_t k = 0; k < 3; ++k) {
    a.lo[k] = static_cast<float>(static_cast<double>(params_.lim_min[k]) + params_.crop_margin);
    a.hi[k] = static_cast<float>(static_cast<double>(params_.lim_max[k]) - params_.crop_margin);
    a.lim_min[k] = params_.lim_min[k];
    a.span[k] = params_.lim_max[k] - params_.lim_min[k];
  }
  a.scales = static_cast<int>(ns);
  std::uint32_t* keys[detail::kVoxelizeMaxFastScales] = {};
  for (std::size_t s = 0; s < ns; ++s) {
    const GridExtent& e = result_.scales[s].extent;
    a.scale[s] = {{static_cast<float>(e.x), static_cast<float>(e.y), static_cast<float>(e.z)},
                  {static_cast<std::uint32_t>(e.x), static_cast<std::uint32_t>(e.y), static_cast<std::uint32_t>(e.z)}};
    if (keys32_[s].size() < n) keys32_[s].resize(n);
    keys[s] = keys32_[s].data();
  }
  if (t_.size() < 3 * n) t_.resize(3 * n);
  result_.kept.resize(n);  // within the prepared capacity
  std::size_t kept = 0;
#if defined(HENAV_SSC_X86_KERNELS)
  if (avx512_)
    kept = detail::voxelize_keys_f32_avx512(a, points, n, t_.data(), result_.kept.data(), keys);
  else
#endif
    kept = detail::voxelize_keys_f32_portable(a, points, n, t_.data(), result_.kept.data(), keys);
  result_.kept.resize(kept);
  const float* tx = t_.data();
  const float* ty = tx + n;
  const float* tz = ty + n;
  for (std::size_t s = 0; s < ns; ++s) {
    VoxelScale& vs = result_.scales[s];
    const GridExtent& e = vs.extent;
    const std::size_t words = static_cast<std::size_t>((e.volume() + 63) / 64);
    std::vector<std::uint64_t>& bits = bitmaps_[s];
    if (bits.size() != words) bits.assign(words, 0);  // only when prepare() was skipped
    if (ranks_.size() < words) ranks_.resize(words);
    const std::uint32_t* key = keys[s];
    // A scan's consecutive points mostly share a voxel: skipping repeats breaks the chain of
    // read-modify-writes to one word (and, below, rewrites of one voxel's coordinates).
    for (std::size_t j = 0; j < kept; ++j)
      if (j == 0 || key[j] != key[j - 1]) bits[key[j] >> 6] |= std::uint64_t{1} << (key[j] & 63);
    vs.point_voxel.resize(kept);
    std::uint32_t total = 0;
#if defined(HENAV_SSC_X86_KERNELS)
    if (avx512_) {
      total = detail::bitmap_ranks_popcnt(bits.data(), words, ranks_.data());
      detail::bitmap_rows_popcnt(key, kept, bits.data(), ranks_.data(), vs.point_voxel.data());
    } else
#endif
    {
      for (std::size_t w = 0; w < words; ++w) {
        ranks_[w] = total;
        total += static_cast<std::uint32_t>(__builtin_popcountll(bits[w]));
      }
      for (std::size_t j = 0; j < kept; ++j) {
        const std::uint64_t below = bits[key[j] >> 6] & ((std::uint64_t{1} << (key[j] & 63)) - 1);
        vs.point_voxel[j] = static_cast<std::int32_t>(ranks_[key[j] >> 6] + static_cast<std::uint32_t>(__builtin_popcountll(below)));
      }
    }
    vs.voxels.resize(total);
    const float* g = a.scale[s].g;
    for (std::size_t j = 0; j < kept; ++j) {
      if (j > 0 && key[j] == key[j - 1]) continue;
      const auto i = static_cast<std::size_t>(result_.kept[j]);
      vs.voxels[static_cast<std::size_t>(vs.point_voxel[j])] =
          Coord{0, static_cast<std::int32_t>(tx[i] * g[0]), static_cast<std::int32_t>(ty[i] * g[1]),
                static_cast<std::int32_t>(tz[i] * g[2])};
    }
    for (std::size_t j = 0; j < kept; ++j)  // leave the bitmap clean for the next frame
      if (j == 0 || (key[j] >> 6) != (key[j - 1] >> 6)) bits[key[j] >> 6] = 0;
  }
}

}  // namespace henav::ssc

namespace henav::ssc::detail {

// One point at a time, the same tests as the AVX-512 kernel.
std::size_t voxelize_keys_f32_portable(const VoxelizeKeyArgs& a, const float* points, std::size_t n, float* t,
                                       std::int32_t* kept, std::uint32_t* const* keys) noexcept {
  float* tx = t;
  float* ty = t + n;
  float* tz = t + 2 * n;
  std::size_t w = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = points + 4 * i;
    tx[i] = (p[0] - a.lim_min[0]) / a.span[0];
    ty[i] = (p[1] - a.lim_min[1]) / a.span[1];
    tz[i] = (p[2] - a.lim_min[2]) / a.span[2];
    if (!(p[0] > a.lo[0] && p[0] < a.hi[0] && p[1] > a.lo[1] && p[1] < a.hi[1] && p[2] > a.lo[2] && p[2] < a.hi[2]))
      continue;
    bool in = true;
    std::uint32_t k[kVoxelizeMaxFastScales];
    for (int s = 0; s < a.scales && in; ++s) {
      const VoxelizeKeyArgs::Scale& g = a.scale[s];
      const float f[3] = {tx[i] * g.g[0], ty[i] * g.g[1], tz[i] * g.g[2]};
      std::uint32_t q[3];
      for (int d = 0; d < 3; ++d) {
        q[d] = static_cast<std::uint32_t>(static_cast<std::int32_t>(f[d]));  // cropped: |f| <= ~dim
        in = in && f[d] >= 0.0f && q[d] < g.dim[d];
      }
      k[s] = (q[0] * g.dim[1] + q[1]) * g.dim[2] + q[2];
    }
    if (!in) continue;
    kept[w] = static_cast<std::int32_t>(i);
    for (int s = 0; s < a.scales; ++s) keys[s][w] = k[s];
    ++w;
  }
  return w;
}

}  // namespace henav::ssc::detail
