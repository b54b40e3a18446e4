// henav::ssc::Lbscnet: the public face of the graph in graph_lbscnet.cpp.
#include <algorithm>
#include <string>

#include "graph_lbscnet_impl.hpp"
#include "henav/core/error.hpp"

namespace henav::ssc {

Lbscnet Lbscnet::load(const std::string& path, const LbscnetOptions& options) {
  const WeightFile file = WeightFile::open(path, options.read);
  return from_weights(file, options);
}

Lbscnet Lbscnet::from_weights(const WeightFile& weights, const LbscnetOptions& options) {
  Lbscnet net;
  net.g_ = std::make_unique<detail::LbscnetGraph>(weights, options);  // all-or-nothing
  return net;
}

Lbscnet::Lbscnet(Lbscnet&&) noexcept = default;
Lbscnet& Lbscnet::operator=(Lbscnet&&) noexcept = default;
Lbscnet::~Lbscnet() = default;

const LbscnetConfig& Lbscnet::config() const noexcept { return g_->cfg; }
const GridGeometry& Lbscnet::geometry() const noexcept { return g_->geo; }
const LbscnetOptions& Lbscnet::options() const noexcept { return g_->opt; }

void Lbscnet::set_context(const Context& context) {
  LbscnetOptions o = g_->opt;
  o.context = context;
  if (const Status s = o.validate(); !s) throw Error(ErrorCode::InvalidArgument, "LbscnetOptions: " + s.message(), "Lbscnet::set_context");
  g_->opt = o;
  g_->prepare_dense();
}

void Lbscnet::run_points(const float* points, std::size_t n, int stride) { g_->run(points, n, stride, nullptr); }

void Lbscnet::run_points(const float* points, std::size_t n, int stride, const std::uint8_t* occupancy) {
  if (occupancy == nullptr) throw Error(ErrorCode::InvalidArgument, "occupancy is null", "Lbscnet::run_points");
  g_->run(points, n, stride, occupancy);
}

void Lbscnet::run_voxels(const std::uint8_t* occupancy) { g_->run_voxels(occupancy); }

const std::uint8_t* Lbscnet::labels() const noexcept { return g_->opt.labels ? g_->labels.data() : nullptr; }
const float* Lbscnet::occupancy_probability() const noexcept {
  return g_->opt.occupancy ? g_->occ_prob.data() : nullptr;
}
const std::uint8_t* Lbscnet::input_occupancy() const noexcept { return g_->occ_in.data(); }
std::size_t Lbscnet::kept_points() const noexcept { return g_->kept; }
std::size_t Lbscnet::active_voxels() const noexcept { return g_->active; }
const LbscnetTimings& Lbscnet::timings() const noexcept { return g_->timings; }
std::size_t Lbscnet::arena_bytes() const noexcept { return g_->arena.capacity(); }
std::int64_t Lbscnet::dense_macs() const noexcept { return g_->macs; }
const std::vector<LbscnetStage>& Lbscnet::stages() const noexcept { return g_->stages; }
const std::vector<Lbscnet::OpTiming>& Lbscnet::op_timings() const noexcept { return g_->prof; }

const LbscnetStage* Lbscnet::stage(std::string_view name) const noexcept {
  for (const LbscnetStage& s : g_->stages)
    if (s.name == name) return &s;
  return nullptr;
}

void Lbscnet::occupied_voxels(std::vector<PredictedVoxel>& out, bool exclude_input_occupied) const {
  if (!g_->opt.labels) throw Error(ErrorCode::InvalidArgument, "needs LbscnetOptions::labels", "Lbscnet::occupied_voxels");
  out.clear();
  const GridGeometry& g = g_->geo;
  const std::uint8_t* lab = g_->labels.data();
  const std::uint8_t* in = g_->occ_in.data();
  for (int x = 0; x < g.dims[0]; ++x)
    for (int y = 0; y < g.dims[1]; ++y)
      for (int z = 0; z < g.dims[2]; ++z) {
        const std::size_t i = g.index(x, y, z);
        if (lab[i] == 0 || (exclude_input_occupied && in[i])) continue;
        out.push_back(PredictedVoxel{g.centre(x, y, z), x, y, z, lab[i]});
      }
}

void Lbscnet::occupied_centres(std::vector<std::array<float, 3>>& out, bool exclude_input_occupied) const {
  if (!g_->opt.labels) throw Error(ErrorCode::InvalidArgument, "needs LbscnetOptions::labels", "Lbscnet::occupied_centres");
  out.clear();
  const GridGeometry& g = g_->geo;
  const std::uint8_t* lab = g_->labels.data();
  const std::uint8_t* in = g_->occ_in.data();
  for (int x = 0; x < g.dims[0]; ++x)
    for (int y = 0; y < g.dims[1]; ++y)
      for (int z = 0; z < g.dims[2]; ++z) {
        const std::size_t i = g.index(x, y, z);
        if (lab[i] != 0 && !(exclude_input_occupied && in[i])) out.push_back(g.centre(x, y, z));
      }
}

void dilate_occupancy(const std::uint8_t* grid, const GridGeometry& g, int radius, int min_z,
                      std::vector<std::uint8_t>& out, std::vector<std::uint8_t>& scratch) {
  const std::size_t n = g.voxel_count();
  if (radius < 0) {
    out.assign(n, 1);
    return;
  }
  // Separable, in the [x][y][z] layout (z fastest): z within each (x, y) line (into out), then y
  // over whole z rows (into scratch), then x over whole (y, z) planes (into out); the last two are
  // OR-ings of contiguous bytes.
  const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
  const std::size_t row = static_cast<std::size_t>(nz), plane = static_cast<std::size_t>(ny) * row;
  out.assign(n, 0);
  for (std::size_t line = 0; line < static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny); ++line) {
    const std::uint8_t* in = grid + line * row;
    std::uint8_t* o = out.data() + line * row;
    for (int z = std::max(min_z, 0); z < nz; ++z)
      if (in[z] != 0)
        for (int k = std::max(z - radius, 0); k <= std::min(z + radius, nz - 1); ++k) o[k] = 1;
  }
  scratch.assign(n, 0);
  for (int x = 0; x < nx; ++x)
    for (int y = 0; y < ny; ++y) {
      std::uint8_t* o = scratch.data() + static_cast<std::size_t>(x) * plane + static_cast<std::size_t>(y) * row;
      for (int j = std::max(y - radius, 0); j <= std::min(y + radius, ny - 1); ++j) {
        const std::uint8_t* in = out.data() + static_cast<std::size_t>(x) * plane + static_cast<std::size_t>(j) * row;
        for (std::size_t z = 0; z < row; ++z) o[z] |= in[z];
      }
    }
  std::fill(out.begin(), out.end(), std::uint8_t{0});
  for (int x = 0; x < nx; ++x) {
    std::uint8_t* o = out.data() + static_cast<std::size_t>(x) * plane;
    for (int i = std::max(x - radius, 0); i <= std::min(x + radius, nx - 1); ++i) {
      const std::uint8_t* in = scratch.data() + static_cast<std::size_t>(i) * plane;
      for (std::size_t k = 0; k < plane; ++k) o[k] |= in[k];
    }
  }
}

}  // namespace henav::ssc
