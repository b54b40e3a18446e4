#pragma once
// Synthetic HE-Nav-like active sets on the SemanticKITTI grid (256 x 256 x 32): a gently varying
// ground surface two voxels thick, two facades and box-shaped "cars", thinned at random to hit a
// target occupancy. Surface-like, so each site has ~8-20 active 3x3x3 neighbours (perf-baselines
// §2e measured 8.2 on a ray-cast scan and 19-22 on dilated ones).
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "henav/ssc/sparse_tensor.hpp"

namespace henav::ssc::bench {

inline std::vector<Coord> scene_coords(double occupancy, unsigned seed = 7) {
  const int X = 256, Y = 256, Z = 32;
  std::vector<unsigned char> occ(static_cast<std::size_t>(X) * Y * Z, 0);
  auto set = [&](int x, int y, int z) {
    if (x >= 0 && x < X && y >= 0 && y < Y && z >= 0 && z < Z) occ[(static_cast<std::size_t>(x) * Y + y) * Z + z] = 1;
  };
  std::mt19937 rng(seed);
  for (int x = 0; x < X; ++x)
    for (int y = 0; y < Y; ++y) {
      const int g = 9 + static_cast<int>(std::lround(1.5 * std::sin(x * 0.05) + std::cos(y * 0.07)));
      set(x, y, g);
      set(x, y, g + 1);
    }
  for (int x = 0; x < X; ++x)
    for (int z = 10; z < 28; ++z) {
      set(x, 30, z);
      set(x, 31, z);
      set(x, 225, z);
      set(x, 226, z);
    }
  std::uniform_int_distribution<int> px(0, X - 20), py(40, Y - 60);
  for (int c = 0; c < 60; ++c) {
    const int x0 = px(rng), y0 = py(rng);
    for (int x = x0; x < x0 + 20; ++x)
      for (int y = y0; y < y0 + 9; ++y)
        for (int z = 11; z < 18; ++z)
          if (x == x0 || x == x0 + 19 || y == y0 || y == y0 + 8 || z == 17) set(x, y, z);
  }
  std::vector<Coord> coords;
  for (int x = 0; x < X; ++x)
    for (int y = 0; y < Y; ++y)
      for (int z = 0; z < Z; ++z)
        if (occ[(static_cast<std::size_t>(x) * Y + y) * Z + z]) coords.push_back({0, x, y, z});
  const double have = static_cast<double>(coords.size()) / (static_cast<double>(X) * Y * Z);
  if (have > occupancy) {  // thin at random, keeping row order sorted like torch.unique
    std::bernoulli_distribution keep(occupancy / have);
    coords.erase(std::remove_if(coords.begin(), coords.end(), [&](const Coord&) { return !keep(rng); }), coords.end());
  }
  return coords;
}

inline std::shared_ptr<const CoordSet> scene(double occupancy, KeyMapKind kind = KeyMapKind::OpenAddressing) {
  return CoordSet::create(GridExtent{1, 256, 256, 32}, scene_coords(occupancy), kind);
}

}  // namespace henav::ssc::bench
