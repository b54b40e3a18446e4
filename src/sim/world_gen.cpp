#include "henav/sim/world_gen.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "henav/core/error.hpp"
#include "henav/sim/rng.hpp"

namespace henav::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kMaxPlacementTries = 10000;

bool positive(double v) { return v > 0.0 && std::isfinite(v); }
bool ordered(double lo, double hi) { return std::isfinite(lo) && std::isfinite(hi) && lo <= hi; }
bool fraction(double v) { return v >= 0.0 && v <= 1.0; }

Status fail(const std::string& owner, const std::string& what) { return Status::failure(owner + "." + what); }

double aabb_xy_distance(const Aabb& b, const Eigen::Vector3d& p) {
  const double dx = std::max({b.min.x() - p.x(), 0.0, p.x() - b.max.x()});
  const double dy = std::max({b.min.y() - p.y(), 0.0, p.y() - b.max.y()});
  return std::hypot(dx, dy);
}

double draw_height(Rng& rng, const HeightParams& h) {
  const bool tall = rng.bernoulli(h.tall_fraction);
  return tall ? rng.uniform(h.tall_height_min, h.tall_height_max) : rng.uniform(h.height_min, h.height_max);
}

// Places `p` (built at the origin in xy) uniformly so that its AABB lies within [lo, hi] in xy
// and clears start and goal. Returns false when no placement was found.
bool place(Rng& rng, Primitive& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const WorldSpec& spec,
           double clearance) {
  const Aabb a = p.aabb();
  const double hx = 0.5 * (a.max.x() - a.min.x());
  const double hy = 0.5 * (a.max.y() - a.min.y());
  const double x0 = lo.x() + hx, x1 = std::max(x0, hi.x() - hx);
  const double y0 = lo.y() + hy, y1 = std::max(y0, hi.y() - hy);
  for (int t = 0; t < kMaxPlacementTries; ++t) {
    p.centre.x() = rng.uniform(x0, x1);
    p.centre.y() = rng.uniform(y0, y1);
    const Aabb b = p.aabb();
    if (aabb_xy_distance(b, spec.start) >= clearance && aabb_xy_distance(b, spec.goal) >= clearance) return true;
  }
  return false;
}

[[noreturn]] void no_room(const char* what) {
  throw Error(ErrorCode::InvalidArgument, std::string("could not place a ") + what +
                                              " clear of start and goal; reduce clearance or sizes",
              "generate_world");
}

Primitive draw_ring(Rng& rng, const RingParams& rp) {
  const double r = rng.uniform(rp.radius_min, rp.radius_max);
  const double yaw = rng.uniform(-rp.yaw_max, rp.yaw_max);
  // Radius = centre height as the original; lifted by the tube radius so the tube rests on the floor.
  return Primitive::ring(SemanticClass::Ring, Eigen::Vector3d(0, 0, r + rp.tube_radius), r, rp.tube_radius, yaw);
}

WorldSpec draw_room(std::uint64_t seed, const WorldParams& wp) {
  const RoomParams& p = wp.room;
  Rng rng(seed);
  WorldSpec s;
  s.kind = WorldKind::Room;
  s.bounds.min = Eigen::Vector3d(-0.5 * p.size_x, -0.5 * p.size_y, 0.0);
  s.bounds.max = Eigen::Vector3d(0.5 * p.size_x, 0.5 * p.size_y, p.size_z);
  const double hh = wp.robot.half_height();
  s.start = Eigen::Vector3d(p.start_x, p.start_y, hh);
  s.goal = Eigen::Vector3d(p.goal_x, rng.uniform(-p.goal_y_max, p.goal_y_max), hh);
  for (int i = 0; i < p.obstacles; ++i) {
    const bool wall = rng.bernoulli(p.wall_fraction);
    const double h = draw_height(rng, p.heights);
    Primitive o;
    if (wall) {
      const double len = rng.uniform(p.wall_length_min, p.wall_length_max);
      const double thick = rng.uniform(p.wall_thickness_min, p.wall_thickness_max);
      const double yaw = rng.uniform(0.0, kPi);
      o = Primitive::box(SemanticClass::Wall, Eigen::Vector3d(0, 0, 0.5 * h),
                         Eigen::Vector3d(0.5 * len, 0.5 * thick, 0.5 * h), yaw);
    } else {
      const double w = rng.uniform(p.pillar_width_min, p.pillar_width_max);
      o = Primitive::box(SemanticClass::Pillar, Eigen::Vector3d(0, 0, 0.5 * h),
                         Eigen::Vector3d(0.5 * w, 0.5 * w, 0.5 * h));
    }
    if (!place(rng, o, s.bounds.min, s.bounds.max, s, wp.clearance)) no_room("wall or pillar");
    s.obstacles.push_back(o);
  }
  for (int i = 0; i < p.rings.count; ++i) {
    Primitive o = draw_ring(rng, p.rings);
    if (!place(rng, o, s.bounds.min, s.bounds.max, s, wp.clearance)) no_room("ring");
    s.obstacles.push_back(o);
  }
  if (p.barrier) {
    s.obstacles.push_back(Primitive::box(SemanticClass::Barrier, Eigen::Vector3d(0, 0, 0.5 * p.barrier_height),
                                         Eigen::Vector3d(0.5 * p.barrier_thickness, 0.5 * p.size_y,
                                                         0.5 * p.barrier_height)));
  }
  return s;
}

