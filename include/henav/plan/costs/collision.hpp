#pragma once
// Collision from {p, v} pairs (EGO calcDistanceCostRebound, planner-spec.md §2.4-2.5). For a
// control point Q_i and each of its pairs: D = (Q_i - p) . v, c = sf - D with clearance
// sf = 0.5 m (EGO dist0);
//   J = 0 for c <= 0,  c^3 for 0 < c <= sf,  3 sf c^2 - 3 sf^2 c + sf^3 for c > sf (C^2 at sf),
// gradient -dJ/dc * v. Default weight lambda_c = 0.5 (EGO / HE-Nav launch).
//
// Pairs are stored per control point and survive between evaluations; add them between solver
// runs (the rebound loop). Storage grows to the largest plan and is reused: evaluate() does not
// allocate, clear_pairs() keeps capacity.
#include <vector>

#include <Eigen/Core>

#include "henav/plan/cost_term.hpp"

namespace henav::plan {

// p: a point on the obstacle surface; v: unit direction from inside the obstacle to free space.
struct PvPair {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::UnitX();
};

class HENAV_API CollisionCost final : public CostTerm {
 public:
  explicit CollisionCost(double weight = 0.5, double clearance = 0.5) : CostTerm(weight), clearance_(clearance) {}
  std::string_view name() const noexcept override { return "collision"; }

  double clearance() const noexcept { return clearance_; }
  void set_clearance(double sf) noexcept { clearance_ = sf; }

  // Sizes the per-point lists to n control points and empties them (capacity kept).
  void reset(Eigen::Index n);
  void clear_pairs();
  void add_pair(Eigen::Index i, const PvPair& pair);
  const std::vector<PvPair>& pairs(Eigen::Index i) const { return pairs_[static_cast<std::size_t>(i)]; }
  Eigen::Index num_points() const { return static_cast<Eigen::Index>(pairs_.size()); }
  std::size_t total_pairs() const;

  // The piecewise cost of one penetration c = sf - D and its derivative dJ/dc.
  static double penalty(double c, double sf, double* dcost_dc);

 protected:
  double accumulate(const Eigen::MatrixXd& q, double scale, Eigen::MatrixXd& grad) override;

 private:
  double clearance_ = 0.5;
  std::vector<std::vector<PvPair>> pairs_;
  std::size_t used_ = 0;  // lists in use (pairs_ may hold more from a larger earlier plan)
};

}  // namespace henav::plan
