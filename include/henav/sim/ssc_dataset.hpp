#pragma once
// Scene-completion training data made by the simulator (issue 6 §3), in SemanticKITTI's layout
// so the same loader reads it and the real dataset:
//
//   OUT/dataset.json                     options, seeds, class names, grid, split
//   OUT/sequences/SS/poses.txt           per frame: the local frame -> world, 3 x 4 row-major
//   OUT/sequences/SS/velodyne/FFFFFF.bin the camera's points in the local frame, float32 x, y, z, r
//   OUT/sequences/SS/labels/FFFFFF.label the class of each point (uint32, the camera's label image)
//   OUT/sequences/SS/voxels/FFFFFF.bin       input occupancy (the scan voxelised), bit-packed
//   OUT/sequences/SS/voxels/FFFFFF.label     ground truth, uint16 henav class ids (sim::SemanticClass)
//   OUT/sequences/SS/voxels/FFFFFF.invalid   1 = no viewpoint of the sequence saw the voxel
//   OUT/sequences/SS/voxels/FFFFFF.occluded  1 = this frame's camera did not see the voxel
//
// One sequence = one seeded world. Frames are poses along the world's path proof (the BFS path
// the generator proved, see prove_path), looking along the path with a seeded yaw jitter. The
// local frame is the robot-local LBSCNet frame (tools/lbscnet/configs.py ROBOT_LOCAL): origin at
// the robot's x, y and the world floor's z = 0, x forward (yaw-aligned), y left, z up. Voxel
// order is SemanticKITTI's flat x-y-z (z fastest). Labels: a voxel takes an obstacle class when
// one of 8 points inside it falls in a world voxel of that class (World::voxelize, Overlap rule,
// same resolution; the two lattices are rotated against each other); otherwise voxels below
// z = 0 are Floor (layers 0 and 1 of ROBOT_LOCAL), the rest Empty. Scan points are placed 0.1 mm
// past the surface they hit, so a point on a face lying on a voxel plane (the floor, a box top)
// falls in the solid's voxel. Remission r = range / 10 (as the parity fixtures use). "Seen" = crossed or
// hit by a camera ray (every ray_stride-th pixel; rays without a return count up to max_depth):
// exactly in the frame's own grid (occluded), and for the other frames of the sequence through a
// world-aligned lattice, where a local voxel is seen when one of 8 points inside it is.
// The labels are the classes directly (no learning map), 255 is not used.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "henav/core/status.hpp"
#include "henav/core/types.hpp"
#include "henav/export.hpp"
#include "henav/sim/depth_camera.hpp"
#include "henav/sim/world.hpp"

namespace henav::sim {

struct HENAV_API SscGrid {
  int nx = 64, ny = 96, nz = 32;  // ROBOT_LOCAL: 6.4 m ahead, 9.6 m wide, 3.2 m high
  double voxel_size = 0.1;
  Eigen::Vector3d lim_min = Eigen::Vector3d(0.0, -4.8, -0.2);  // outer corner of voxel (0, 0, 0), local frame
  std::size_t count() const { return static_cast<std::size_t>(nx) * ny * nz; }
  std::size_t index(int i, int j, int k) const { return (static_cast<std::size_t>(i) * ny + j) * nz + k; }
  Eigen::Vector3d centre(int i, int j, int k) const {
    return lim_min + voxel_size * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
  }
  Status validate() const;
};

struct HENAV_API SscDatasetOptions {
  std::vector<WorldKind> kinds{WorldKind::Room, WorldKind::Corridor, WorldKind::Forest};
  std::uint64_t first_seed = 1000;  // world seeds first_seed .. first_seed + worlds_per_kind - 1, per kind
  int worlds_per_kind = 4;
  int frames_per_world = 16;        // poses spread evenly along the path
  int val_every = 4;                // every val_every-th sequence is validation (0: none)
  SscGrid grid{};
  DepthCameraOptions camera{};
  int ray_stride = 2;               // pixels between visibility rays (both axes)
  double yaw_jitter = 0.35;         // rad, uniform +- around the path direction
  double look_ahead = 2.0;          // m along the path to the point the heading aims at
  Status validate() const;
};

struct SscFrame {
  Pose local_to_world;             // the local frame (yaw-aligned, on the floor)
  Pose body;                       // the robot body pose the camera rendered from
  std::vector<float> scan;         // x, y, z, r per point, local frame
  std::vector<std::uint32_t> point_labels;  // class per scan point
  std::vector<std::uint8_t> input;     // grid.count(), 0/1
  std::vector<std::uint16_t> labels;   // grid.count(), class ids
  std::vector<std::uint8_t> invalid;   // grid.count(), 0/1
  std::vector<std::uint8_t> occluded;  // grid.count(), 0/1
};

// The frames of one world. Deterministic for (world, options, seed).
HENAV_API std::vector<SscFrame> make_ssc_sequence(const World& world, const SscDatasetOptions& options,
                                                  std::uint64_t seed);

struct SscDatasetSummary {
  int sequences = 0;
  int frames = 0;
  int train_sequences = 0;
  int val_sequences = 0;
  double occupied_fraction = 0.0;  // of valid voxels
  double invalid_fraction = 0.0;
};

// Writes the whole dataset under out_dir (created). progress(done, total) after each sequence.
// Throws henav::Error(InvalidArgument) for bad options, IoError when a file cannot be written.
HENAV_API SscDatasetSummary write_ssc_dataset(const std::string& out_dir, const SscDatasetOptions& options,
                                              const std::function<void(int, int)>& progress = {});

}  // namespace henav::sim
