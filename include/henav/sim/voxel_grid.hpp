#pragma once
// A dense grid of semantic classes (Empty = free), the simulator's ground truth for training
// and for the generator's path proof.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "henav/core/types.hpp"
#include "henav/export.hpp"
#include "henav/sim/semantic.hpp"

namespace henav::sim {

// Centre: a voxel is occupied when its centre is inside a primitive (or below the floor).
// Overlap: when a primitive (or the solid below z = 0) meets the voxel's interior.
enum class VoxelRule : std::uint8_t { Centre = 0, Overlap };

struct HENAV_API VoxelGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // min corner of voxel (0, 0, 0)
  double resolution = 0.1;
  int nx = 0;
  int ny = 0;
  int nz = 0;
  std::vector<SemanticClass> cls;  // x fastest, then y, then z

  std::size_t index(int i, int j, int k) const {
    return (static_cast<std::size_t>(k) * ny + j) * nx + i;
  }
  bool in_range(int i, int j, int k) const { return i >= 0 && j >= 0 && k >= 0 && i < nx && j < ny && k < nz; }
  SemanticClass at(int i, int j, int k) const { return cls[index(i, j, k)]; }
  bool occupied(int i, int j, int k) const { return at(i, j, k) != SemanticClass::Empty; }
  Eigen::Vector3d centre(int i, int j, int k) const {
    return origin + resolution * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
  }
  Aabb voxel_box(int i, int j, int k) const;
  std::size_t count_occupied() const;
  std::size_t count(SemanticClass c) const;
};

}  // namespace henav::sim
