#include "henav/plan/status.hpp"

namespace henav::plan {

std::string_view to_string(PlanStatus status) noexcept {
  switch (status) {
    case PlanStatus::Success: return "Success";
    case PlanStatus::ApproximateSuccess: return "ApproximateSuccess";
    case PlanStatus::Timeout: return "Timeout";
    case PlanStatus::StartInCollision: return "StartInCollision";
    case PlanStatus::GoalInCollision: return "GoalInCollision";
    case PlanStatus::GoalUnreachable: return "GoalUnreachable";
    case PlanStatus::PoolExhausted: return "PoolExhausted";
    case PlanStatus::OptimizerFailed: return "OptimizerFailed";
    case PlanStatus::InvalidInput: return "InvalidInput";
    case PlanStatus::Cancelled: return "Cancelled";
  }
  return "Unknown";
}

std::string_view to_string(Mode mode) noexcept {
  switch (mode) {
    case Mode::Ground: return "Ground";
    case Mode::Aerial: return "Aerial";
  }
  return "Unknown";
}

}  // namespace henav::plan
