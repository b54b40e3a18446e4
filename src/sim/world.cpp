#include "henav/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include <Eigen/Geometry>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_request.h>
#include <fcl/narrowphase/collision_result.h>

#include "henav/core/error.hpp"
#include "primitive_math.hpp"
#include "world_index.hpp"

namespace henav::sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;
constexpr double kGridCell = 1.0;  // metres; a few primitives per cell in the default worlds

bool clip_range(double o, double d, double lo, double hi, double& t0, double& t1) {
  if (d == 0.0) return o >= lo && o <= hi;
  double a = (lo - o) / d;
  double b = (hi - o) / d;
  if (a > b) std::swap(a, b);
  t0 = std::max(t0, a);
  t1 = std::min(t1, b);
  return t0 <= t1;
}

void add_fcl_pieces(const Primitive& p, int index, const detail::PrimCache& pc, int ring_segments,
                    std::vector<detail::FclPiece>& out) {
  detail::FclPiece piece;
  piece.primitive = index;
  piece.transform.setIdentity();
  piece.transform.translation() = p.centre;
  switch (p.type) {
    case PrimitiveType::Box:
      piece.geometry = std::make_shared<fcl::Boxd>(2.0 * p.half_size);
      piece.transform.linear() = Eigen::AngleAxisd(p.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      out.push_back(piece);
      break;
    case PrimitiveType::Cylinder:
      piece.geometry = std::make_shared<fcl::Cylinderd>(p.radius, 2.0 * p.half_height);
      out.push_back(piece);
      break;
    case PrimitiveType::Sphere:
      piece.geometry = std::make_shared<fcl::Sphered>(p.radius);
      out.push_back(piece);
      break;
    case PrimitiveType::Ring: {
      // FCL has no torus: a closed chain of capsules along chords of the centre circle.
      const Eigen::Vector3d u(-pc.sy, pc.cy, 0.0);
      auto point = [&](int i) {
        const double phi = 2.0 * kPi * i / ring_segments;
        return Eigen::Vector3d(p.centre + p.radius * (std::cos(phi) * u + Eigen::Vector3d(0, 0, std::sin(phi))));
      };
      for (int i = 0; i < ring_segments; ++i) {
        const Eigen::Vector3d a = point(i);
        const Eigen::Vector3d b = point(i + 1);
        const Eigen::Vector3d axis = b - a;
        detail::FclPiece seg;
        seg.primitive = index;
        seg.geometry = std::make_shared<fcl::Capsuled>(p.tube_radius, axis.norm());
        seg.transform.setIdentity();
        seg.transform.linear() =
            Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis.normalized()).toRotationMatrix();
        seg.transform.translation() = 0.5 * (a + b);
        out.push_back(seg);
      }
      break;
    }
  }
}

// FNV-1a over explicit little-endian bytes, so the hash is the same on every machine.
struct Fnv {
  std::uint64_t h = 0xCBF29CE484222325ull;
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) {
      h ^= (v >> (8 * i)) & 0xFFu;
      h *= 0x100000001B3ull;
    }
  }
  void f64(double v) {
    if (v == 0.0) v = 0.0;  // -0 and +0 hash alike
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    u64(bits);
  }
  void vec(const Eigen::Vector3d& v) {
    f64(v.x());
    f64(v.y());
    f64(v.z());
  }
};

}  // namespace

std::string_view to_string(WorldKind kind) noexcept {
  switch (kind) {
    case WorldKind::Room: return "room";
    case WorldKind::Corridor: return "corridor";
    case WorldKind::Forest: return "forest";
    case WorldKind::Custom: return "custom";
  }
  return "unknown";
}

World::World() : World(WorldSpec{}) {}

