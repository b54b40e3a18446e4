#include "henav/plan/local_planner.hpp"

namespace henav::plan {

LocalPlanner::~LocalPlanner() = default;

}  // namespace henav::plan