WorldSpec draw_corridor(std::uint64_t seed, const WorldParams& wp) {
  const CorridorParams& p = wp.corridor;
  Rng rng(seed);
  WorldSpec s;
  s.kind = WorldKind::Corridor;
  s.bounds.min = Eigen::Vector3d(-0.5 * p.length, -0.5 * p.width, 0.0);
  s.bounds.max = Eigen::Vector3d(0.5 * p.length, 0.5 * p.width, p.size_z);
  const double hh = wp.robot.half_height();
  s.start = Eigen::Vector3d(-0.5 * p.length + p.start_margin, 0.0, hh);
  s.goal = Eigen::Vector3d(0.5 * p.length - p.start_margin, 0.0, hh);
  constexpr double kSideThickness = 0.1;
  Eigen::Vector3d lo = s.bounds.min, hi = s.bounds.max;
  if (p.side_walls) {
    lo.y() += kSideThickness;
    hi.y() -= kSideThickness;
  }
  for (int i = 0; i < p.walls; ++i) {
    const double h = draw_height(rng, p.heights);
    const double len = rng.uniform(p.wall_length_min, p.wall_length_max);
    const double thick = rng.uniform(p.wall_thickness_min, p.wall_thickness_max);
    const double yaw = rng.uniform(-p.wall_yaw_max, p.wall_yaw_max);
    // Local y across the corridor; yaw is the deviation from perpendicular.
    Primitive o = Primitive::box(SemanticClass::Wall, Eigen::Vector3d(0, 0, 0.5 * h),
                                 Eigen::Vector3d(0.5 * thick, 0.5 * len, 0.5 * h), yaw);
    if (!place(rng, o, lo, hi, s, wp.clearance)) no_room("corridor wall");
    s.obstacles.push_back(o);
  }
  for (int i = 0; i < p.rings.count; ++i) {
    Primitive o = draw_ring(rng, p.rings);
    if (!place(rng, o, lo, hi, s, wp.clearance)) no_room("ring");
    s.obstacles.push_back(o);
  }
  if (p.side_walls) {
    for (double side : {-1.0, 1.0}) {
      s.obstacles.push_back(Primitive::box(
          SemanticClass::Wall, Eigen::Vector3d(0, side * (0.5 * p.width - 0.5 * kSideThickness), 0.5 * p.size_z),
          Eigen::Vector3d(0.5 * p.length, 0.5 * kSideThickness, 0.5 * p.size_z)));
    }
  }
  return s;
}

WorldSpec draw_forest(std::uint64_t seed, const WorldParams& wp) {
  const ForestParams& p = wp.forest;
  Rng rng(seed);
  WorldSpec s;
  s.kind = WorldKind::Forest;
  s.bounds.min = Eigen::Vector3d(-0.5 * p.size_x, -0.5 * p.size_y, 0.0);
  s.bounds.max = Eigen::Vector3d(0.5 * p.size_x, 0.5 * p.size_y, p.size_z);
  const double hh = wp.robot.half_height();
  s.start = Eigen::Vector3d(p.start_x, p.start_y, hh);
  s.goal = Eigen::Vector3d(p.goal_x, rng.uniform(-p.goal_y_max, p.goal_y_max), hh);
  for (int i = 0; i < p.trees; ++i) {
    const double tr = rng.uniform(p.trunk_radius_min, p.trunk_radius_max);
    const double th = rng.uniform(p.trunk_height_min, p.trunk_height_max);
    const double cr = rng.uniform(p.canopy_radius_min, p.canopy_radius_max);
    // Place the canopy (the wider part); the trunk shares its axis.
    Primitive canopy = Primitive::sphere(SemanticClass::Canopy, Eigen::Vector3d(0, 0, th), cr);
    if (!place(rng, canopy, s.bounds.min, s.bounds.max, s, wp.clearance)) no_room("tree");
    const Eigen::Vector3d base(canopy.centre.x(), canopy.centre.y(), 0.5 * th);
    s.obstacles.push_back(Primitive::cylinder(SemanticClass::Trunk, base, tr, 0.5 * th));
    s.obstacles.push_back(canopy);
  }
  return s;
}

}  // namespace

