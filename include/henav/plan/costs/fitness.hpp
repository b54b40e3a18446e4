#pragma once
// Fitness (EGO calcFitnessCost, refinement only; planner-spec.md §2.8): keeps the refined spline
// near the reference points ref_k sampled from the time-stretched spline. For i = order - 1 ..
// N - order: x = (Q_{i-1} + 4 Q_i + Q_{i+1}) / 6 - ref_{i-1}, v = unit(ref_i - ref_{i-2}),
//   J_fit += (x . v)^2 / a^2 + |x x v|^2 / b^2,  a^2 = 25, b^2 = 1
// (along-track error 25x cheaper than cross-track). Needs N - 2 reference points. Default
// weight lambda_fit = 1.0. set_reference() copies into reused storage; evaluate() does not
// allocate.
#include <vector>

#include <Eigen/Core>

#include "henav/plan/cost_term.hpp"

namespace henav::plan {

class HENAV_API FitnessCost final : public CostTerm {
 public:
  explicit FitnessCost(double weight = 1.0, double a2 = 25.0, double b2 = 1.0)
      : CostTerm(weight), a2_(a2), b2_(b2) {}
  std::string_view name() const noexcept override { return "fitness"; }

  // N - 2 points for N control points (the spline's knot points, EGO ref_pts_).
  void set_reference(const std::vector<Eigen::Vector3d>& ref) { ref_.assign(ref.begin(), ref.end()); }
  const std::vector<Eigen::Vector3d>& reference() const noexcept { return ref_; }

 protected:
  double accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) override;

 private:
  double a2_ = 25.0;
  double b2_ = 1.0;
  std::vector<Eigen::Vector3d> ref_;
};

}  // namespace henav::plan
