#include "henav/sim/ssc_dataset.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "henav/core/camera.hpp"
#include "henav/core/error.hpp"
#include "henav/sim/rng.hpp"
#include "henav/sim/world_gen.hpp"
#include "henav/ssc/kitti_io.hpp"

namespace henav::sim {

Status SscGrid::validate() const {
  if (nx <= 0 || ny <= 0 || nz <= 0) return Status::failure("SscGrid: nx, ny, nz must be > 0");
  if (count() % 8 != 0) return Status::failure("SscGrid: the voxel count must be a multiple of 8 (bit-packed files)");
  if (!(voxel_size > 0.0) || !std::isfinite(voxel_size)) return Status::failure("SscGrid: voxel_size must be > 0");
  if (!lim_min.allFinite()) return Status::failure("SscGrid: lim_min must be finite");
  return Status::ok();
}

Status SscDatasetOptions::validate() const {
  if (Status s = grid.validate(); !s) return s;
  if (Status s = camera.validate(); !s) return s;
  if (kinds.empty()) return Status::failure("SscDatasetOptions: kinds is empty");
  for (WorldKind k : kinds)
    if (k == WorldKind::Custom) return Status::failure("SscDatasetOptions: kinds must be room, corridor or forest");
  if (worlds_per_kind <= 0 || frames_per_world <= 0)
    return Status::failure("SscDatasetOptions: worlds_per_kind and frames_per_world must be > 0");
  if (val_every < 0) return Status::failure("SscDatasetOptions: val_every must be >= 0");
  if (ray_stride <= 0) return Status::failure("SscDatasetOptions: ray_stride must be > 0");
  if (!(yaw_jitter >= 0.0) || !(look_ahead > 0.0))
    return Status::failure("SscDatasetOptions: yaw_jitter must be >= 0 and look_ahead > 0");
  return Status::ok();
}

namespace {

// World-aligned voxel lattice around the world, big enough for every camera ray.
struct WorldLattice {
  Eigen::Vector3d origin;
  double res = 0.1;
  int nx = 0, ny = 0, nz = 0;
  std::size_t count() const { return static_cast<std::size_t>(nx) * ny * nz; }
  // VoxelGrid order (x fastest), so it matches World::voxelize.
  bool index(const Eigen::Vector3d& p, std::size_t& idx) const {
    const Eigen::Vector3d q = (p - origin) / res;
    const int i = static_cast<int>(std::floor(q.x())), j = static_cast<int>(std::floor(q.y())),
              k = static_cast<int>(std::floor(q.z()));
    if (i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz) return false;
    idx = (static_cast<std::size_t>(k) * ny + j) * nx + i;
    return true;
  }
};

WorldLattice make_lattice(const World& world, const SscDatasetOptions& o) {
  const double margin = o.camera.max_depth + 1.0;
  WorldLattice L;
  L.res = o.grid.voxel_size;
  const Eigen::Vector3d lo(world.bounds().min.x() - margin, world.bounds().min.y() - margin, o.grid.lim_min.z());
  const Eigen::Vector3d hi(world.bounds().max.x() + margin, world.bounds().max.y() + margin,
                           o.grid.lim_min.z() + o.grid.nz * o.grid.voxel_size);
  // Snap to the world lattice of the voxel size so world voxels are the generator's voxels.
  L.origin = (lo / L.res).array().floor().matrix() * L.res;
  const Eigen::Vector3d n = ((hi - L.origin) / L.res).array().ceil().matrix();
  L.nx = static_cast<int>(n.x());
  L.ny = static_cast<int>(n.y());
  L.nz = static_cast<int>(n.z());
  return L;
}

struct PoseOnPath {
  Eigen::Vector3d body;
  double yaw;
};

std::vector<PoseOnPath> poses_along(const std::vector<Eigen::Vector3d>& path, const SscDatasetOptions& o, Rng& rng) {
  std::vector<double> s(path.size(), 0.0);
  for (std::size_t i = 1; i < path.size(); ++i) s[i] = s[i - 1] + (path[i] - path[i - 1]).norm();
  std::vector<PoseOnPath> poses;
  const int n = o.frames_per_world;
  for (int f = 0; f < n; ++f) {
    // Evenly spread, the last one short of the goal so the camera still sees something ahead.
    const double at = s.back() * (n == 1 ? 0.0 : 0.9 * f / (n - 1));
    std::size_t i = static_cast<std::size_t>(std::lower_bound(s.begin(), s.end(), at) - s.begin());
    i = std::min(i, path.size() - 1);
    // Heading: towards the path point look_ahead further on (the BFS path is a staircase).
    std::size_t j = i;
    while (j + 1 < path.size() && s[j] - s[i] < o.look_ahead) ++j;
    Eigen::Vector3d dir = path[j] - path[i];
    if (j == i) dir = path[i] - path[std::max<std::size_t>(i, 1) - 1];
    const double heading = std::hypot(dir.x(), dir.y()) > 1e-9 ? std::atan2(dir.y(), dir.x()) : 0.0;
    poses.push_back({path[i], heading + rng.uniform(-o.yaw_jitter, o.yaw_jitter)});
  }
  return poses;
}

}  // namespace

std::vector<SscFrame> make_ssc_sequence(const World& world, const SscDatasetOptions& options, std::uint64_t seed) {
  if (Status s = options.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "make_ssc_sequence");
  const SscGrid& g = options.grid;
  WorldParams wp;  // the body and ceiling of the path proof the generator used
  const PathProof proof = prove_path(world, wp.robot, wp.ceiling, wp.proof_resolution);
  if (!proof.found || proof.path.empty())
    throw Error(ErrorCode::InvalidArgument, "make_ssc_sequence: the world has no path from start to goal");
  Rng rng(seed);
  const std::vector<PoseOnPath> poses = poses_along(proof.path, options, rng);

  const WorldLattice L = make_lattice(world, options);
  Aabb region;
  region.min = L.origin;
  region.max = L.origin + L.res * Eigen::Vector3d(L.nx, L.ny, L.nz);
  const VoxelGrid classes = world.voxelize(L.res, region, VoxelRule::Overlap);
  if (classes.nx != L.nx || classes.ny != L.ny || classes.nz != L.nz)
    throw Error(ErrorCode::Internal, "make_ssc_sequence: voxelised lattice does not match");

  std::vector<std::uint8_t> ever_seen(L.count(), 0);
  DepthCameraOptions cam_opts = options.camera;
  cam_opts.seed = derive_seed(seed, 1);
  cam_opts.labels = true;
  DepthCamera camera(cam_opts);
  const CameraIntrinsics& K = cam_opts.intrinsics;
  const double step = 0.5 * L.res;
  std::vector<Eigen::Vector3d> sub;
  for (int m = 0; m < 8; ++m)
    sub.emplace_back(((m & 1) ? 0.25 : -0.25) * g.voxel_size, ((m & 2) ? 0.25 : -0.25) * g.voxel_size,
                     ((m & 4) ? 0.25 : -0.25) * g.voxel_size);

  std::vector<SscFrame> frames(poses.size());
  DepthFrame df;
  for (std::size_t f = 0; f < poses.size(); ++f) {
    SscFrame& out = frames[f];
    out.body = Pose::from_xyz_yaw(poses[f].body, poses[f].yaw);
    out.local_to_world =
        Pose::from_xyz_yaw(Eigen::Vector3d(poses[f].body.x(), poses[f].body.y(), 0.0), poses[f].yaw);
    const Pose world_to_local = out.local_to_world.inverse();
    camera.render(world, out.body, df);
    const Eigen::Vector3d eye = df.camera_to_world.translation;
    out.input.assign(g.count(), 0);
    out.occluded.assign(g.count(), 1);
    const Eigen::Vector3d lim_max = g.lim_min + g.voxel_size * Eigen::Vector3d(g.nx, g.ny, g.nz);
    for (int v = 0; v < df.depth.height; v += options.ray_stride)
      for (int u = 0; u < df.depth.width; u += options.ray_stride) {
        const double d = df.depth.at(u, v);
        const bool hit = d > 0.0;
        const Eigen::Vector3d ray_c = K.ray(u, v);
        const double depth = hit ? d : cam_opts.max_depth;
        // 0.1 mm past the surface: a point on a face that lies on a voxel plane (the floor, a box
        // top) belongs to the solid's voxel, as the Overlap rule labels it.
        const Eigen::Vector3d end = df.camera_to_world.apply(ray_c * (hit ? d + 1e-4 / ray_c.norm() : depth));
        // Visibility: every voxel the ray crosses and the one it hits, on the world lattice (for
        // the other frames) and exactly in this frame's grid.
        const Eigen::Vector3d delta = end - eye;
        const Eigen::Vector3d eye_l = world_to_local.apply(eye), delta_l = world_to_local.rotation * delta;
        const int steps = static_cast<int>(std::ceil(delta.norm() / step));
        for (int s = 0; s <= steps; ++s) {
          const double t = static_cast<double>(s) / std::max(steps, 1);
          std::size_t idx;
          if (L.index(eye + delta * t, idx)) ever_seen[idx] = 1;
          const Eigen::Vector3d q = (eye_l + delta_l * t - g.lim_min) / g.voxel_size;
          if ((q.array() >= 0.0).all() && q.x() < g.nx && q.y() < g.ny && q.z() < g.nz)
            out.occluded[g.index(static_cast<int>(q.x()), static_cast<int>(q.y()), static_cast<int>(q.z()))] = 0;
        }
        if (!hit) continue;
        const Eigen::Vector3d p = world_to_local.apply(end);
        if ((p.array() < g.lim_min.array()).any() || (p.array() >= lim_max.array()).any()) continue;
        const double range = (end - eye).norm();
        out.scan.insert(out.scan.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()),
                                         static_cast<float>(p.z()), static_cast<float>(range / 10.0)});
        out.point_labels.push_back(static_cast<std::uint32_t>(df.labels[static_cast<std::size_t>(v) * df.depth.width + u]));
        const Eigen::Vector3d q = (p - g.lim_min) / g.voxel_size;
        const int i = std::clamp(static_cast<int>(q.x()), 0, g.nx - 1), j = std::clamp(static_cast<int>(q.y()), 0, g.ny - 1),
                  k = std::clamp(static_cast<int>(q.z()), 0, g.nz - 1);
        out.input[g.index(i, j, k)] = 1;
      }
    // Labels; invalid after the last frame.
    out.labels.assign(g.count(), 0);
    for (int i = 0; i < g.nx; ++i)
      for (int j = 0; j < g.ny; ++j)
        for (int k = 0; k < g.nz; ++k) {
          const Eigen::Vector3d w = out.local_to_world.apply(g.centre(i, j, k));
          const std::size_t c = g.index(i, j, k);
          std::size_t idx;
          // Below z = 0 is floor (the Overlap rule's floor); obstacles win over it.
          SemanticClass cls = w.z() < 0.0 ? SemanticClass::Floor : SemanticClass::Empty;
          for (const Eigen::Vector3d& d : sub) {
            if (!L.index(out.local_to_world.apply(g.centre(i, j, k) + d), idx)) continue;
            const SemanticClass c2 = classes.cls[idx];
            if (c2 != SemanticClass::Empty && c2 != SemanticClass::Floor) {
              cls = c2;
              break;
            }
          }
          out.labels[c] = static_cast<std::uint16_t>(cls);
        }
  }
  for (SscFrame& out : frames) {
    // Seen by this frame (exact), or by any frame through the world lattice: the lattices are
    // rotated against each other, so a voxel counts when one of 8 points inside it is seen.
    out.invalid = out.occluded;
    for (int i = 0; i < g.nx; ++i)
      for (int j = 0; j < g.ny; ++j)
        for (int k = 0; k < g.nz; ++k) {
          if (!out.invalid[g.index(i, j, k)]) continue;
          for (const Eigen::Vector3d& d : sub) {
            std::size_t s;
            if (L.index(out.local_to_world.apply(g.centre(i, j, k) + d), s) && ever_seen[s]) {
              out.invalid[g.index(i, j, k)] = 0;
              break;
            }
          }
        }
  }
  return frames;
}