Status HeightParams::validate(const char* owner) const {
  const std::string o = std::string(owner) + ".heights";
  if (!(positive(height_min) && ordered(height_min, height_max)))
    return fail(o, "height_min/max: need 0 < height_min <= height_max");
  if (!(positive(tall_height_min) && ordered(tall_height_min, tall_height_max)))
    return fail(o, "tall_height_min/max: need 0 < min <= max");
  if (!fraction(tall_fraction)) return fail(o, "tall_fraction must be in [0, 1]");
  return Status::ok();
}

Status RingParams::validate(const char* owner) const {
  const std::string o = std::string(owner) + ".rings";
  if (count < 0) return fail(o, "count must be >= 0");
  if (!(positive(tube_radius) && tube_radius < radius_min && ordered(radius_min, radius_max)))
    return fail(o, "need 0 < tube_radius < radius_min <= radius_max");
  if (!(yaw_max >= 0.0 && std::isfinite(yaw_max))) return fail(o, "yaw_max must be >= 0");
  return Status::ok();
}

Status RoomParams::validate() const {
  const std::string o = "RoomParams";
  if (!(positive(size_x) && positive(size_y) && positive(size_z))) return fail(o, "size_*: must be > 0");
  if (obstacles < 0) return fail(o, "obstacles must be >= 0");
  if (!(positive(pillar_width_min) && ordered(pillar_width_min, pillar_width_max)))
    return fail(o, "pillar_width_min/max: need 0 < min <= max");
  if (!(positive(wall_length_min) && ordered(wall_length_min, wall_length_max)))
    return fail(o, "wall_length_min/max: need 0 < min <= max");
  if (!(positive(wall_thickness_min) && ordered(wall_thickness_min, wall_thickness_max)))
    return fail(o, "wall_thickness_min/max: need 0 < min <= max");
  if (!fraction(wall_fraction)) return fail(o, "wall_fraction must be in [0, 1]");
  if (Status s = heights.validate("RoomParams"); !s) return s;
  if (Status s = rings.validate("RoomParams"); !s) return s;
  if (!(positive(barrier_height) && positive(barrier_thickness)))
    return fail(o, "barrier_height and barrier_thickness must be > 0");
  if (std::abs(start_x) > 0.5 * size_x || std::abs(start_y) > 0.5 * size_y || std::abs(goal_x) > 0.5 * size_x ||
      !(goal_y_max >= 0.0 && goal_y_max <= 0.5 * size_y))
    return fail(o, "start/goal: must lie inside the room");
  return Status::ok();
}

Status CorridorParams::validate() const {
  const std::string o = "CorridorParams";
  if (!(positive(length) && positive(width) && positive(size_z))) return fail(o, "length/width/size_z must be > 0");
  if (width <= 0.5) return fail(o, "width must be > 0.5 m");
  if (walls < 0) return fail(o, "walls must be >= 0");
  if (!(positive(wall_length_min) && ordered(wall_length_min, wall_length_max)))
    return fail(o, "wall_length_min/max: need 0 < min <= max");
  if (!(positive(wall_thickness_min) && ordered(wall_thickness_min, wall_thickness_max)))
    return fail(o, "wall_thickness_min/max: need 0 < min <= max");
  if (!(wall_yaw_max >= 0.0 && wall_yaw_max < 0.5 * kPi)) return fail(o, "wall_yaw_max must be in [0, pi/2)");
  if (Status s = heights.validate("CorridorParams"); !s) return s;
  if (Status s = rings.validate("CorridorParams"); !s) return s;
  if (!(start_margin >= 0.0 && start_margin < 0.5 * length)) return fail(o, "start_margin must be in [0, length/2)");
  return Status::ok();
}