World::World(WorldSpec spec) : spec_(std::move(spec)) {
  if (!spec_.bounds.min.allFinite() || !spec_.bounds.max.allFinite() || !spec_.start.allFinite() ||
      !spec_.goal.allFinite())
    throw Error(ErrorCode::InvalidArgument, "bounds, start and goal must be finite", "World");
  auto index = std::make_shared<detail::WorldIndex>();
  const auto n = spec_.obstacles.size();
  index->prims.resize(n);
  Aabb all = spec_.bounds;
  double z_lo = kInf, z_hi = -kInf;
  for (std::size_t i = 0; i < n; ++i) {
    const Primitive& p = spec_.obstacles[i];
    const Status st = p.validate();
    if (!st) throw Error(ErrorCode::InvalidArgument, st.message(), "World: obstacle " + std::to_string(i));
    auto& pc = index->prims[i];
    pc.cy = std::cos(p.yaw);
    pc.sy = std::sin(p.yaw);
    pc.box = detail::aabb(p, pc.cy, pc.sy);
    all.min = all.min.cwiseMin(pc.box.min);
    all.max = all.max.cwiseMax(pc.box.max);
    z_lo = std::min(z_lo, pc.box.min.z());
    z_hi = std::max(z_hi, pc.box.max.z());
    add_fcl_pieces(p, static_cast<int>(i), pc, index->ring_segments, index->pieces);
  }
  index->z_lo = z_lo;
  index->z_hi = z_hi;
  index->cell = kGridCell;
  index->gx0 = all.min.x();
  index->gy0 = all.min.y();
  index->nx = std::max(1, static_cast<int>(std::ceil((all.max.x() - all.min.x()) / index->cell)));
  index->ny = std::max(1, static_cast<int>(std::ceil((all.max.y() - all.min.y()) / index->cell)));
  const std::size_t ncell = static_cast<std::size_t>(index->nx) * index->ny;
  auto cell_range = [&](const Aabb& b, int& i0, int& i1, int& j0, int& j1) {
    i0 = std::clamp(static_cast<int>(std::floor((b.min.x() - index->gx0) / index->cell)), 0, index->nx - 1);
    i1 = std::clamp(static_cast<int>(std::floor((b.max.x() - index->gx0) / index->cell)), 0, index->nx - 1);
    j0 = std::clamp(static_cast<int>(std::floor((b.min.y() - index->gy0) / index->cell)), 0, index->ny - 1);
    j1 = std::clamp(static_cast<int>(std::floor((b.max.y() - index->gy0) / index->cell)), 0, index->ny - 1);
  };
  std::vector<std::uint32_t> counts(ncell + 1, 0);
  for (std::size_t p = 0; p < n; ++p) {
    int i0, i1, j0, j1;
    cell_range(index->prims[p].box, i0, i1, j0, j1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) ++counts[static_cast<std::size_t>(j) * index->nx + i + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) counts[c + 1] += counts[c];
  index->cell_start = counts;
  index->cell_items.resize(counts[ncell]);
  index->cell_top.assign(ncell, -kInf);
  for (std::size_t p = 0; p < n; ++p) {
    int i0, i1, j0, j1;
    cell_range(index->prims[p].box, i0, i1, j0, j1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const std::size_t c = static_cast<std::size_t>(j) * index->nx + i;
        index->cell_items[counts[c]++] = static_cast<std::uint32_t>(p);
        index->cell_top[c] = std::max(index->cell_top[c], index->prims[p].box.max.z());
      }
  }
  index_ = std::move(index);
}

Pose World::start_pose() const {
  const Eigen::Vector3d d = spec_.goal - spec_.start;
  const double yaw = (d.x() == 0.0 && d.y() == 0.0) ? 0.0 : std::atan2(d.y(), d.x());
  return Pose::from_xyz_yaw(spec_.start, yaw);
}

std::optional<RayHit> World::raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                     double max_range) const {
  const double len = dir.norm();
  if (!(len > 0.0) || !(max_range >= 0.0)) return std::nullopt;
  const Eigen::Vector3d d = dir / len;
  const Eigen::Vector3d& o = origin;
  double best = max_range;
  int best_idx = RayHit::kFloor;
  bool found = false;
  if (o.z() < 0.0) return RayHit{0.0, SemanticClass::Floor, RayHit::kFloor};
  if (d.z() < 0.0) {
    const double tf = -o.z() / d.z();
    if (tf <= best) {
      best = tf;
      found = true;
    }
  }
  const detail::WorldIndex& ix = *index_;
  double t0 = 0.0, t1 = best;
  if (!ix.prims.empty() && clip_range(o.x(), d.x(), ix.gx0, ix.gx0 + ix.nx * ix.cell, t0, t1) &&
      clip_range(o.y(), d.y(), ix.gy0, ix.gy0 + ix.ny * ix.cell, t0, t1) &&
      clip_range(o.z(), d.z(), ix.z_lo, ix.z_hi, t0, t1)) {
    // 2D DDA over the xy grid (Amanatides & Woo), stopping once the best hit precedes the cell exit.
    const Eigen::Vector3d p = o + t0 * d;
    int ci = std::clamp(static_cast<int>(std::floor((p.x() - ix.gx0) / ix.cell)), 0, ix.nx - 1);
    int cj = std::clamp(static_cast<int>(std::floor((p.y() - ix.gy0) / ix.cell)), 0, ix.ny - 1);
    const int si = d.x() > 0.0 ? 1 : (d.x() < 0.0 ? -1 : 0);
    const int sj = d.y() > 0.0 ? 1 : (d.y() < 0.0 ? -1 : 0);
    double tnx = si > 0 ? (ix.gx0 + (ci + 1) * ix.cell - o.x()) / d.x()
                        : (si < 0 ? (ix.gx0 + ci * ix.cell - o.x()) / d.x() : kInf);
    double tny = sj > 0 ? (ix.gy0 + (cj + 1) * ix.cell - o.y()) / d.y()
                        : (sj < 0 ? (ix.gy0 + cj * ix.cell - o.y()) / d.y() : kInf);
    const double dtx = si != 0 ? ix.cell / std::abs(d.x()) : kInf;
    const double dty = sj != 0 ? ix.cell / std::abs(d.y()) : kInf;
    // Small mailbox: a primitive spanning several cells is tested once per ray (usually).
    constexpr int kMailbox = 16;
    std::uint32_t tested[kMailbox];
    int n_tested = 0;
    double t_enter = t0;
    for (;;) {
      const std::size_t c = static_cast<std::size_t>(cj) * ix.nx + ci;
      const double t_exit = std::min(tnx, tny);
      // Skip the cell when the ray passes above everything in it.
      const double z_low = std::min(o.z() + t_enter * d.z(), o.z() + std::min(t_exit, t1) * d.z());
      const std::uint32_t k_end = z_low > ix.cell_top[c] ? ix.cell_start[c] : ix.cell_start[c + 1];
      for (std::uint32_t k = ix.cell_start[c]; k < k_end; ++k) {
        const std::uint32_t pi = ix.cell_items[k];
        const int seen = std::min(n_tested, kMailbox);
        bool again = false;
        for (int m = 0; m < seen && !again; ++m) again = tested[m] == pi;
        if (again) continue;
        tested[n_tested++ % kMailbox] = pi;
        const detail::PrimCache& pc = ix.prims[pi];
        const auto t = detail::intersect(spec_.obstacles[pi], pc.cy, pc.sy, o, d, best);
        if (t && (*t < best || (*t == best && (!found || best_idx < 0 || static_cast<int>(pi) < best_idx)))) {
          best = *t;
          best_idx = static_cast<int>(pi);
          found = true;
        }
      }
      if (t_exit >= t1 || (found && best <= t_exit)) break;
      t_enter = t_exit;
      if (tnx < tny) {
        ci += si;
        tnx += dtx;
        if (ci < 0 || ci >= ix.nx) break;
      } else {
        cj += sj;
        tny += dty;
        if (cj < 0 || cj >= ix.ny) break;
      }
    }
  }
  if (!found) return std::nullopt;
  RayHit hit;
  hit.distance = best;
  hit.primitive = best_idx;
  hit.cls = best_idx < 0 ? SemanticClass::Floor : spec_.obstacles[static_cast<std::size_t>(best_idx)].cls;
  return hit;
}

