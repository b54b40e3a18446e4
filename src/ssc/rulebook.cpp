#include "henav/ssc/rulebook.hpp"

#include <algorithm>
#include <string>

#include "henav/core/error.hpp"

namespace henav::ssc {

Status RulebookGeometry::validate() const {
  if (kernel_size < 1 || kernel_size > 7 || kernel_size % 2 == 0)
    return Status::failure("RulebookGeometry.kernel_size must be odd in [1, 7], got " +
                           std::to_string(kernel_size));
  if (dilation < 1) return Status::failure("RulebookGeometry.dilation must be >= 1, got " + std::to_string(dilation));
  if (stride < 1) return Status::failure("RulebookGeometry.stride must be >= 1, got " + std::to_string(stride));
  if (submanifold) {
    if (stride != 1) return Status::failure("RulebookGeometry.stride must be 1 for submanifold, got " + std::to_string(stride));
    if (transposed) return Status::failure("RulebookGeometry.transposed must be false for submanifold");
    if (effective_padding() != (kernel_size / 2) * dilation)
      return Status::failure("RulebookGeometry.padding must be (kernel_size/2)*dilation for submanifold, got " +
                             std::to_string(padding));
  }
  return Status::ok();
}

namespace {

struct Offset {
  int dx, dy, dz;
  std::int64_t dkey;  // key delta, valid when the neighbour is inside the extent
};

std::vector<Offset> make_offsets(const GridExtent& e, int kernel_size, int dilation) {
  std::vector<Offset> offs;
  const int h = kernel_size / 2;
  // KRSC order: kz slowest, kx fastest.
  for (int kz = 0; kz < kernel_size; ++kz)
    for (int ky = 0; ky < kernel_size; ++ky)
      for (int kx = 0; kx < kernel_size; ++kx) {
        Offset o{(kx - h) * dilation, (ky - h) * dilation, (kz - h) * dilation, 0};
        o.dkey = (static_cast<std::int64_t>(o.dx) * e.y + o.dy) * e.z + o.dz;
        offs.push_back(o);
      }
  return offs;
}

// Fills nbr[row * m + j] with the input row found at offsets[first + j] from `row`, or -1.
template <class Find>
void search(const CoordSet& cs, const std::vector<Offset>& offs, int first, int m, Find find,
            std::vector<std::int32_t>& nbr, int threads) {
  const GridExtent& e = cs.extent();
  const std::int64_t n = cs.size();
  nbr.assign(static_cast<std::size_t>(n) * m, -1);
  (void)threads;
#if defined(HENAV_HAVE_OPENMP)
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1 && n > 4096)
#endif
  for (std::int64_t p = 0; p < n; ++p) {
    const Coord& c = cs.coord(p);
    const std::uint64_t key = cs.key(p);
    std::int32_t* dst = nbr.data() + p * m;
    for (int j = 0; j < m; ++j) {
      const Offset& o = offs[static_cast<std::size_t>(first + j)];
      const int x = c.x + o.dx, y = c.y + o.dy, z = c.z + o.dz;
      if (static_cast<unsigned>(x) >= static_cast<unsigned>(e.x) ||
          static_cast<unsigned>(y) >= static_cast<unsigned>(e.y) ||
          static_cast<unsigned>(z) >= static_cast<unsigned>(e.z))
        continue;
      dst[j] = find(static_cast<std::uint64_t>(static_cast<std::int64_t>(key) + o.dkey));
    }
  }
}

template <class F>
void with_finder(const CoordSet& cs, F&& f) {
  if (cs.key_map_kind() == KeyMapKind::OpenAddressing) {
    const detail::CoordHashTable& t = cs.open_table();
    f([&t](std::uint64_t k) { return t.find(k); });
  } else {
    const auto& m = cs.std_map();
    f([&m](std::uint64_t k) {
      const auto it = m.find(k);
      return it == m.end() ? std::int32_t{-1} : it->second;
    });
  }
}

}  // namespace

