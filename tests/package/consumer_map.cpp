// Built against an installed henav with `find_package(henav COMPONENTS map)`.
#include <cstdio>
#include <vector>

#include <henav/map/local_map.hpp>
#include <henav/version.hpp>

int main() {
  henav::map::LocalMap map;  // 0.1 m cells around the origin
  const std::vector<Eigen::Vector3d> cloud = {{2.0, 0.0, 1.0}, {2.0, 0.1, 1.0}};
  // Log-odds fusion: a cell becomes Occupied after a few consistent hits (p_hit 0.65, p_occ 0.80).
  for (int i = 0; i < 5; ++i) map.insert_point_cloud(cloud, Eigen::Vector3d(0.0, 0.0, 1.0));
  const bool hit = map.is_occupied(Eigen::Vector3d(2.0, 0.0, 1.0));
  const bool clear = map.state(Eigen::Vector3d(1.0, 0.0, 1.0)) == henav::map::CellState::Free;
  std::printf("henav %s: hit %d clear %d\n", henav::kVersionString, hit, clear);
  return hit && clear ? 0 : 1;
}
