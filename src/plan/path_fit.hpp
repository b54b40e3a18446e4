#pragma once
// Turning a front-end path into B-spline control points, shared by AgPlanner and the esdf
// baseline (internal to henav::plan).
#include <vector>

#include <Eigen/Core>

#include "henav/plan/bspline.hpp"
#include "henav/plan/hybrid_astar.hpp"
#include "henav/plan/problem.hpp"

namespace henav::plan::detail {

// The floor is a hard limit: ground control points sit at ground_z and no control point goes
// below it, so (convex hull) no point of the B-spline does. The map's floor is not inflated and
// the body check shrinks the body by 1 mm, so a take-off/landing span dipping a fraction of a
// millimetre below ground_z would pass the map check yet touch the true floor.
void hold_floor(Eigen::MatrixXd& q, const std::vector<Mode>& modes, double ground_z);

struct PathFit {
  Eigen::MatrixXd q;
  double ts = 0.0;
  std::vector<Mode> modes;  // per control point
  BoundaryDerivatives bd;
};

// Which samples are put on the floor before the fit (hold_floor fixes the control points after).
enum class SnapGround { EndOnly, EverySample };

// n = max(min_segments, ceil(T / ts_max)) equal steps ts = T / n, least-squares cubic through the
// n + 1 samples with the path's boundary derivatives; control point i takes the mode of sample
// i - 1 (the end sample takes the last node's mode: a landing segment is flown but ends on the
// ground), ground points at ground_z. Needs a path with segments.
PathFit fit_front_end_path(const SearchResult& r, double ts_max, int min_segments, double ground_z, SnapGround snap);

}  // namespace henav::plan::detail
