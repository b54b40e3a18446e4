#pragma once
// Feasibility (EGO calcFeasibilityCost, active branch; planner-spec.md §2.5), per axis:
//   velocity  v_i = (Q_{i+1} - Q_i) / ts:             (|v| - v_max)^2 / ts^2 where |v| > v_max
//   accel.    a_i = (Q_{i+2} - 2 Q_{i+1} + Q_i) / ts^2: (|a| - a_max)^2       where |a| > a_max
//   jerk      j_i = (Q_{i+3} - 3 Q_{i+2} + 3 Q_{i+1} - Q_i) / ts^3:
//             (|j| - j_max)^2 where |j| > j_max, only with enable_jerk (the HE-Nav paper's J_j;
//             neither EGO nor HE-Nav code has it, so off = EGO parity).
// Limits and ts come from the CostContext. Default weight lambda_f = 0.1. No allocation.
#include "henav/plan/cost_term.hpp"

namespace henav::plan {

class HENAV_API FeasibilityCost final : public CostTerm {
 public:
  explicit FeasibilityCost(double weight = 0.1, bool enable_jerk = false)
      : CostTerm(weight), enable_jerk_(enable_jerk) {}
  std::string_view name() const noexcept override { return "feasibility"; }
  bool jerk_enabled() const noexcept { return enable_jerk_; }
  void set_jerk_enabled(bool on) noexcept { enable_jerk_ = on; }

 protected:
  double accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) override;

 private:
  bool enable_jerk_ = false;
};

}  // namespace henav::plan
