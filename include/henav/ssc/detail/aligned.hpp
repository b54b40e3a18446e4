#pragma once
// Internal: a 64-byte-aligned std::vector for packed weights (the kernels use aligned loads).
#include <cstddef>
#include <new>
#include <vector>

namespace henav::ssc::detail {

template <class T, std::size_t A = 64>
struct AlignedAllocator {
  using value_type = T;
  AlignedAllocator() noexcept = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U, A>&) noexcept {}
  template <class U>
  struct rebind {
    using other = AlignedAllocator<U, A>;
  };
  T* allocate(std::size_t n) {
    return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t{A}));
  }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p, std::align_val_t{A}); }
  friend bool operator==(const AlignedAllocator&, const AlignedAllocator&) noexcept { return true; }
  friend bool operator!=(const AlignedAllocator&, const AlignedAllocator&) noexcept { return false; }
};

using AlignedFloats = std::vector<float, AlignedAllocator<float>>;

}  // namespace henav::ssc::detail
