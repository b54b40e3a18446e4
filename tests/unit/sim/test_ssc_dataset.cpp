#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "henav/core/error.hpp"
#include "henav/sim/rng.hpp"
#include "henav/sim/ssc_dataset.hpp"
#include "henav/sim/world_gen.hpp"
#include "henav/ssc/kitti_io.hpp"

namespace fs = std::filesystem;
using namespace henav;
using namespace henav::sim;

namespace {
SscDatasetOptions small_options() {
  SscDatasetOptions o;
  o.kinds = {WorldKind::Room};
  o.worlds_per_kind = 1;
  o.frames_per_world = 3;
  o.ray_stride = 4;
  return o;
}
}  // namespace

TEST(PathProof, PathRunsFromStartToGoalThroughFreeCells) {
  const World w = generate_world(WorldKind::Room, 3);
  const WorldParams p;
  const PathProof proof = prove_path(w, p.robot, p.ceiling, p.proof_resolution);
  ASSERT_TRUE(proof.found);
  ASSERT_EQ(static_cast<int>(proof.path.size()), proof.path_cells);
  EXPECT_LT((proof.path.front() - w.start()).head<2>().norm(), 0.08);
  EXPECT_LT((proof.path.back() - w.goal()).head<2>().norm(), 0.08);
  EXPECT_NEAR(proof.path.front().z(), p.robot.half_height(), 1e-9);
  for (std::size_t i = 1; i < proof.path.size(); ++i)
    EXPECT_NEAR((proof.path[i] - proof.path[i - 1]).norm(), p.proof_resolution, 1e-9) << i;
  int colliding = 0;
  for (const auto& q : proof.path) colliding += w.collides(p.robot, Pose::from_xyz_yaw(q, 0.0));
  EXPECT_EQ(colliding, 0);
}

TEST(SscDataset, FramesAreConsistent) {
  const World w = generate_world(WorldKind::Room, 1000);
  const SscDatasetOptions o = small_options();
  const auto frames = make_ssc_sequence(w, o, 7);
  ASSERT_EQ(frames.size(), 3u);
  for (const SscFrame& f : frames) {
    ASSERT_EQ(f.labels.size(), o.grid.count());
    ASSERT_EQ(f.input.size(), o.grid.count());
    ASSERT_FALSE(f.scan.empty());
    ASSERT_EQ(f.scan.size() % 4, 0u);
    ASSERT_EQ(f.point_labels.size() * 4, f.scan.size());
    // A point's class is the class of the voxel it falls in (or a neighbour's at a surface).
    std::size_t agree = 0;
    for (std::size_t n = 0; n < f.point_labels.size(); ++n) {
      const Eigen::Vector3d q = (Eigen::Vector3d(f.scan[4 * n], f.scan[4 * n + 1], f.scan[4 * n + 2]) - o.grid.lim_min) /
                                o.grid.voxel_size;
      const std::size_t c = o.grid.index(static_cast<int>(q.x()), static_cast<int>(q.y()), static_cast<int>(q.z()));
      agree += f.labels[c] == f.point_labels[n];
    }
    EXPECT_GT(static_cast<double>(agree) / f.point_labels.size(), 0.9);
    std::size_t input = 0, input_labelled = 0, input_invalid = 0, occluded_not_invalid = 0, seen = 0;
    for (std::size_t c = 0; c < o.grid.count(); ++c) {
      if (f.input[c]) {
        ++input;
        input_labelled += f.labels[c] != 0;
        input_invalid += f.invalid[c];
      }
      if (f.invalid[c] && !f.occluded[c]) ++occluded_not_invalid;  // seen now but never seen: impossible
      seen += !f.occluded[c];
    }
    EXPECT_GT(input, 200u);
    // The camera's points land on surfaces: their voxels carry a class.
    EXPECT_GT(static_cast<double>(input_labelled) / input, 0.95);
    EXPECT_LT(static_cast<double>(input_invalid) / input, 0.05);
    EXPECT_EQ(occluded_not_invalid, 0u);
    EXPECT_GT(seen, o.grid.count() / 20);
    // The floor is the voxels below z = 0 (layers 0 and 1 of the robot-local grid).
    std::size_t floor_low = 0, floor_high = 0;
    const auto floor = static_cast<std::uint16_t>(SemanticClass::Floor);
    for (int i = 0; i < o.grid.nx; ++i)
      for (int j = 0; j < o.grid.ny; ++j) {
        floor_low += f.labels[o.grid.index(i, j, 1)] == floor;
        for (int k = 2; k < o.grid.nz; ++k) floor_high += f.labels[o.grid.index(i, j, k)] == floor;
      }
    EXPECT_GT(floor_low, static_cast<std::size_t>(o.grid.nx * o.grid.ny / 2));
    EXPECT_EQ(floor_high, 0u);
  }
  // The other viewpoints of the sequence see voxels a frame's own camera does not.
  std::size_t gained = 0;
  for (const SscFrame& f : frames)
    for (std::size_t c = 0; c < o.grid.count(); ++c) gained += !f.invalid[c] && f.occluded[c];
  EXPECT_GT(gained, 100u);
}

