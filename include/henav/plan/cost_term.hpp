#pragma once
// CostTerm: one term of the B-spline optimiser's objective, evaluated on the 3 x N control
// points (planner-spec.md §2.5, he-nav-paper.tex §IV). The optimiser holds an ordered list of
// terms, sums weight * J_k and reports every term's value. See docs/adding-a-cost-term.md.
//
// Terms are evaluated thousands of times per plan: evaluate() must not allocate after the term
// is set up (pairs, reference points and context are set before the solver runs).
#include <cstdint>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "henav/export.hpp"

namespace henav::plan {

// What every term may read. Owned by the optimiser (or a test); a term keeps a pointer.
struct HENAV_API CostContext {
  int order = 3;           // B-spline degree (EGO order_ = 3)
  double dt = 0.24;        // knot interval ts = 0.4 / 2.0 * 1.2 (planner-spec §2.1)
  double max_vel = 2.0;    // m/s, per axis (EGO)
  double max_acc = 3.0;    // m/s^2, per axis (EGO)
  double max_jerk = 4.0;   // m/s^3, per axis (EGO max_jerk, unused there; our jerk term)
  // Per control point: 1 = ground (z held at ground height, curvature applies), 0 = aerial.
  // Empty means every point is aerial.
  std::vector<std::uint8_t> ground;

  bool is_ground(Eigen::Index i) const {
    return i >= 0 && static_cast<std::size_t>(i) < ground.size() && ground[static_cast<std::size_t>(i)] != 0;
  }
  // Number of leading / trailing control points that are fixed (they pin the boundary state).
  int fixed_front() const { return order; }
  int fixed_back() const { return order; }
};

class HENAV_API CostTerm {
 public:
  explicit CostTerm(double weight = 1.0) : weight_(weight) {}
  virtual ~CostTerm() = default;
  CostTerm(const CostTerm&) = default;
  CostTerm& operator=(const CostTerm&) = default;

  // Stable identifier, used as the key of OptimizeSummary::term_costs.
  virtual std::string_view name() const noexcept = 0;

  double weight() const noexcept { return weight_; }
  void set_weight(double weight) noexcept { weight_ = weight; }

  // The context is not owned and must outlive every evaluate(); nullptr restores defaults.
  void set_context(const CostContext* context) noexcept { context_ = context; }
  const CostContext& context() const noexcept { return context_ ? *context_ : default_context(); }

  // Returns weight * J(q) and adds weight * dJ/dq to grad (3 x N, the shape of q; the caller
  // zeroes it). Columns the optimiser keeps fixed may receive gradient; it is ignored there.
  double evaluate(const Eigen::MatrixXd& q, Eigen::MatrixXd& grad) {
    last_value_ = accumulate(q, weight_, grad);
    return weight_ * last_value_;
  }
  // Unweighted J of the last evaluate().
  double last_value() const noexcept { return last_value_; }

 protected:
  // Returns the unweighted J(q) and adds scale * dJ/dq to grad. Must not allocate.
  virtual double accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) = 0;

 private:
  static const CostContext& default_context() noexcept;
  double weight_ = 1.0;
  double last_value_ = 0.0;
  const CostContext* context_ = nullptr;
};

}  // namespace henav::plan
