#pragma once
// Arena: owns all activation and workspace memory of an inference.
//
// Page faults on the target VM cost ~13 us per 4 KiB page, so memory is requested once per
// input shape from an ArenaPlan, mapped with MADV_HUGEPAGE and touched at prepare time. After
// Arena::prepare() nothing on the per-frame path allocates: ops' run() calls write into views
// handed out by the arena, and a later prepare() with a plan that fits reuses the mapping.
//
// Buffers may be given lifetimes (first and last step that uses them); buffers whose lifetimes
// do not overlap share memory (greedy best-offset placement, largest first).
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "henav/export.hpp"
#include "henav/ssc/tensor.hpp"

namespace henav::ssc {

inline constexpr std::size_t kArenaAlignment = 64;

class HENAV_API ArenaPlan {
 public:
  using BufferId = int;

  // Request `bytes` (rounded up to 64) alive from step `first` to step `last` inclusive.
  // The default lifetime (0, INT32_MAX) never shares memory with other buffers.
  BufferId add(std::string name, std::size_t bytes, int first = 0, int last = INT32_MAX);
  BufferId add_tensor(std::string name, Layout layout, const Shape& shape, int first = 0,
                      int last = INT32_MAX) {
    return add(std::move(name), storage_bytes(layout, shape), first, last);
  }

  int size() const noexcept { return static_cast<int>(buffers_.size()); }
  const std::string& name(BufferId id) const { return buffers_.at(static_cast<std::size_t>(id)).name; }
  std::size_t bytes(BufferId id) const { return buffers_.at(static_cast<std::size_t>(id)).bytes; }

  // Assigns offsets (idempotent); returns the total bytes needed.
  std::size_t layout_offsets();
  std::size_t offset(BufferId id) const { return buffers_.at(static_cast<std::size_t>(id)).offset; }
  std::size_t total_bytes() const noexcept { return total_; }
  // Sum of all requests, i.e. the size without lifetime sharing (for reporting).
  std::size_t unshared_bytes() const noexcept;

 private:
  struct Buffer {
    std::string name;
    std::size_t bytes;
    int first, last;
    std::size_t offset;
  };
  std::vector<Buffer> buffers_;
  std::size_t total_ = 0;
  bool laid_out_ = false;
};

class HENAV_API Arena {
 public:
  Arena() = default;
  ~Arena();
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;
  Arena(Arena&& other) noexcept;
  Arena& operator=(Arena&& other) noexcept;

  // Lays the plan out and makes sure the arena holds it: maps (huge pages advised) and touches
  // the memory only if the current capacity is too small, otherwise reuses it. Throws
  // henav::Error(Internal) if the memory cannot be obtained. Not for the per-frame path.
  void prepare(ArenaPlan& plan);

  // Pointer to a buffer of the plan last passed to prepare(); 64-byte aligned.
  void* buffer(ArenaPlan::BufferId id) const;
  float* floats(ArenaPlan::BufferId id) const { return static_cast<float*>(buffer(id)); }
  // Dense tensor view over a buffer; throws henav::Error(InvalidArgument) if it does not fit.
  TensorView tensor(ArenaPlan::BufferId id, Layout layout, const Shape& shape) const;

  std::size_t capacity() const noexcept { return capacity_; }
  // How many times memory was (re)mapped; tests use it to check reuse across frames.
  int map_count() const noexcept { return map_count_; }
  bool huge_pages_advised() const noexcept { return huge_advised_; }

 private:
  void release() noexcept;

  unsigned char* base_ = nullptr;
  std::size_t capacity_ = 0;
  bool mmapped_ = false;
  bool huge_advised_ = false;
  int map_count_ = 0;
  std::vector<std::size_t> offsets_;
  std::vector<std::size_t> sizes_;
};

}  // namespace henav::ssc
