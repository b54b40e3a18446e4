#include "henav/ssc/arena.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <sstream>

#include "henav/core/error.hpp"

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace henav::ssc {

namespace {
constexpr std::size_t kHugePage = std::size_t{2} << 20;
std::size_t round_up(std::size_t v, std::size_t a) { return (v + a - 1) / a * a; }
}  // namespace

ArenaPlan::BufferId ArenaPlan::add(std::string name, std::size_t bytes, int first, int last) {
  if (first > last) {
    throw Error(ErrorCode::InvalidArgument,
                "buffer '" + name + "': lifetime first step is after the last step", "ArenaPlan");
  }
  buffers_.push_back({std::move(name), round_up(std::max<std::size_t>(bytes, 1), kArenaAlignment),
                      first, last, 0});
  laid_out_ = false;
  return static_cast<BufferId>(buffers_.size() - 1);
}

std::size_t ArenaPlan::unshared_bytes() const noexcept {
  std::size_t s = 0;
  for (const auto& b : buffers_) s += b.bytes;
  return s;
}

std::size_t ArenaPlan::layout_offsets() {
  if (laid_out_) return total_;
  // Largest first; each buffer goes to the lowest offset that does not collide with a placed
  // buffer whose lifetime overlaps. Good enough for a feed-forward net's few dozen buffers.
  std::vector<std::size_t> order(buffers_.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return buffers_[a].bytes > buffers_[b].bytes;
  });
  std::vector<std::size_t> placed;
  total_ = 0;
  for (std::size_t i : order) {
    Buffer& b = buffers_[i];
    std::vector<std::pair<std::size_t, std::size_t>> busy;  // [begin, end) of live conflicts
    for (std::size_t j : placed) {
      const Buffer& o = buffers_[j];
      if (o.first <= b.last && b.first <= o.last) busy.emplace_back(o.offset, o.offset + o.bytes);
    }
    std::sort(busy.begin(), busy.end());
    std::size_t off = 0;
    for (const auto& [lo, hi] : busy) {
      if (off + b.bytes <= lo) break;
      off = std::max(off, hi);
    }
    b.offset = off;
    total_ = std::max(total_, off + b.bytes);
    placed.push_back(i);
  }
  laid_out_ = true;
  return total_;
}

Arena::~Arena() { release(); }

Arena::Arena(Arena&& o) noexcept { *this = std::move(o); }

Arena& Arena::operator=(Arena&& o) noexcept {
  if (this != &o) {
    release();
    base_ = o.base_;
    capacity_ = o.capacity_;
    mmapped_ = o.mmapped_;
    huge_advised_ = o.huge_advised_;
    map_count_ = o.map_count_;
    offsets_ = std::move(o.offsets_);
    sizes_ = std::move(o.sizes_);
    o.base_ = nullptr;
    o.capacity_ = 0;
  }
  return *this;
}

void Arena::release() noexcept {
  if (base_ == nullptr) return;
#if defined(__linux__)
  if (mmapped_) munmap(base_, capacity_);
  else
#endif
    std::free(base_);
  base_ = nullptr;
  capacity_ = 0;
}

void Arena::prepare(ArenaPlan& plan) {
  const std::size_t need = plan.layout_offsets();
  if (need > capacity_) {
    release();
    const std::size_t cap = round_up(std::max<std::size_t>(need, 1), kHugePage);
    void* p = nullptr;
    mmapped_ = false;
    huge_advised_ = false;
#if defined(__linux__)
    p = mmap(nullptr, cap, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) p = nullptr;
    if (p != nullptr) {
      mmapped_ = true;
#if defined(MADV_HUGEPAGE)
      huge_advised_ = madvise(p, cap, MADV_HUGEPAGE) == 0;  // advisory: failure is harmless
#endif
    }
#endif
    if (p == nullptr) p = std::aligned_alloc(kHugePage, cap);
    if (p == nullptr) {
      throw Error(ErrorCode::Internal, "could not obtain " + std::to_string(cap) + " bytes",
                  "Arena::prepare");
    }
    base_ = static_cast<unsigned char*>(p);
    capacity_ = cap;
    ++map_count_;
    // First touch here, not in the first frame: faults cost ~13 us per 4 KiB page on the VM.
    std::memset(base_, 0, capacity_);
  }
  offsets_.resize(static_cast<std::size_t>(plan.size()));
  sizes_.resize(offsets_.size());
  for (int i = 0; i < plan.size(); ++i) {
    offsets_[static_cast<std::size_t>(i)] = plan.offset(i);
    sizes_[static_cast<std::size_t>(i)] = plan.bytes(i);
  }
}

void* Arena::buffer(ArenaPlan::BufferId id) const {
  if (id < 0 || static_cast<std::size_t>(id) >= offsets_.size()) {
    throw Error(ErrorCode::InvalidArgument, "unknown buffer id " + std::to_string(id),
                "Arena::buffer");
  }
  return base_ + offsets_[static_cast<std::size_t>(id)];
}

TensorView Arena::tensor(ArenaPlan::BufferId id, Layout layout, const Shape& shape) const {
  void* p = buffer(id);
  const std::size_t need = storage_bytes(layout, shape);
  if (need > sizes_[static_cast<std::size_t>(id)]) {
    std::ostringstream os;
    os << "buffer " << id << " holds " << sizes_[static_cast<std::size_t>(id)]
       << " bytes, a " << to_string(layout) << " tensor of shape " << to_string(shape)
       << " needs " << need;
    throw Error(ErrorCode::InvalidArgument, os.str(), "Arena::tensor");
  }
  return TensorView(static_cast<float*>(p), layout, shape);
}

}  // namespace henav::ssc
