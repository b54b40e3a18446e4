#pragma once
// Smoothness (EGO calcSmoothnessCost, planner-spec.md §2.5): J_s = sum_i |Q_{i+3} - 3 Q_{i+2} +
// 3 Q_{i+1} - Q_i|^2 over all control points, the jerk of the control polygon without ts
// scaling. Default weight lambda_s = 1.0 (EGO / HE-Nav launch). No allocation per evaluate().
#include "henav/plan/cost_term.hpp"

namespace henav::plan {

class HENAV_API SmoothnessCost final : public CostTerm {
 public:
  explicit SmoothnessCost(double weight = 1.0) : CostTerm(weight) {}
  std::string_view name() const noexcept override { return "smoothness"; }

 protected:
  double accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) override;
};

}  // namespace henav::plan
