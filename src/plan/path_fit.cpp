#include "path_fit.hpp"

#include <algorithm>
#include <cmath>

namespace henav::plan::detail {

void hold_floor(Eigen::MatrixXd& q, const std::vector<Mode>& modes, double ground_z) {
  for (Eigen::Index i = 0; i < q.cols(); ++i) {
    const bool ground = static_cast<std::size_t>(i) < modes.size() && modes[static_cast<std::size_t>(i)] == Mode::Ground;
    q(2, i) = ground ? ground_z : std::max(q(2, i), ground_z);
  }
}

PathFit fit_front_end_path(const SearchResult& r, double ts_max, int min_segments, double ground_z, SnapGround snap) {
  PathFit f;
  const double T = r.duration();
  const int n = std::max(min_segments, static_cast<int>(std::ceil(T / ts_max - 1e-9)));
  f.ts = T / n;
  std::vector<Eigen::Vector3d> pts;
  std::vector<Mode> sample_modes;
  pts.reserve(static_cast<std::size_t>(n) + 1);
  sample_modes.reserve(static_cast<std::size_t>(n) + 1);
  for (int k = 0; k <= n; ++k) {
    const PathSample s = r.at(k == n ? T : k * f.ts);
    const Mode mode = k == n && !r.path.empty() ? r.path.back().mode : s.mode;
    pts.push_back(s.p);
    if (mode == Mode::Ground && (k == n || snap == SnapGround::EverySample)) pts.back().z() = ground_z;
    sample_modes.push_back(mode);
  }
  const PathSample s0 = r.at(0.0), s1 = r.at(T);
  f.bd.start_vel = s0.v;
  f.bd.start_acc = s0.a;
  f.bd.end_vel = s1.v;
  f.bd.end_acc = s1.a;
  f.q = UniformBspline::parameterize_to_bspline(f.ts, pts, f.bd);
  f.modes.resize(static_cast<std::size_t>(f.q.cols()));
  for (Eigen::Index i = 0; i < f.q.cols(); ++i)
    f.modes[static_cast<std::size_t>(i)] = sample_modes[static_cast<std::size_t>(std::clamp<Eigen::Index>(i - 1, 0, n))];
  hold_floor(f.q, f.modes, ground_z);
  return f;
}

}  // namespace henav::plan::detail
