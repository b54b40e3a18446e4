#pragma once
// PlanningProblem: what every planner stage consumes (conventions.md §8): a start state, a goal,
// the robot's limits and body, and the narrow map interface. Plain data; validate() reports the
// first bad field without throwing. Also the per-sample path type and the metric ground/aerial
// classifier shared by the front end, the back end and the trial harness.
//
// Frames: world z up, floor at z = floor_height (0 by default). Positions are the robot BODY
// CENTRE, so a robot standing on the floor has z = floor_height + body.half_height() (0.1 m for
// the default 0.4 x 0.4 x 0.2 m box).
#include <optional>

#include <Eigen/Core>

#include "henav/core/robot_body.hpp"
#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/map/occupancy_query.hpp"
#include "henav/plan/status.hpp"

namespace henav::plan {

struct State {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  // body centre, m
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  // m/s
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  // m/s^2
  Mode mode = Mode::Ground;
  // Heading (rad, about z) for a ground robot at rest. Ignored when the robot moves (the heading
  // is then the velocity direction) and in the air. Empty: unknown, any first heading is free.
  std::optional<double> yaw;
};

struct Goal {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  // body centre, m
  double tolerance = 0.3;                       // m, Euclidean distance accepted as "reached"
  // Mode required at the goal. Empty: taken from p.z with GroundJudge::classify. A Ground goal
  // has its z snapped to the ground height (so a 2D nav goal with z = 0 works, ego-planner#97).
  std::optional<Mode> mode;
};

// Defaults are HE-Nav's manager values (planner-spec.md §2.0); max_jerk is unused upstream and
// used here only by back ends that enforce it.
struct RobotLimits {
  double max_vel = 2.0;   // m/s
  double max_acc = 3.0;   // m/s^2
  double max_jerk = 4.0;  // m/s^3
  HENAV_API Status validate() const;
};

struct PlanningProblem {
  State start;
  Goal goal;
  RobotLimits limits;
  RobotBody body;
  const map::OccupancyQuery* map = nullptr;  // not owned; must outlive the call
  // Checks for NaN/inf, a null map, bad limits and body; the message names the field.
  HENAV_API Status validate() const;
};

// One sample of a planned path. yaw is the heading (velocity direction on the ground, kept
// through turns in place; for aerial samples the velocity direction, or the last one at hover).
struct PathSample {
  double t = 0.0;  // s from the path start
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Mode mode = Mode::Ground;
  double yaw = 0.0;
};

// Metric ground/aerial classification of a body-centre height (planner-spec item 2b). Fixes
// HE-Nav's bug of comparing a grid index with the metre threshold: everything here is metres.
struct GroundJudge {
  double ground_height = 0.1;  // body-centre z on the floor (floor + body half height)
  double threshold = 0.1;      // m above ground_height: higher is aerial (TABV/HE-Nav ground_judge)
  double hysteresis = 0.02;    // m: an aerial robot counts as ground again only below threshold - hysteresis

  Mode classify(double z) const { return z - ground_height > threshold ? Mode::Aerial : Mode::Ground; }
  Mode classify(double z, Mode previous) const {
    const double rel = z - ground_height;
    if (previous == Mode::Aerial) return rel < threshold - hysteresis ? Mode::Ground : Mode::Aerial;
    return rel > threshold ? Mode::Aerial : Mode::Ground;
  }
};

}  // namespace henav::plan