Status ForestParams::validate() const {
  const std::string o = "ForestParams";
  if (!(positive(size_x) && positive(size_y) && positive(size_z))) return fail(o, "size_*: must be > 0");
  if (trees < 0) return fail(o, "trees must be >= 0");
  if (!(positive(trunk_radius_min) && ordered(trunk_radius_min, trunk_radius_max)))
    return fail(o, "trunk_radius_min/max: need 0 < min <= max");
  if (!(positive(trunk_height_min) && ordered(trunk_height_min, trunk_height_max)))
    return fail(o, "trunk_height_min/max: need 0 < min <= max");
  if (!(positive(canopy_radius_min) && ordered(canopy_radius_min, canopy_radius_max)))
    return fail(o, "canopy_radius_min/max: need 0 < min <= max");
  if (std::abs(start_x) > 0.5 * size_x || std::abs(start_y) > 0.5 * size_y || std::abs(goal_x) > 0.5 * size_x ||
      !(goal_y_max >= 0.0 && goal_y_max <= 0.5 * size_y))
    return fail(o, "start/goal: must lie inside the forest");
  return Status::ok();
}

Status WorldParams::validate() const {
  if (Status s = room.validate(); !s) return s;
  if (Status s = corridor.validate(); !s) return s;
  if (Status s = forest.validate(); !s) return s;
  if (Status s = robot.validate(); !s) return Status::failure("WorldParams.robot: " + s.message());
  if (!(clearance >= 0.0 && std::isfinite(clearance))) return Status::failure("WorldParams.clearance must be >= 0");
  if (!(ceiling > 2.0 * robot.half_height() && std::isfinite(ceiling)))
    return Status::failure("WorldParams.ceiling must exceed the robot's height");
  if (!positive(proof_resolution)) return Status::failure("WorldParams.proof_resolution must be > 0");
  if (max_reseeds < 0) return Status::failure("WorldParams.max_reseeds must be >= 0");
  return Status::ok();
}

namespace {
// Walks the BFS distances back from `goal` to the start (distance 0), preferring the lowest
// neighbour, and returns body centres from start to goal.
std::vector<Eigen::Vector3d> backtrack_path(const std::vector<std::int32_t>& dist, std::size_t goal, int nx, int ny,
                                            int kmax, const VoxelGrid& g, double half_height) {
  const std::size_t layer = static_cast<std::size_t>(nx) * ny;
  std::vector<Eigen::Vector3d> path;
  std::size_t c = goal;
  for (;;) {
    const int k = static_cast<int>(c / layer);
    const std::size_t r = c % layer;
    const int j = static_cast<int>(r / nx), i = static_cast<int>(r % nx);
    path.emplace_back(g.origin.x() + (i + 0.5) * g.resolution, g.origin.y() + (j + 0.5) * g.resolution,
                      g.origin.z() + k * g.resolution + half_height);
    if (dist[c] == 0) break;
    const std::int32_t want = dist[c] - 1;
    std::size_t next = c;
    auto consider = [&](bool ok, std::size_t n) {
      if (ok && next == c && dist[n] == want) next = n;
    };
    consider(k > 0, c - layer);  // down first: keep the path low
    consider(i > 0, c - 1);
    consider(i + 1 < nx, c + 1);
    consider(j > 0, c - nx);
    consider(j + 1 < ny, c + nx);
    consider(k < kmax, c + layer);
    if (next == c) break;  // cannot happen with consistent BFS distances
    c = next;
  }
  std::reverse(path.begin(), path.end());
  return path;
}
}  // namespace

