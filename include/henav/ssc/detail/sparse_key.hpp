#pragma once
// Exact coordinate keys and the owned open-addressing key -> row table. Internal: no stability
// promise. The key is the exact linearised coordinate ((b*X + x)*Y + y)*Z + z after a range
// check, so two different voxels can never share a key (TorchSparse's folded hash can).
#include <cstdint>
#include <vector>

namespace henav::ssc::detail {

inline constexpr std::uint64_t kEmptyKey = ~std::uint64_t{0};  // never a valid key (< 2^62)

// Linear probing, power-of-two capacity, load factor <= 0.5. The multiplicative hash only picks
// the first bucket; a lookup always compares the full exact key.
class CoordHashTable {
 public:
  void reset(std::size_t expected) {
    std::size_t cap = 16;
    while (cap < 2 * expected) cap <<= 1;
    keys_.assign(cap, kEmptyKey);
    rows_.assign(cap, -1);
    mask_ = cap - 1;
    shift_ = 64;
    for (std::size_t c = cap; c > 1; c >>= 1) --shift_;
  }
  // Returns false if the key is already present (the caller decides whether that is an error).
  bool insert(std::uint64_t key, std::int32_t row) {
    std::size_t s = slot(key);
    while (keys_[s] != kEmptyKey) {
      if (keys_[s] == key) return false;
      s = (s + 1) & mask_;
    }
    keys_[s] = key;
    rows_[s] = row;
    return true;
  }
  std::int32_t find(std::uint64_t key) const noexcept {
    std::size_t s = slot(key);
    for (;;) {
      const std::uint64_t k = keys_[s];
      if (k == key) return rows_[s];
      if (k == kEmptyKey) return -1;
      s = (s + 1) & mask_;
    }
  }
  std::size_t capacity() const noexcept { return keys_.size(); }

 private:
  std::size_t slot(std::uint64_t key) const noexcept {
    return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_) & mask_;
  }
  std::vector<std::uint64_t> keys_;
  std::vector<std::int32_t> rows_;
  std::size_t mask_ = 0;
  int shift_ = 64;
};

}  // namespace henav::ssc::detail