bool World::collides(const RobotBody& body, const Pose& pose) const {
  const Status st = body.validate();
  if (!st) throw Error(ErrorCode::InvalidArgument, st.message(), "World::collides");
  const Eigen::Matrix3d& r = pose.rotation;
  // Floor: exact lowest point of the body.
  double below = 0.0;
  double reach = 0.0;  // radius of a ball around the centre that holds the body
  std::shared_ptr<fcl::CollisionGeometryd> geom;
  if (body.shape == RobotBody::Shape::Box) {
    const Eigen::Vector3d h = 0.5 * body.box_size;
    below = std::abs(r(2, 0)) * h.x() + std::abs(r(2, 1)) * h.y() + std::abs(r(2, 2)) * h.z();
    reach = h.norm();
    geom = std::make_shared<fcl::Boxd>(body.box_size);
  } else {
    const double h = 0.5 * body.cylinder_height;
    const double az = std::abs(r(2, 2));
    below = az * h + body.cylinder_radius * std::sqrt(std::max(0.0, 1.0 - az * az));
    reach = std::hypot(h, body.cylinder_radius);
    geom = std::make_shared<fcl::Cylinderd>(body.cylinder_radius, body.cylinder_height);
  }
  if (pose.translation.z() - below < -1e-9) return true;
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.linear() = r;
  tf.translation() = pose.translation;
  const Eigen::Vector3d lo = pose.translation - Eigen::Vector3d::Constant(reach);
  const Eigen::Vector3d hi = pose.translation + Eigen::Vector3d::Constant(reach);
  fcl::CollisionRequestd request;
  for (const auto& piece : index_->pieces) {
    const Aabb& b = index_->prims[static_cast<std::size_t>(piece.primitive)].box;
    if ((b.max.array() < lo.array()).any() || (b.min.array() > hi.array()).any()) continue;
    fcl::CollisionResultd result;
    fcl::collide(geom.get(), tf, piece.geometry.get(), piece.transform, request, result);
    if (result.isCollision()) return true;
  }
  return false;
}

