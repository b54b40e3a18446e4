#pragma once
// Internal: a 64-byte-aligned std::vector for packed weights and kernel workspaces (the kernels
// use aligned loads). Blocks of 2 MiB or more are 2 MiB aligned and advised for transparent
// huge pages before first touch: the column passes of criss-cross attention step ~400 KB per
// row, a new 4 KiB page (and TLB miss) on almost every load otherwise.
#include <cstddef>
#include <new>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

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
  static constexpr std::size_t kHuge = std::size_t{2} << 20;
  static std::size_t alignment(std::size_t n) noexcept { return n * sizeof(T) >= kHuge ? kHuge : A; }
  T* allocate(std::size_t n) {
    const std::size_t bytes = n * sizeof(T), align = alignment(n);
    void* p = ::operator new(bytes, std::align_val_t{align});
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (align == kHuge) (void)madvise(p, bytes / kHuge * kHuge, MADV_HUGEPAGE);  // advisory
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) noexcept { ::operator delete(p, std::align_val_t{alignment(n)}); }
  friend bool operator==(const AlignedAllocator&, const AlignedAllocator&) noexcept { return true; }
  friend bool operator!=(const AlignedAllocator&, const AlignedAllocator&) noexcept { return false; }
};

using AlignedFloats = std::vector<float, AlignedAllocator<float>>;

}  // namespace henav::ssc::detail
