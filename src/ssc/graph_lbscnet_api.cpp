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
                      std::vector<std::uint8_t>& out) {
  const std::size_t n = g.voxel_count();
  if (radius < 0) {
    out.assign(n, 1);
    return;
  }
  out.assign(n, 0);
  for (int x = 0; x < g.dims[0]; ++x)
    for (int y = 0; y < g.dims[1]; ++y)
      for (int z = std::max(min_z, 0); z < g.dims[2]; ++z)
        out[g.index(x, y, z)] = grid[g.index(x, y, z)] != 0 ? 1 : 0;
  // Separable: a 1-D running-window "any" along each axis in turn.
  std::vector<std::uint8_t> line, hit;
  for (int axis = 0; axis < 3; ++axis) {
    const int len = g.dims[axis];
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    line.resize(static_cast<std::size_t>(len));
    hit.resize(static_cast<std::size_t>(len));
    for (int u = 0; u < g.dims[a1]; ++u)
      for (int v = 0; v < g.dims[a2]; ++v) {
        std::array<int, 3> c{};
        c[a1] = u;
        c[a2] = v;
        for (int k = 0; k < len; ++k) {
          c[axis] = k;
          line[static_cast<std::size_t>(k)] = out[g.index(c[0], c[1], c[2])];
        }
        int count = 0;  // set voxels in [k - radius, k + radius]
        for (int k = 0; k < std::min(radius, len); ++k) count += line[static_cast<std::size_t>(k)];
        for (int k = 0; k < len; ++k) {
          if (k + radius < len) count += line[static_cast<std::size_t>(k + radius)];
          if (k - radius - 1 >= 0) count -= line[static_cast<std::size_t>(k - radius - 1)];
          hit[static_cast<std::size_t>(k)] = count > 0 ? 1 : 0;
        }
        for (int k = 0; k < len; ++k) {
          c[axis] = k;
          out[g.index(c[0], c[1], c[2])] = hit[static_cast<std::size_t>(k)];
        }
      }
  }
}

}  // namespace henav::ssc