VoxelGrid World::voxelize(double resolution, const Aabb& region, VoxelRule rule) const {
  if (!(resolution > 0.0) || !std::isfinite(resolution))
    throw Error(ErrorCode::InvalidArgument, "resolution must be > 0", "World::voxelize");
  if (!region.min.allFinite() || !region.max.allFinite() || (region.max.array() <= region.min.array()).any())
    throw Error(ErrorCode::InvalidArgument, "region must be finite with max > min", "World::voxelize");
  VoxelGrid g;
  g.origin = region.min;
  g.resolution = resolution;
  const Eigen::Vector3d ext = (region.max - region.min) / resolution;
  g.nx = std::max(1, static_cast<int>(std::ceil(ext.x() - 1e-9)));
  g.ny = std::max(1, static_cast<int>(std::ceil(ext.y() - 1e-9)));
  g.nz = std::max(1, static_cast<int>(std::ceil(ext.z() - 1e-9)));
  const double cells = static_cast<double>(g.nx) * g.ny * g.nz;
  if (cells > 2e9) throw Error(ErrorCode::InvalidArgument, "region too large for the resolution", "World::voxelize");
  g.cls.assign(static_cast<std::size_t>(cells), SemanticClass::Empty);
  const std::size_t layer = static_cast<std::size_t>(g.nx) * g.ny;
  // Tolerance for lattice rounding (e.g. origin -0.3 + 3 * 0.1 != 0): shapes that merely touch a
  // voxel face, or a layer rounded onto z = 0, do not occupy it.
  const double eps = 1e-9 * resolution;
  for (int k = 0; k < g.nz; ++k) {
    const double z0 = g.origin.z() + k * resolution;
    const bool floor = rule == VoxelRule::Overlap ? z0 < -eps : z0 + 0.5 * resolution < -eps;
    if (floor) std::fill_n(g.cls.begin() + static_cast<std::ptrdiff_t>(k * layer), layer, SemanticClass::Floor);
  }
  auto lo_index = [&](double v, double o, int n) {
    return std::clamp(static_cast<int>(std::floor((v - o) / resolution)), 0, n - 1);
  };
  auto shrink = [eps](Aabb v) {
    v.min.array() += eps;
    v.max.array() -= eps;
    return v;
  };
  for (std::size_t pi = 0; pi < spec_.obstacles.size(); ++pi) {
    const Primitive& p = spec_.obstacles[pi];
    const detail::PrimCache& pc = index_->prims[pi];
    const Aabb& b = pc.box;
    if ((b.max.array() <= g.origin.array()).any() ||
        (b.min.array() >= (g.origin + resolution * Eigen::Vector3d(g.nx, g.ny, g.nz)).array()).any())
      continue;
    const int i0 = lo_index(b.min.x(), g.origin.x(), g.nx), i1 = lo_index(b.max.x(), g.origin.x(), g.nx);
    const int j0 = lo_index(b.min.y(), g.origin.y(), g.ny), j1 = lo_index(b.max.y(), g.origin.y(), g.ny);
    const int k0 = lo_index(b.min.z(), g.origin.z(), g.nz), k1 = lo_index(b.max.z(), g.origin.z(), g.nz);
    for (int k = k0; k <= k1; ++k)
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          SemanticClass& cell = g.cls[g.index(i, j, k)];
          if (cell != SemanticClass::Empty && cell != SemanticClass::Floor) continue;  // lower index won
          const bool hit = rule == VoxelRule::Overlap
                               ? detail::overlaps(p, pc.cy, pc.sy, shrink(g.voxel_box(i, j, k)))
                               : detail::signed_distance(p, pc.cy, pc.sy, g.centre(i, j, k)) <= 0.0;
          if (hit) cell = p.cls;
        }
  }
  return g;
}