TEST(SscDataset, DeterministicAndSeeded) {
  const World w = generate_world(WorldKind::Corridor, 1001);
  const SscDatasetOptions o = small_options();
  const auto a = make_ssc_sequence(w, o, 11), b = make_ssc_sequence(w, o, 11), c = make_ssc_sequence(w, o, 12);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t f = 0; f < a.size(); ++f) {
    EXPECT_EQ(a[f].scan, b[f].scan);
    EXPECT_EQ(a[f].labels, b[f].labels);
    EXPECT_EQ(a[f].invalid, b[f].invalid);
  }
  EXPECT_NE(a[1].scan, c[1].scan);  // another seed, another yaw jitter
}

TEST(SscDataset, WritesSemanticKittiLayout) {
  const fs::path dir = fs::temp_directory_path() / "henav_ssc_dataset_test";
  fs::remove_all(dir);
  SscDatasetOptions o = small_options();
  o.frames_per_world = 2;
  int calls = 0;
  const SscDatasetSummary s = write_ssc_dataset(dir.string(), o, [&](int done, int total) {
    ++calls;
    EXPECT_EQ(total, 1);
    EXPECT_EQ(done, 1);
  });
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(s.sequences, 1);
  EXPECT_EQ(s.frames, 2);
  EXPECT_GT(s.occupied_fraction, 0.0);
  EXPECT_GT(s.invalid_fraction, 0.0);
  const ssc::kitti::GridSize gs{o.grid.nx, o.grid.ny, o.grid.nz};
  const fs::path vox = dir / "sequences" / "00" / "voxels";
  const auto labels = ssc::kitti::read_labels((vox / "000001.label").string(), gs);
  const auto invalid = ssc::kitti::read_bits((vox / "000001.invalid").string(), gs);
  const auto input = ssc::kitti::read_bits((vox / "000001.bin").string(), gs);
  const auto frames = make_ssc_sequence(generate_world(WorldKind::Room, o.first_seed), o,
                                        derive_seed(o.first_seed, 0x55c));
  EXPECT_EQ(labels, frames[1].labels);
  EXPECT_EQ(invalid, frames[1].invalid);
  EXPECT_EQ(input, frames[1].input);
  EXPECT_EQ(ssc::kitti::read_scan((dir / "sequences" / "00" / "velodyne" / "000001.bin").string()), frames[1].scan);
  EXPECT_EQ(ssc::kitti::read_point_labels((dir / "sequences" / "00" / "labels" / "000001.label").string()),
            frames[1].point_labels);
  EXPECT_TRUE(fs::exists(dir / "dataset.json"));
  EXPECT_TRUE(fs::exists(dir / "sequences" / "00" / "poses.txt"));
  fs::remove_all(dir);
}

TEST(SscDataset, BadOptionsThrow) {
  SscDatasetOptions o = small_options();
  o.frames_per_world = 0;
  EXPECT_THROW(make_ssc_sequence(generate_world(WorldKind::Room, 1), o, 1), Error);
  o = small_options();
  o.grid.nx = 3;
  o.grid.ny = 1;
  o.grid.nz = 1;
  EXPECT_THROW(write_ssc_dataset("/tmp/henav_never", o), Error);
  o = small_options();
  o.kinds = {WorldKind::Custom};
  EXPECT_FALSE(o.validate());
}
