#pragma once
// Robot-body collision against the occupancy map, with exact box / cylinder geometry (FCL,
// private to henav::map). Occupied cells near the body become boxes of the cell size; contact
// closer than kContactTolerance is not a collision, so a body resting on the floor is free.
// Each call builds a few FCL objects (small allocations); use the map's inflated queries in
// the planner's inner loops and these for validation, the simulator and final checks.
#include "henav/core/robot_body.hpp"
#include "henav/core/types.hpp"
#include "henav/export.hpp"
#include "henav/map/local_map.hpp"
#include "henav/map/occupancy_query.hpp"

namespace henav::map {

inline constexpr double kContactTolerance = 1e-6;  // m

// Generic: checks the raw state() of every cell in the body's bounding box plus one cell
// (the lattice is anchored at query.bounds().min), so below-floor / above-ceiling cells count
// at cell granularity. Throws Error(InvalidInput) for a non-finite pose and
// Error(InvalidArgument) for an invalid body.
HENAV_API bool body_collides(const OccupancyQuery& query, const RobotBody& body, const Pose& body_pose,
                             Predictions predictions = Predictions::Include);
// LocalMap: the same for cells, plus the floor and ceiling as exact half-spaces.
HENAV_API bool body_collides(const LocalMap& map, const RobotBody& body, const Pose& body_pose,
                             Predictions predictions = Predictions::Include);

// Distance from the body to the nearest occupied cell (or floor / ceiling) within
// max_distance; returns max_distance when nothing is closer and 0 when the body collides.
HENAV_API double body_distance(const LocalMap& map, const RobotBody& body, const Pose& body_pose,
                               double max_distance, Predictions predictions = Predictions::Include);

}  // namespace henav::map