PathProof prove_path(const World& world, const RobotBody& robot, double ceiling, double resolution) {
  if (Status s = robot.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "prove_path");
  if (!(positive(resolution) && ceiling > 2.0 * robot.half_height()))
    throw Error(ErrorCode::InvalidArgument, "need resolution > 0 and ceiling above the robot", "prove_path");
  PathProof out;
  Aabb region = world.bounds();
  region.min.z() = 0.0;
  region.max.z() = ceiling;
  const VoxelGrid g = world.voxelize(resolution, region, VoxelRule::Overlap);
  const int nx = g.nx, ny = g.ny, nz = g.nz;
  const std::size_t layer = static_cast<std::size_t>(nx) * ny;
  // Body positions blocked in xy: an occupied voxel within the footprint radius of the cell centre.
  const double fr = robot.footprint_radius() / resolution;
  const int reach = static_cast<int>(std::ceil(fr + 0.5));
  std::vector<std::pair<int, int>> disc;
  for (int dj = -reach; dj <= reach; ++dj)
    for (int di = -reach; di <= reach; ++di) {
      const double ex = std::max(0.0, std::abs(di) - 0.5), ey = std::max(0.0, std::abs(dj) - 0.5);
      if (ex * ex + ey * ey < fr * fr) disc.emplace_back(di, dj);
    }
  std::vector<std::uint8_t> blocked(g.cls.size(), 0);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const std::size_t c = g.index(i, j, k);
        // Out of bounds counts as blocked: the footprint must stay inside the world.
        if (i < reach || j < reach || i >= nx - reach || j >= ny - reach) {
          for (const auto& [di, dj] : disc) {
            const int a = i + di, b = j + dj;
            if (a < 0 || b < 0 || a >= nx || b >= ny) {
              blocked[c] = 1;
              break;
            }
          }
        }
        if (g.cls[c] == SemanticClass::Empty) continue;
        for (const auto& [di, dj] : disc) {
          const int a = i + di, b = j + dj;
          if (a >= 0 && b >= 0 && a < nx && b < ny) blocked[g.index(a, b, k)] = 1;
        }
      }
  // Cell (i, j, k) = body bottom in layer k, body spanning body_layers layers.
  const int body_layers = std::max(1, static_cast<int>(std::ceil(2.0 * robot.half_height() / resolution - 1e-9)));
  const int kmax = nz - body_layers;  // highest bottom layer under the ceiling
  if (kmax < 0) return out;
  std::vector<std::uint8_t> free_cell(layer * static_cast<std::size_t>(kmax + 1), 0);
  for (int k = 0; k <= kmax; ++k)
    for (std::size_t c = 0; c < layer; ++c) {
      bool ok = true;
      for (int d = 0; d < body_layers && ok; ++d) ok = !blocked[(k + d) * layer + c];
      free_cell[k * layer + c] = ok ? 1 : 0;
    }
  auto cell_of = [&](const Eigen::Vector3d& p, int& i, int& j) {
    i = static_cast<int>(std::floor((p.x() - g.origin.x()) / resolution));
    j = static_cast<int>(std::floor((p.y() - g.origin.y()) / resolution));
    return i >= 0 && j >= 0 && i < nx && j < ny;
  };
  int si, sj, gi, gj;
  if (!cell_of(world.start(), si, sj) || !cell_of(world.goal(), gi, gj)) return out;
  const std::size_t start = static_cast<std::size_t>(sj) * nx + si;
  const std::size_t goal = static_cast<std::size_t>(gj) * nx + gi;
  if (!free_cell[start] || !free_cell[goal]) return out;
  std::vector<std::int32_t> dist(free_cell.size(), -1);
  std::vector<std::size_t> queue;
  queue.reserve(1 << 16);
  queue.push_back(start);
  dist[start] = 0;
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const std::size_t c = queue[head];
    ++out.expanded;
    if (c == goal) {
      out.found = true;
      out.path_cells = dist[c] + 1;
      out.path = backtrack_path(dist, c, nx, ny, kmax, g, robot.half_height());
      return out;
    }
    const int k = static_cast<int>(c / layer);
    const std::size_t r = c % layer;
    const int j = static_cast<int>(r / nx), i = static_cast<int>(r % nx);
    auto push = [&](std::size_t n) {
      if (free_cell[n] && dist[n] < 0) {
        dist[n] = dist[c] + 1;
        queue.push_back(n);
      }
    };
    if (i > 0) push(c - 1);
    if (i + 1 < nx) push(c + 1);
    if (j > 0) push(c - nx);
    if (j + 1 < ny) push(c + nx);
    if (k > 0) push(c - layer);
    if (k < kmax) push(c + layer);
  }
  return out;
}

World generate_world(WorldKind kind, std::uint64_t seed, const WorldParams& params) {
  if (Status s = params.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "generate_world");
  if (kind == WorldKind::Custom)
    throw Error(ErrorCode::InvalidArgument, "no generator for WorldKind::Custom; build a WorldSpec",
                "generate_world");
  for (int attempt = 0; attempt <= params.max_reseeds; ++attempt) {
    const std::uint64_t used = attempt == 0 ? seed : derive_seed(seed, static_cast<std::uint64_t>(attempt));
    WorldSpec spec = kind == WorldKind::Room       ? draw_room(used, params)
                     : kind == WorldKind::Corridor ? draw_corridor(used, params)
                                                   : draw_forest(used, params);
    spec.seed = seed;
    spec.used_seed = used;
    spec.reseeds = attempt;
    World world(std::move(spec));
    if (!params.prove_path ||
        prove_path(world, params.robot, params.ceiling, params.proof_resolution).found)
      return world;
  }
  throw Error(ErrorCode::InvalidArgument,
              "no passable " + std::string(to_string(kind)) + " after " + std::to_string(params.max_reseeds) +
                  " redraws (seed " + std::to_string(seed) + "); loosen the parameters",
              "generate_world");
}

}  // namespace henav::sim
