// Built against an installed henav with `find_package(henav)` and `henav::henav`.
#include <cstdio>

#include <henav/map/local_map.hpp>
#include <henav/sim/depth_camera.hpp>
#include <henav/sim/world_gen.hpp>
#include <henav/version.hpp>

int main() {
  const henav::sim::World world = henav::sim::generate_world(henav::sim::WorldKind::Room, 7);
  henav::sim::DepthCamera camera;
  const auto frame = camera.render(world, world.start_pose());
  henav::map::LocalMap map({}, world.start());
  const auto stats = map.insert_depth_image(frame.depth, camera.options().intrinsics, frame.camera_to_world);
  std::printf("henav %s: %zu obstacles, %zu rays fused\n", henav::kVersionString, world.obstacles().size(),
              stats.points_used);
  return stats.points_used > 0 ? 0 : 1;
}
