#pragma once
// Sparse tensors of henav::ssc: an immutable coordinate set (shared by every layer that keeps the
// active sites, so rulebooks can be cached against it) plus row-major features [N, C] float32.
//
// Coordinates are (b, x, y, z) int32 with x forward, y left, z up (lbscnet-spec.md §1.1). The
// spconv tensor order (b, z, y, x) only matters for kernel-offset numbering, see rulebook.hpp.
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include "henav/export.hpp"
#include "henav/ssc/detail/sparse_key.hpp"

namespace henav::ssc {

struct Coord {
  std::int32_t b = 0, x = 0, y = 0, z = 0;
  friend bool operator==(const Coord& l, const Coord& r) noexcept {
    return l.b == r.b && l.x == r.x && l.y == r.y && l.z == r.z;
  }
  friend bool operator!=(const Coord& l, const Coord& r) noexcept { return !(l == r); }
};

// Grid extent: valid coordinates are 0 <= b < batch, 0 <= x < x_size, and so on.
struct GridExtent {
  std::int32_t batch = 1;
  std::int32_t x = 0, y = 0, z = 0;

  bool contains(const Coord& c) const noexcept {
    return c.b >= 0 && c.b < batch && c.x >= 0 && c.x < x && c.y >= 0 && c.y < y && c.z >= 0 &&
           c.z < z;
  }
  std::uint64_t volume() const noexcept {  // voxels over all batches
    return static_cast<std::uint64_t>(batch) * static_cast<std::uint64_t>(x) *
           static_cast<std::uint64_t>(y) * static_cast<std::uint64_t>(z);
  }
  // Exact linear key; only meaningful when contains(c).
  std::uint64_t key(const Coord& c) const noexcept {
    return ((static_cast<std::uint64_t>(c.b) * static_cast<std::uint64_t>(x) +
             static_cast<std::uint64_t>(c.x)) *
                static_cast<std::uint64_t>(y) +
            static_cast<std::uint64_t>(c.y)) *
               static_cast<std::uint64_t>(z) +
           static_cast<std::uint64_t>(c.z);
  }
  Coord unkey(std::uint64_t k) const noexcept {
    Coord c;
    c.z = static_cast<std::int32_t>(k % static_cast<std::uint64_t>(z));
    k /= static_cast<std::uint64_t>(z);
    c.y = static_cast<std::int32_t>(k % static_cast<std::uint64_t>(y));
    k /= static_cast<std::uint64_t>(y);
    c.x = static_cast<std::int32_t>(k % static_cast<std::uint64_t>(x));
    c.b = static_cast<std::int32_t>(k / static_cast<std::uint64_t>(x));
    return c;
  }
};

// Which key -> row map a CoordSet owns. Both are keyed by the exact key.
enum class KeyMapKind : std::uint8_t {
  StdUnorderedMap = 0,  // std::unordered_map<uint64_t, int32_t>
  OpenAddressing = 1,   // owned linear-probing table (default: faster, see docs/ssc/sparse.md)
};

// An immutable set of unique active coordinates in a fixed row order. Shared via shared_ptr so
// that layers that keep the active set (submanifold convs, BN, activations) reuse it, and so a
// RulebookCache can hold it alive (its address then identifies the set without reuse hazards).
class HENAV_API CoordSet {
 public:
  // Throws henav::Error(InvalidArgument) if the extent is empty or too large for 62-bit keys,
  // or if there are more than INT32_MAX rows; henav::Error(OutOfBounds) naming the row if a
  // coordinate lies outside the extent; henav::Error(InvalidInput) on a duplicate coordinate.
  static std::shared_ptr<const CoordSet> create(const GridExtent& extent, std::vector<Coord> coords,
                                                KeyMapKind kind = KeyMapKind::OpenAddressing);

  const GridExtent& extent() const noexcept { return extent_; }
  std::int64_t size() const noexcept { return static_cast<std::int64_t>(coords_.size()); }
  const std::vector<Coord>& coords() const noexcept { return coords_; }
  const Coord& coord(std::int64_t row) const noexcept { return coords_[static_cast<std::size_t>(row)]; }
  std::uint64_t key(std::int64_t row) const noexcept { return keys_[static_cast<std::size_t>(row)]; }
  KeyMapKind key_map_kind() const noexcept { return kind_; }

  // Row of an exact key, or -1.
  std::int32_t find_key(std::uint64_t key) const noexcept {
    if (kind_ == KeyMapKind::OpenAddressing) return table_.find(key);
    const auto it = map_.find(key);
    return it == map_.end() ? -1 : it->second;
  }
  // Row of a coordinate, or -1 (also for coordinates outside the extent).
  std::int32_t find(const Coord& c) const noexcept {
    return extent_.contains(c) ? find_key(extent_.key(c)) : -1;
  }

  // Internal: the two maps, for kernels that want to avoid the per-lookup branch.
  const detail::CoordHashTable& open_table() const noexcept { return table_; }
  const std::unordered_map<std::uint64_t, std::int32_t>& std_map() const noexcept { return map_; }

 private:
  CoordSet() = default;
  GridExtent extent_;
  KeyMapKind kind_ = KeyMapKind::OpenAddressing;
  std::vector<Coord> coords_;
  std::vector<std::uint64_t> keys_;
  detail::CoordHashTable table_;
  std::unordered_map<std::uint64_t, std::int32_t> map_;
};

// Coordinates plus features [N, C] row-major float32. Copies share the coordinate set.
class HENAV_API SparseTensor {
 public:
  SparseTensor() = default;
  // Features are zero-initialised. Throws henav::Error(InvalidArgument) if coords is null or
  // channels < 1.
  SparseTensor(std::shared_ptr<const CoordSet> coords, int channels);

  // Same coordinates, new channel count (what a submanifold conv outputs).
  SparseTensor with_channels(int channels) const { return SparseTensor(coords_, channels); }

  const std::shared_ptr<const CoordSet>& coord_set() const noexcept { return coords_; }
  std::int64_t rows() const noexcept { return coords_ ? coords_->size() : 0; }
  int channels() const noexcept { return channels_; }
  float* features() noexcept { return features_.data(); }
  const float* features() const noexcept { return features_.data(); }
  float* row(std::int64_t r) noexcept { return features_.data() + r * channels_; }
  const float* row(std::int64_t r) const noexcept { return features_.data() + r * channels_; }

  // Dense copy in NCDHW-like layout [B, C, X, Y, Z] (x slowest spatial axis, z fastest), zeros
  // where inactive. For tests and debugging; allocates.
  std::vector<float> to_dense_bcxyz() const;

 private:
  std::shared_ptr<const CoordSet> coords_;
  int channels_ = 0;
  std::vector<float> features_;
};

}  // namespace henav::ssc
