#pragma once
// GuideAStar: EGO-Planner's geometric grid A* (dyn_a_star, planner-spec.md §2.0, §2.3) that the
// rebound optimiser uses as a guide path for {p, v} pair generation, with HE-Nav's aerial
// penalty made to work and its robustness problems fixed:
//  - the aerial test uses METRIC z (HE-Nav compared the integer pool index of z with 0.1 m);
//  - parameters come in through GuideAStarParams at construction (HE-Nav's setParam() was never
//    called, leaving aerial_penalty / ground_judge uninitialised);
//  - the node pool is sized to the problem's box (start/end box plus a margin, clipped to the
//    map's bounds) instead of a fixed 10 m cube, so there is no "Ran out of pool"; a box cut
//    by the margin that holds no path is retried with the margin doubled (up to 3 times);
//  - the time limit (0.2 s, EGO) is combined with the caller's Termination.
// 26-connected lattice of `step` spacing aligned to the (adjusted) start; step cost = Euclidean
// index distance (1, sqrt 2, sqrt 3) plus aerial_penalty when the neighbour is aerial; octile-3D
// heuristic in index units times tie_breaker. A start or end inside an inflated obstacle is
// pushed outward along the segment in step increments, as EGO does.
//
// Not thread-safe; separate instances are independent. The node arrays, open heap and path grow
// to the largest box seen and are reused (generation stamps, no clearing): search() allocates
// nothing once warmed up on a problem of that size.
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/map/occupancy_query.hpp"
#include "henav/plan/termination.hpp"

namespace henav::plan {

struct HENAV_API GuideAStarParams {
  double step = 0.1;             // m, lattice spacing (EGO step_size = map resolution 0.1)
  double tie_breaker = 1.0001;   // heuristic multiplier (EGO)
  double aerial_penalty = 2.0;   // added per step into an aerial node, in step units (HE-Nav launch astar/aerial_penalty 2)
  double ground_height = 0.1;    // m, body-centre z on the floor (RobotBody::half_height)
  double ground_judge = 0.1;     // m above ground_height: higher nodes are aerial (HE-Nav ground_judge)
  double z_heuristic_weight = 1.0;  // scales |dz| in the heuristic (1 = EGO's octile; > 1 favours flat paths)
  double margin = 2.0;           // m around the start/end box; at least half the start-end distance is added too
  double max_time = 0.2;         // s per search (EGO); combined with the caller's Termination
  std::size_t max_nodes = 16'000'000;  // memory guard on the auto-sized box (~9 bytes/node)
  double max_push = 2.0;         // m a blocked start/end may be pushed along the segment
  Status validate() const;
};

enum class GuideAStarStatus : std::uint8_t {
  Found = 0,
  NoPath,        // open set exhausted inside the box
  Timeout,       // max_time or the Termination deadline passed
  Cancelled,     // the Termination cancel flag was raised
  StartBlocked,  // the start could not be pushed out of the inflated obstacles
  EndBlocked,    // likewise the end
  BoxTooLarge,   // the box would need more than max_nodes nodes
  BudgetSpent,   // max_expansions reached (the caller's work budget)
  InvalidInput,  // non-finite start or end
};

HENAV_API std::string_view to_string(GuideAStarStatus status) noexcept;

struct GuideAStarResult {
  GuideAStarStatus status = GuideAStarStatus::NoPath;
  std::vector<Eigen::Vector3d> path;  // adjusted start .. adjusted end (lattice nodes), metres
  double cost = 0.0;                  // g of the end node, step units, penalties included
  int aerial_steps = 0;               // steps into aerial nodes on the path
  std::size_t expansions = 0;
  std::size_t pool_nodes = 0;         // nodes of the box searched
  Eigen::Vector3d start = Eigen::Vector3d::Zero();  // after pushing out of obstacles
  Eigen::Vector3d end = Eigen::Vector3d::Zero();
};

class HENAV_API GuideAStar {
 public:
  // Throws henav::Error(InvalidArgument) when params.validate() fails.
  explicit GuideAStar(const GuideAStarParams& params = {});

  const GuideAStarParams& params() const noexcept { return params_; }
  // The metric aerial test used for the penalty.
  bool is_aerial(double z) const noexcept { return z > params_.ground_height + params_.ground_judge + 1e-9; }

  // Searches from start to end on `map` (inflated occupancy; unknown counts as free, as EGO).
  // max_expansions > 0 caps the expansions of this call, retries included (BudgetSpent).
  // The returned reference stays valid until the next search().
  const GuideAStarResult& search(const Eigen::Vector3d& start, const Eigen::Vector3d& end,
                                 const map::OccupancyQuery& map, const Termination& termination,
                                 std::size_t max_expansions = 0);

 private:
  struct OpenEntry {
    float f;
    std::int32_t node;
  };
  bool push_out(Eigen::Vector3d& p, const Eigen::Vector3d& away_from, const map::OccupancyQuery& map) const;
  double heuristic(int i, int j, int k) const;
  GuideAStarStatus search_box(double margin, const map::OccupancyQuery& map, const Termination& termination,
                              const Termination& limit, bool* margin_limited);

  GuideAStarParams params_;
  GuideAStarResult result_;
  std::size_t max_expansions_ = 0;  // this search's cap (0 = none)
  // Dense node arrays over the box, x fastest.
  std::vector<float> g_;
  std::vector<std::int32_t> parent_;
  std::vector<std::uint32_t> stamp_;
  std::vector<std::uint8_t> flags_;  // bit0 open/closed seen, bit1 closed, bit2 blocked, bit3 occupancy known
  std::vector<OpenEntry> open_;
  std::vector<std::int32_t> trace_;
  std::uint32_t generation_ = 0;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  int nx_ = 0, ny_ = 0, nz_ = 0;
  int gi_ = 0, gj_ = 0, gk_ = 0;  // goal index
};

}  // namespace henav::plan
