#pragma once
// Outcome values of the planner (conventions.md §8) and the robot's locomotion mode.
// Outcomes are values, never exceptions.
#include <cstdint>
#include <string_view>

#include "henav/export.hpp"

namespace henav::plan {

enum class PlanStatus : std::uint8_t {
  Success = 0,         // reached the goal (within its tolerance)
  ApproximateSuccess,  // a usable partial result, e.g. the search stopped at the planning horizon
  Timeout,             // the Termination deadline (or the params' time limit) passed
  StartInCollision,    // the robot body at the start overlaps the inflated map
  GoalInCollision,     // the robot body at the goal overlaps the inflated map
  GoalUnreachable,     // the search space was exhausted (open set empty)
  PoolExhausted,       // the preallocated node pool ran out before a result
  OptimizerFailed,     // the back end failed (not produced by the front end)
  InvalidInput,        // NaN / inf, null map, bad limits or params; the message names the field
  Cancelled,           // the Termination cancel flag was raised
};

HENAV_API std::string_view to_string(PlanStatus status) noexcept;

// Success or ApproximateSuccess: the result carries a usable path.
constexpr bool has_path(PlanStatus status) noexcept {
  return status == PlanStatus::Success || status == PlanStatus::ApproximateSuccess;
}

// Locomotion mode of an aerial-ground robot.
enum class Mode : std::uint8_t { Ground = 0, Aerial = 1 };

HENAV_API std::string_view to_string(Mode mode) noexcept;

}  // namespace henav::plan