std::uint64_t World::hash() const {
  Fnv f;
  f.u64(static_cast<std::uint64_t>(spec_.kind));
  f.u64(spec_.seed);
  f.u64(spec_.used_seed);
  f.u64(static_cast<std::uint64_t>(static_cast<std::int64_t>(spec_.reseeds)));
  f.vec(spec_.bounds.min);
  f.vec(spec_.bounds.max);
  f.vec(spec_.start);
  f.vec(spec_.goal);
  f.u64(spec_.obstacles.size());
  for (const Primitive& p : spec_.obstacles) {
    f.u64(static_cast<std::uint64_t>(p.type));
    f.u64(static_cast<std::uint64_t>(p.cls));
    f.vec(p.centre);
    f.vec(p.half_size);
    f.f64(p.radius);
    f.f64(p.half_height);
    f.f64(p.tube_radius);
    f.f64(p.yaw);
  }
  return f.h;
}

Aabb VoxelGrid::voxel_box(int i, int j, int k) const {
  Aabb b;
  b.min = origin + resolution * Eigen::Vector3d(i, j, k);
  b.max = origin + resolution * Eigen::Vector3d(i + 1, j + 1, k + 1);
  return b;
}

std::size_t VoxelGrid::count_occupied() const {
  return static_cast<std::size_t>(std::count_if(cls.begin(), cls.end(), [](SemanticClass c) { return c != SemanticClass::Empty; }));
}

std::size_t VoxelGrid::count(SemanticClass c) const {
  return static_cast<std::size_t>(std::count(cls.begin(), cls.end(), c));
}

}  // namespace henav::sim