Rulebook build_rulebook(const CoordSet& cs, const RulebookGeometry& g, RulebookAlgorithm algorithm,
                        int threads) {
  if (const Status s = g.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "build_rulebook");
  if (!g.submanifold)
    throw Error(ErrorCode::Unsupported, "only submanifold rulebooks are implemented", "build_rulebook");
  threads = std::max(threads, 1);

  Rulebook rb;
  rb.kernel_size_ = g.kernel_size;
  rb.algorithm_ = algorithm;
  const std::int64_t n = cs.size();
  rb.output_rows_ = n;
  const int kv = rb.kernel_volume();
  const int centre = kv / 2;
  const std::vector<Offset> offs = make_offsets(cs.extent(), g.kernel_size, g.dilation);

  // Neighbour table: half the offsets (symmetric) or all of them (output-centric).
  const bool symmetric = algorithm == RulebookAlgorithm::SymmetricInputCentric;
  const int m = symmetric ? centre : kv;
  std::vector<std::int32_t> nbr;
  if (m > 0 && n > 0)
    with_finder(cs, [&](auto find) { search(cs, offs, 0, m, find, nbr, threads); });

  std::vector<std::int64_t> count(static_cast<std::size_t>(kv), 0);
  count[static_cast<std::size_t>(centre)] = n;
  for (std::int64_t p = 0; p < n && m > 0; ++p) {
    const std::int32_t* row = nbr.data() + p * m;
    for (int j = 0; j < m; ++j) {
      if (row[j] < 0 || j == centre) continue;
      ++count[static_cast<std::size_t>(j)];
      if (symmetric) ++count[static_cast<std::size_t>(kv - 1 - j)];
    }
  }
  rb.begin_.assign(static_cast<std::size_t>(kv) + 1, 0);
  for (int k = 0; k < kv; ++k) {
    rb.begin_[static_cast<std::size_t>(k) + 1] = rb.begin_[static_cast<std::size_t>(k)] + count[static_cast<std::size_t>(k)];
    if (k != centre) rb.max_noncentre_ = std::max(rb.max_noncentre_, count[static_cast<std::size_t>(k)]);
  }
  rb.in_.resize(static_cast<std::size_t>(rb.begin_.back()));
  rb.out_.resize(static_cast<std::size_t>(rb.begin_.back()));
  std::vector<std::int64_t> pos(rb.begin_.begin(), rb.begin_.end() - 1);
  for (std::int64_t p = 0; p < n; ++p) {
    const auto self = static_cast<std::int32_t>(p);
    const std::size_t c = static_cast<std::size_t>(pos[static_cast<std::size_t>(centre)]++);
    rb.in_[c] = self;
    rb.out_[c] = self;
  }
  for (std::int64_t p = 0; p < n && m > 0; ++p) {
    const auto self = static_cast<std::int32_t>(p);
    const std::int32_t* row = nbr.data() + p * m;
    for (int j = 0; j < m; ++j) {
      const std::int32_t q = row[j];
      if (q < 0 || j == centre) continue;
      std::size_t at = static_cast<std::size_t>(pos[static_cast<std::size_t>(j)]++);
      rb.in_[at] = q;  // input q sits at offset j from output p
      rb.out_[at] = self;
      if (symmetric) {  // so p sits at the mirrored offset from q
        at = static_cast<std::size_t>(pos[static_cast<std::size_t>(kv - 1 - j)]++);
        rb.in_[at] = self;
        rb.out_[at] = q;
      }
    }
  }
  for (int k = 0; k < kv && rb.outputs_ascending_; ++k) {
    const std::int32_t* out = rb.out_rows(k);
    for (std::int64_t i = 1; i < rb.pair_count(k); ++i)
      if (out[i] < out[i - 1]) {
        rb.outputs_ascending_ = false;
        break;
      }
  }
  return rb;
}

std::shared_ptr<const Rulebook> RulebookCache::get_or_build(const std::shared_ptr<const CoordSet>& coords,
                                                            const RulebookGeometry& g, int threads) {
  if (!coords) throw Error(ErrorCode::InvalidArgument, "coordinate set is null", "RulebookCache");
  const Key key{coords.get(), g.kernel_size, g.stride, g.dilation, g.effective_padding(), g.transposed};
  const auto it = entries_.find(key);
  if (it != entries_.end()) {
    ++hits_;
    return it->second.rulebook;
  }
  ++misses_;
  auto rb = std::make_shared<const Rulebook>(build_rulebook(*coords, g, algorithm_, threads));
  entries_.emplace(key, Entry{coords, rb});
  return rb;
}

}  // namespace henav::ssc
