#pragma once
// Seeded world generators: the HE-Nav square room (planner-spec.md §5.1), the paper's corridor
// and a forest. The same (kind, seed, params) gives the same world everywhere; each world is
// proven passable for the robot (see prove_path) or redrawn with a derived seed.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "henav/core/robot_body.hpp"
#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/sim/world.hpp"

namespace henav::sim {

// Obstacle heights: most in [height_min, height_max]; a fraction `tall_fraction` in
// [tall_height_min, tall_height_max], too tall to fly over under the 2.5 m ceiling.
struct HENAV_API HeightParams {
  double height_min = 0.8;
  double height_max = 2.0;
  double tall_fraction = 0.15;
  double tall_height_min = 2.6;
  double tall_height_max = 4.5;
  Status validate(const char* owner) const;
};

struct HENAV_API RingParams {
  int count = 20;
  double radius_min = 0.4;  // radius = centre height, so rings stand on the floor (original)
  double radius_max = 1.0;
  double yaw_max = 0.5;        // yaw ~ U[-yaw_max, yaw_max] about z (original)
  double tube_radius = 0.05;   // the original is a line of points; we give it a thin tube
  Status validate(const char* owner) const;
};

// 20 x 20 x 5 m centred on the origin (x, y), floor at z = 0.
struct HENAV_API RoomParams {
  double size_x = 20.0;
  double size_y = 20.0;
  double size_z = 5.0;
  int obstacles = 80;                // walls and pillars (original p_num = 80)
  double pillar_width_min = 0.8;     // square pillars, axis-aligned (original lower/upper_rad)
  double pillar_width_max = 1.2;
  double wall_fraction = 0.3;        // share of elongated, randomly yawed walls
  double wall_length_min = 1.5;
  double wall_length_max = 3.0;
  double wall_thickness_min = 0.2;
  double wall_thickness_max = 0.4;
  HeightParams heights{};
  RingParams rings{};
  bool barrier = true;               // full-width wall across the room at x = 0 (original)
  double barrier_height = 1.5;
  double barrier_thickness = 0.25;
  double start_x = -8.0;             // start (-8, 0), as the original launch file
  double start_y = 0.0;
  double goal_x = 8.0;               // goal (8, y), y ~ U[-goal_y_max, goal_y_max]
  double goal_y_max = 6.0;
  Status validate() const;
};

// 30 m long (along x) x 3 m wide x 5 m, centred on the origin; side walls along y = +-1.5.
struct HENAV_API CorridorParams {
  double length = 30.0;
  double width = 3.0;
  double size_z = 5.0;
  int walls = 60;                    // interior walls (the paper's corridor: 60 walls, 10 rings)
  double wall_length_min = 0.4;      // across the corridor
  double wall_length_max = 1.4;
  double wall_thickness_min = 0.1;
  double wall_thickness_max = 0.3;
  double wall_yaw_max = 0.3;         // deviation from perpendicular to the corridor
  HeightParams heights{0.3, 1.8, 0.08, 2.6, 5.0};
  RingParams rings{10, 0.4, 1.0, 0.5, 0.05};
  bool side_walls = true;            // two full-length walls, 0.1 m thick, inside the bounds
  double start_margin = 1.0;         // start at x = -length/2 + margin, goal at +length/2 - margin
  Status validate() const;
};

// 20 x 20 x 5 m of trees: a vertical trunk cylinder topped by a canopy sphere.
struct HENAV_API ForestParams {
  double size_x = 20.0;
  double size_y = 20.0;
  double size_z = 5.0;
  int trees = 200;  // occludes about two thirds of the above-floor view from the start (docs/sim.md)
  double trunk_radius_min = 0.1;
  double trunk_radius_max = 0.25;
  double trunk_height_min = 1.6;     // canopy centre height
  double trunk_height_max = 3.5;
  double canopy_radius_min = 0.6;
  double canopy_radius_max = 1.2;
  double start_x = -8.0;
  double start_y = 0.0;
  double goal_x = 8.0;
  double goal_y_max = 6.0;
  Status validate() const;
};

struct HENAV_API WorldParams {
  RoomParams room{};
  CorridorParams corridor{};
  ForestParams forest{};
  RobotBody robot{};              // the body the path proof is made for
  double clearance = 1.0;         // no obstacle AABB within this xy distance of start and goal
  double ceiling = 2.5;           // flight ceiling of the path proof (planner-spec §2.0)
  double proof_resolution = 0.1;  // voxel size of the path proof
  bool prove_path = true;
  int max_reseeds = 200;          // generate_world throws InvalidArgument after this many
  Status validate() const;
};

struct PathProof {
  bool found = false;
  int path_cells = 0;      // cells on the shortest 6-connected path (0 when not found)
  long expanded = 0;       // cells popped by the BFS
  // Body-centre positions of that path from start to goal (cell centres in xy, the body resting
  // on the cell's bottom layer in z); where several shortest paths exist, the lowest is taken.
  std::vector<Eigen::Vector3d> path;
};

// Is there a collision-free path for `robot` from start to goal? The world is voxelised (Overlap
// rule) between z = 0 and `ceiling`, obstacles are inflated by the robot's footprint radius in
// xy and by its height in z, and a BFS runs over body positions (flying allowed).
HENAV_API PathProof prove_path(const World& world, const RobotBody& robot, double ceiling = 2.5,
                               double resolution = 0.1);

// Throws henav::Error(InvalidArgument) when params are invalid, kind is Custom, or no passable
// world is found within max_reseeds redraws.
HENAV_API World generate_world(WorldKind kind, std::uint64_t seed, const WorldParams& params = {});

}  // namespace henav::sim
