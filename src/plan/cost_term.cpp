#include "henav/plan/cost_term.hpp"

namespace henav::plan {

const CostContext& CostTerm::default_context() noexcept {
  static const CostContext kDefault{};
  return kDefault;
}

}  // namespace henav::plan
