#include "henav/ssc/sparse_tensor.hpp"

#include <limits>
#include <string>

#include "henav/core/error.hpp"

namespace henav::ssc {
namespace {

std::string coord_str(const Coord& c) {
  return "(b=" + std::to_string(c.b) + ", x=" + std::to_string(c.x) + ", y=" + std::to_string(c.y) +
         ", z=" + std::to_string(c.z) + ")";
}

void check_extent(const GridExtent& e) {
  if (e.batch < 1 || e.x < 1 || e.y < 1 || e.z < 1)
    throw Error(ErrorCode::InvalidArgument,
                "grid extent must be positive on every axis, got batch=" + std::to_string(e.batch) +
                    " x=" + std::to_string(e.x) + " y=" + std::to_string(e.y) + " z=" + std::to_string(e.z),
                "GridExtent");
  // Each factor is < 2^31, so check the running product against 2^62 step by step.
  const long double v = static_cast<long double>(e.batch) * e.x * e.y * e.z;
  if (v >= static_cast<long double>(std::uint64_t{1} << 62))
    throw Error(ErrorCode::InvalidArgument, "grid volume does not fit a 62-bit key", "GridExtent");
}

}  // namespace

std::shared_ptr<const CoordSet> CoordSet::create(const GridExtent& extent, std::vector<Coord> coords,
                                                 KeyMapKind kind) {
  check_extent(extent);
  if (coords.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw Error(ErrorCode::InvalidArgument, "too many coordinates for int32 rows", "CoordSet");
  std::shared_ptr<CoordSet> set(new CoordSet());
  set->extent_ = extent;
  set->kind_ = kind;
  set->keys_.resize(coords.size());
  if (kind == KeyMapKind::OpenAddressing)
    set->table_.reset(coords.size());
  else
    set->map_.reserve(coords.size());
  for (std::size_t i = 0; i < coords.size(); ++i) {
    const Coord& c = coords[i];
    if (!extent.contains(c))
      throw Error(ErrorCode::OutOfBounds,
                  "coordinate " + coord_str(c) + " of row " + std::to_string(i) + " lies outside the grid " +
                      std::to_string(extent.batch) + "x" + std::to_string(extent.x) + "x" +
                      std::to_string(extent.y) + "x" + std::to_string(extent.z),
                  "CoordSet");
    const std::uint64_t k = extent.key(c);
    set->keys_[i] = k;
    const auto row = static_cast<std::int32_t>(i);
    const bool fresh = kind == KeyMapKind::OpenAddressing ? set->table_.insert(k, row)
                                                          : set->map_.emplace(k, row).second;
    if (!fresh)
      throw Error(ErrorCode::InvalidInput,
                  "duplicate coordinate " + coord_str(c) + " at row " + std::to_string(i) +
                      " (first at row " + std::to_string(set->find_key(k)) + ")",
                  "CoordSet");
  }
  set->coords_ = std::move(coords);
  return set;
}

SparseTensor::SparseTensor(std::shared_ptr<const CoordSet> coords, int channels)
    : coords_(std::move(coords)), channels_(channels) {
  if (!coords_) throw Error(ErrorCode::InvalidArgument, "coordinate set is null", "SparseTensor");
  if (channels < 1)
    throw Error(ErrorCode::InvalidArgument, "channels must be >= 1, got " + std::to_string(channels),
                "SparseTensor");
  features_.assign(static_cast<std::size_t>(coords_->size()) * static_cast<std::size_t>(channels), 0.0f);
}

std::vector<float> SparseTensor::to_dense_bcxyz() const {
  if (!coords_) return {};
  const GridExtent& e = coords_->extent();
  const std::size_t spatial = static_cast<std::size_t>(e.x) * e.y * e.z;
  std::vector<float> dense(spatial * static_cast<std::size_t>(e.batch) * channels_, 0.0f);
  for (std::int64_t r = 0; r < rows(); ++r) {
    const Coord& c = coords_->coord(r);
    const std::size_t s = (static_cast<std::size_t>(c.x) * e.y + c.y) * e.z + c.z;
    for (int ch = 0; ch < channels_; ++ch)
      dense[(static_cast<std::size_t>(c.b) * channels_ + ch) * spatial + s] = row(r)[ch];
  }
  return dense;
}

}  // namespace henav::ssc