namespace {

std::string json_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out;
}

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out.flush()) throw Error(ErrorCode::IoError, "cannot write " + path.string());
}

}  // namespace

SscDatasetSummary write_ssc_dataset(const std::string& out_dir, const SscDatasetOptions& options,
                                    const std::function<void(int, int)>& progress) {
  namespace fs = std::filesystem;
  if (Status s = options.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message(), "write_ssc_dataset");
  const SscGrid& g = options.grid;
  const ssc::kitti::GridSize gs{g.nx, g.ny, g.nz};
  SscDatasetSummary sum;
  const int total = static_cast<int>(options.kinds.size()) * options.worlds_per_kind;
  std::ostringstream seqs;
  double occupied = 0, valid = 0, invalid = 0;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw Error(ErrorCode::IoError, "cannot create " + out_dir + ": " + ec.message());
  int seq = 0;
  for (WorldKind kind : options.kinds)
    for (int w = 0; w < options.worlds_per_kind; ++w, ++seq) {
      const std::uint64_t world_seed = options.first_seed + static_cast<std::uint64_t>(w);
      const World world = generate_world(kind, world_seed);
      const auto frames = make_ssc_sequence(world, options, derive_seed(world_seed, 0x55c));
      char name[24];
      std::snprintf(name, sizeof name, "%02d", seq);
      const fs::path dir = fs::path(out_dir) / "sequences" / name;
      fs::create_directories(dir / "velodyne", ec);
      fs::create_directories(dir / "voxels", ec);
      fs::create_directories(dir / "labels", ec);
      if (ec) throw Error(ErrorCode::IoError, "cannot create " + dir.string() + ": " + ec.message());
      std::ostringstream poses;
      for (std::size_t f = 0; f < frames.size(); ++f) {
        char stem[24];
        std::snprintf(stem, sizeof stem, "%06zu", f);
        const SscFrame& fr = frames[f];
        ssc::kitti::write_scan((dir / "velodyne" / (std::string(stem) + ".bin")).string(), fr.scan);
        ssc::kitti::write_point_labels((dir / "labels" / (std::string(stem) + ".label")).string(), fr.point_labels);
        const std::string vox = (dir / "voxels" / stem).string();
        ssc::kitti::write_bits(vox + ".bin", fr.input, gs);
        ssc::kitti::write_labels(vox + ".label", fr.labels, gs);
        ssc::kitti::write_bits(vox + ".invalid", fr.invalid, gs);
        ssc::kitti::write_bits(vox + ".occluded", fr.occluded, gs);
        const Pose& P = fr.local_to_world;
        char line[256];
        std::snprintf(line, sizeof line, "%.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n",
                      P.rotation(0, 0), P.rotation(0, 1), P.rotation(0, 2), P.translation.x(), P.rotation(1, 0),
                      P.rotation(1, 1), P.rotation(1, 2), P.translation.y(), P.rotation(2, 0), P.rotation(2, 1),
                      P.rotation(2, 2), P.translation.z());
        poses << line;
        for (std::size_t c = 0; c < g.count(); ++c) {
          if (fr.invalid[c]) {
            ++invalid;
          } else {
            ++valid;
            if (fr.labels[c] != 0) ++occupied;
          }
        }
        ++sum.frames;
      }
      write_text(dir / "poses.txt", poses.str());
      const bool val = options.val_every > 0 && seq % options.val_every == options.val_every - 1;
      (val ? sum.val_sequences : sum.train_sequences)++;
      seqs << (seq ? ",\n" : "\n") << "    {\"sequence\": \"" << name << "\", \"world\": \"" << to_string(kind)
           << "\", \"seed\": " << world_seed << ", \"split\": \"" << (val ? "val" : "train")
           << "\", \"frames\": " << frames.size() << ", \"world_hash\": \"" << std::hex << world.hash() << std::dec
           << "\"}";
      ++sum.sequences;
      if (progress) progress(seq + 1, total);
    }
  sum.occupied_fraction = valid > 0 ? occupied / valid : 0.0;
  sum.invalid_fraction = valid + invalid > 0 ? invalid / (valid + invalid) : 0.0;
  std::ostringstream js;
  js << "{\n  \"format\": \"henav-ssc-dataset 1\",\n  \"layout\": \"SemanticKITTI (sequences/SS/{velodyne,voxels})\",\n"
     << "  \"frame\": \"" << json_escape("robot-local: origin at the robot x, y and floor z = 0, x forward, y left, z up")
     << "\",\n  \"grid\": [" << g.nx << ", " << g.ny << ", " << g.nz << "],\n  \"voxel_size\": " << g.voxel_size
     << ",\n  \"lim_min\": [" << g.lim_min.x() << ", " << g.lim_min.y() << ", " << g.lim_min.z() << "],\n"
     << "  \"classes\": [\"empty\", \"floor\", \"wall\", \"pillar\", \"ring\", \"barrier\", \"trunk\", \"canopy\"],\n"
     << "  \"camera_noise_stddev\": " << options.camera.noise_stddev << ",\n  \"ray_stride\": " << options.ray_stride
     << ",\n  \"sequences\": [" << seqs.str() << "\n  ]\n}\n";
  write_text(fs::path(out_dir) / "dataset.json", js.str());
  return sum;
}

}  // namespace henav::sim
