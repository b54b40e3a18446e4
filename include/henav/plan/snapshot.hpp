#pragma once
// PlanSnapshot: one plan() call's inputs frozen, to search again offline (`henav replan`,
// docs/plan.md "Replaying a plan"). It holds the problem (start, goal, limits, body), the time
// of the call and the map as the planner saw it: for every cell of the map's bounds the state
// with and without predictions and the inflated answer with and without predictions, so every
// query inside the bounds answers as the source did. Outside the bounds: Unknown and not inflated,
// except below / above the bounds in z (Occupied, as LocalMap's floor and ceiling).
//
// File: little-endian, "HNPLSNAP", format version (u32), the fields in a fixed order, the cell
// bytes, then the CRC-32 of everything before it. load() checks all of it and throws
// Error(ParseError) naming what is wrong (or Error(IoError) when the file cannot be read).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "henav/export.hpp"
#include "henav/map/occupancy_query.hpp"
#include "henav/plan/problem.hpp"

namespace henav::plan {

class HENAV_API PlanSnapshot final : public map::OccupancyQuery {
 public:
  static constexpr std::uint32_t kFormatVersion = 1;

  // Queries problem.map over its bounds (about 2 M queries for a 12.8 x 12.8 x 3.2 m window at
  // 0.1 m). Throws Error(InvalidArgument) when the problem has no map or non-finite bounds.
  static PlanSnapshot capture(const PlanningProblem& problem, double time);
  static PlanSnapshot load(const std::string& path);
  // Throws Error(IoError) when the file cannot be written.
  void save(const std::string& path) const;

  // The captured problem with map = this snapshot (valid while the snapshot lives).
  PlanningProblem problem() const;
  double time() const { return time_; }
  Eigen::Vector3i dims() const { return {n_[0], n_[1], n_[2]}; }

  double resolution() const override { return res_; }
  Aabb bounds() const override { return bounds_; }
  map::CellState state(const Eigen::Vector3d& p, map::Predictions predictions = map::Predictions::Include) const override;
  bool is_occupied_inflated(const Eigen::Vector3d& p,
                            map::Predictions predictions = map::Predictions::Include) const override;
  bool ray_blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool inflated,
                   map::Predictions predictions = map::Predictions::Include,
                   Eigen::Vector3d* hit = nullptr) const override;
  // Cells whose state differs with and without predictions (the network's cells).
  std::size_t predicted_cells() const;

 private:
  PlanSnapshot() = default;
  // Index of p's cell, or -1 outside the bounds.
  std::ptrdiff_t index(const Eigen::Vector3d& p) const;

  PlanningProblem problem_;  // map left null
  double time_ = 0.0;
  Aabb bounds_;
  double res_ = 0.1;
  int n_[3] = {0, 0, 0};
  // Per cell: bits 0-1 state with predictions, 2-3 without, 4 inflated with, 5 inflated without.
  std::vector<std::uint8_t> cells_;
};

}  // namespace henav::plan
