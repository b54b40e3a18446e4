#pragma once
// Rulebooks (conventions.md §7): per kernel offset, the (input row, output row) pairs of a sparse
// convolution, stored CSR-style, plus a cache keyed by (coordinate set, kernel size, stride,
// dilation, padding, transposed) that lives in a per-inference object owned by the caller.
//
// Kernel offsets are numbered in spconv's KRSC order: k = (kz*K + ky)*K + kx, kernel axes in
// tensor order (z, y, x), with kz, ky, kx in [0, K). Offset k pairs input i with output j when
// coord_i = coord_j + (kk - K/2)*dilation per axis (cross-correlation, as PyTorch conv3d and
// spconv, lbscnet-spec.md §10). The centre offset (K^3-1)/2 is the identity for submanifold.
#include <cstdint>
#include <map>
#include <memory>
#include <tuple>
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/sparse_tensor.hpp"

namespace henav::ssc {

struct HENAV_API RulebookGeometry {
  int kernel_size = 3;  // odd, 1..7
  int stride = 1;       // submanifold: must be 1
  int dilation = 1;     // >= 1
  int padding = -1;     // -1 = "same" = (kernel_size/2)*dilation, the only submanifold value
  bool transposed = false;
  bool submanifold = true;  // only submanifold rulebooks are implemented (LBSCNet uses no others)

  int effective_padding() const noexcept { return padding < 0 ? (kernel_size / 2) * dilation : padding; }
  Status validate() const;  // names the bad field
};

enum class RulebookAlgorithm : std::uint8_t {
  // spconv: walk the first half of the offsets from every input site and record each hit for
  // the offset and its point-symmetric partner; the centre is the identity. Half the lookups.
  SymmetricInputCentric = 0,
  // MinkowskiEngine kernel map: for every output site and every offset look the input up.
  OutputCentric = 1,
};

class HENAV_API Rulebook {
 public:
  int kernel_size() const noexcept { return kernel_size_; }
  int kernel_volume() const noexcept { return kernel_size_ * kernel_size_ * kernel_size_; }
  int centre() const noexcept { return kernel_volume() / 2; }
  std::int64_t output_rows() const noexcept { return output_rows_; }

  std::int64_t pair_count(int k) const noexcept {
    return begin_[static_cast<std::size_t>(k) + 1] - begin_[static_cast<std::size_t>(k)];
  }
  // Pairs of offset k: in_rows(k)[p] feeds out_rows(k)[p], p < pair_count(k). For submanifold
  // the centre holds the identity pairs 0..N-1 and, per offset, every output row occurs once.
  const std::int32_t* in_rows(int k) const noexcept { return in_.data() + begin_[static_cast<std::size_t>(k)]; }
  const std::int32_t* out_rows(int k) const noexcept { return out_.data() + begin_[static_cast<std::size_t>(k)]; }
  std::int64_t total_pairs() const noexcept { return begin_.empty() ? 0 : begin_.back(); }
  // Largest pair count over the non-centre offsets (sizes the gather buffers).
  std::int64_t max_noncentre_pairs() const noexcept { return max_noncentre_; }
  RulebookAlgorithm algorithm() const noexcept { return algorithm_; }
  // Whether every offset's output rows are ascending (true when the coordinate set's rows are in
  // key order, as LBSCNet's are): kernels may then split the outputs by row range.
  bool outputs_ascending() const noexcept { return outputs_ascending_; }

 private:
  friend HENAV_API Rulebook build_rulebook(const CoordSet&, const RulebookGeometry&,
                                           RulebookAlgorithm, int);
  int kernel_size_ = 1;
  std::int64_t output_rows_ = 0;
  std::int64_t max_noncentre_ = 0;
  RulebookAlgorithm algorithm_ = RulebookAlgorithm::SymmetricInputCentric;
  bool outputs_ascending_ = true;
  std::vector<std::int64_t> begin_;  // kernel_volume + 1
  std::vector<std::int32_t> in_, out_;
};

// Builds a submanifold rulebook. `threads` >= 1 parallelises the neighbour search over rows (the
// result does not depend on it). Throws henav::Error(InvalidArgument) naming the bad geometry
// field, or Error(Unsupported) for non-submanifold geometries.
HENAV_API Rulebook build_rulebook(const CoordSet& coords, const RulebookGeometry& geometry,
                                  RulebookAlgorithm algorithm = RulebookAlgorithm::SymmetricInputCentric,
                                  int threads = 1);

// Cache of rulebooks for one inference (spconv's indice_key reuse, MinkowskiEngine's kernel-map
// cache). Owned by the caller's per-inference state, never global; not thread-safe. Holding the
// coordinate set's shared_ptr keeps its address from being reused while the entry lives.
class HENAV_API RulebookCache {
 public:
  explicit RulebookCache(RulebookAlgorithm algorithm = RulebookAlgorithm::SymmetricInputCentric)
      : algorithm_(algorithm) {}

  std::shared_ptr<const Rulebook> get_or_build(const std::shared_ptr<const CoordSet>& coords,
                                               const RulebookGeometry& geometry, int threads = 1);
  void clear() noexcept { entries_.clear(); }
  std::size_t size() const noexcept { return entries_.size(); }
  std::uint64_t hits() const noexcept { return hits_; }
  std::uint64_t misses() const noexcept { return misses_; }
  RulebookAlgorithm algorithm() const noexcept { return algorithm_; }

 private:
  using Key = std::tuple<const CoordSet*, int, int, int, int, bool>;
  struct Entry {
    std::shared_ptr<const CoordSet> coords;
    std::shared_ptr<const Rulebook> rulebook;
  };
  RulebookAlgorithm algorithm_;
  std::map<Key, Entry> entries_;
  std::uint64_t hits_ = 0, misses_ = 0;
};

}  // namespace henav::ssc
