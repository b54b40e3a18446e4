// PlanSnapshot (include/henav/plan/snapshot.hpp).
#include "henav/plan/snapshot.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include "henav/core/crc32.hpp"
#include "henav/core/error.hpp"
#include "henav/core/floor_int.hpp"

namespace henav::plan {
namespace {

constexpr char kMagic[8] = {'H', 'N', 'P', 'L', 'S', 'N', 'A', 'P'};
constexpr int kMaxCellsPerAxis = 1 << 14;

struct Writer {
  std::string out;
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
  }
  void f64(double d) {
    std::uint64_t v;
    std::memcpy(&v, &d, sizeof v);
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
  }
  void vec(const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) f64(v[i]);
  }
};

struct Reader {
  const std::string& in;
  std::size_t pos = 0;
  const std::string& path;
  void need(std::size_t n, const char* what) const {
    if (in.size() - pos < n) throw Error(ErrorCode::ParseError, std::string("truncated plan snapshot (") + what + ")", path);
  }
  std::uint32_t u32(const char* what) {
    need(4, what);
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(static_cast<unsigned char>(in[pos + i])) << (8 * i);
    pos += 4;
    return v;
  }
  double f64(const char* what) {
    need(8, what);
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(in[pos + i])) << (8 * i);
    pos += 8;
    double d;
    std::memcpy(&d, &v, sizeof d);
    if (!std::isfinite(d)) throw Error(ErrorCode::ParseError, std::string("plan snapshot: ") + what + " is not finite", path);
    return d;
  }
  Eigen::Vector3d vec(const char* what) {
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = f64(what);
    return v;
  }
  bool flag(const char* what) {
    const std::uint32_t v = u32(what);
    if (v > 1) throw Error(ErrorCode::ParseError, std::string("plan snapshot: ") + what + " is not 0 or 1", path);
    return v == 1;
  }
};

std::uint8_t encode(map::CellState with, map::CellState without, bool inflated_with, bool inflated_without) {
  return static_cast<std::uint8_t>(static_cast<unsigned>(with) | (static_cast<unsigned>(without) << 2) |
                                   (inflated_with ? 16u : 0u) | (inflated_without ? 32u : 0u));
}

}  // namespace

PlanSnapshot PlanSnapshot::capture(const PlanningProblem& problem, double time) {
  if (problem.map == nullptr) throw Error(ErrorCode::InvalidArgument, "PlanSnapshot::capture: the problem has no map");
  const map::OccupancyQuery& m = *problem.map;
  PlanSnapshot s;
  s.problem_ = problem;
  s.problem_.map = nullptr;
  s.time_ = time;
  s.res_ = m.resolution();
  s.bounds_ = m.bounds();
  if (!(s.res_ > 0.0) || !std::isfinite(s.res_) || !s.bounds_.min.allFinite() || !s.bounds_.max.allFinite())
    throw Error(ErrorCode::InvalidArgument, "PlanSnapshot::capture: the map's resolution or bounds are not finite");
  for (int a = 0; a < 3; ++a) {
    const double cells = (s.bounds_.max[a] - s.bounds_.min[a]) / s.res_;
    if (!(cells >= 0.5 && cells <= kMaxCellsPerAxis))
      throw Error(ErrorCode::InvalidArgument, "PlanSnapshot::capture: the map's bounds are empty or too large");
    s.n_[a] = static_cast<int>(std::lround(cells));
  }
  s.cells_.resize(static_cast<std::size_t>(s.n_[0]) * s.n_[1] * s.n_[2]);
  std::size_t i = 0;
  for (int z = 0; z < s.n_[2]; ++z)
    for (int y = 0; y < s.n_[1]; ++y)
      for (int x = 0; x < s.n_[0]; ++x) {
        const Eigen::Vector3d c = s.bounds_.min + (Eigen::Vector3d(x, y, z).array() + 0.5).matrix() * s.res_;
        s.cells_[i++] = encode(m.state(c, map::Predictions::Include), m.state(c, map::Predictions::Exclude),
                               m.is_occupied_inflated(c, map::Predictions::Include),
                               m.is_occupied_inflated(c, map::Predictions::Exclude));
      }
  return s;
}

void PlanSnapshot::save(const std::string& path) const {
  Writer w;
  w.out.append(kMagic, sizeof kMagic);
  w.u32(kFormatVersion);
  w.f64(time_);
  const State& st = problem_.start;
  w.vec(st.p);
  w.vec(st.v);
  w.vec(st.a);
  w.u32(st.mode == Mode::Aerial ? 1 : 0);
  w.u32(st.yaw ? 1 : 0);
  w.f64(st.yaw.value_or(0.0));
  const Goal& g = problem_.goal;
  w.vec(g.p);
  w.f64(g.tolerance);
  w.u32(g.mode ? 1 : 0);
  w.u32(g.mode && *g.mode == Mode::Aerial ? 1 : 0);
  w.f64(problem_.limits.max_vel);
  w.f64(problem_.limits.max_acc);
  w.f64(problem_.limits.max_jerk);
  const RobotBody& b = problem_.body;
  w.u32(b.shape == RobotBody::Shape::Cylinder ? 1 : 0);
  w.vec(b.box_size);
  w.f64(b.cylinder_radius);
  w.f64(b.cylinder_height);
  w.vec(bounds_.min);
  w.vec(bounds_.max);
  w.f64(res_);
  for (int a = 0; a < 3; ++a) w.u32(static_cast<std::uint32_t>(n_[a]));
  w.out.append(reinterpret_cast<const char*>(cells_.data()), cells_.size());
  w.u32(crc32(w.out.data(), w.out.size()));
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(w.out.data(), static_cast<std::streamsize>(w.out.size()));
  if (!f) throw Error(ErrorCode::IoError, "cannot write the plan snapshot", path);
}

PlanSnapshot PlanSnapshot::load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(ErrorCode::IoError, "cannot open the plan snapshot", path);
  const std::string in((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (f.bad()) throw Error(ErrorCode::IoError, "cannot read the plan snapshot", path);
  if (in.size() < sizeof kMagic || std::memcmp(in.data(), kMagic, sizeof kMagic) != 0)
    throw Error(ErrorCode::ParseError, "not a plan snapshot (bad magic)", path);
  Reader r{in, sizeof kMagic, path};
  if (const std::uint32_t v = r.u32("version"); v != kFormatVersion)
    throw Error(ErrorCode::ParseError, "plan snapshot format version " + std::to_string(v) + " (this build reads " +
                                           std::to_string(kFormatVersion) + ")", path);
  PlanSnapshot s;
  s.time_ = r.f64("time");
  State& st = s.problem_.start;
  st.p = r.vec("start");
  st.v = r.vec("start velocity");
  st.a = r.vec("start acceleration");
  st.mode = r.flag("start mode") ? Mode::Aerial : Mode::Ground;
  const bool has_yaw = r.flag("start yaw flag");
  const double yaw = r.f64("start yaw");
  if (has_yaw) st.yaw = yaw;
  Goal& g = s.problem_.goal;
  g.p = r.vec("goal");
  g.tolerance = r.f64("goal tolerance");
  const bool has_mode = r.flag("goal mode flag");
  const bool aerial = r.flag("goal mode");
  if (has_mode) g.mode = aerial ? Mode::Aerial : Mode::Ground;
  s.problem_.limits.max_vel = r.f64("max_vel");
  s.problem_.limits.max_acc = r.f64("max_acc");
  s.problem_.limits.max_jerk = r.f64("max_jerk");
  RobotBody& b = s.problem_.body;
  b.shape = r.flag("body shape") ? RobotBody::Shape::Cylinder : RobotBody::Shape::Box;
  b.box_size = r.vec("body box");
  b.cylinder_radius = r.f64("body radius");
  b.cylinder_height = r.f64("body height");
  s.bounds_.min = r.vec("bounds");
  s.bounds_.max = r.vec("bounds");
  s.res_ = r.f64("resolution");
  if (!(s.res_ > 0.0)) throw Error(ErrorCode::ParseError, "plan snapshot: resolution must be > 0", path);
  std::size_t cells = 1;
  for (int a = 0; a < 3; ++a) {
    const std::uint32_t n = r.u32("grid size");
    if (n == 0 || n > static_cast<std::uint32_t>(kMaxCellsPerAxis))
      throw Error(ErrorCode::ParseError, "plan snapshot: grid size out of range", path);
    s.n_[a] = static_cast<int>(n);
    cells *= n;
  }
  r.need(cells + 4, "cells");
  s.cells_.assign(in.begin() + static_cast<std::ptrdiff_t>(r.pos), in.begin() + static_cast<std::ptrdiff_t>(r.pos + cells));
  r.pos += cells;
  const std::uint32_t stored = r.u32("checksum");
  if (r.pos != in.size()) throw Error(ErrorCode::ParseError, "plan snapshot: bytes after the checksum", path);
  if (stored != crc32(in.data(), in.size() - 4)) throw Error(ErrorCode::ParseError, "plan snapshot: checksum mismatch", path);
  for (const std::uint8_t c : s.cells_)
    if ((c & 3u) == 3u || ((c >> 2) & 3u) == 3u || (c & 0xC0u) != 0)
      throw Error(ErrorCode::ParseError, "plan snapshot: invalid cell value", path);
  if (Status v = s.problem().validate(); !v) throw Error(ErrorCode::ParseError, "plan snapshot: " + v.message(), path);
  return s;
}

PlanningProblem PlanSnapshot::problem() const {
  PlanningProblem p = problem_;
  p.map = this;
  return p;
}

std::ptrdiff_t PlanSnapshot::index(const Eigen::Vector3d& p) const {
  int i[3];
  for (int a = 0; a < 3; ++a) {
    i[a] = floor_to_int((p[a] - bounds_.min[a]) / res_);
    if (i[a] < 0 || i[a] >= n_[a]) return -1;
  }
  return (static_cast<std::ptrdiff_t>(i[2]) * n_[1] + i[1]) * n_[0] + i[0];
}

map::CellState PlanSnapshot::state(const Eigen::Vector3d& p, map::Predictions predictions) const {
  const std::ptrdiff_t i = index(p);
  if (i < 0) return p.z() < bounds_.min.z() || p.z() >= bounds_.max.z() ? map::CellState::Occupied : map::CellState::Unknown;
  const unsigned c = cells_[static_cast<std::size_t>(i)];
  return static_cast<map::CellState>(predictions == map::Predictions::Include ? (c & 3u) : ((c >> 2) & 3u));
}

bool PlanSnapshot::is_occupied_inflated(const Eigen::Vector3d& p, map::Predictions predictions) const {
  const std::ptrdiff_t i = index(p);
  if (i < 0) return p.z() < bounds_.min.z() || p.z() >= bounds_.max.z();
  return (cells_[static_cast<std::size_t>(i)] & (predictions == map::Predictions::Include ? 16u : 32u)) != 0;
}

bool PlanSnapshot::ray_blocked(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool inflated,
                               map::Predictions predictions, Eigen::Vector3d* hit) const {
  return map::ray_blocked_by_samples(*this, from, to, inflated, predictions, 0.25 * res_, hit);  // short rays
}

std::size_t PlanSnapshot::predicted_cells() const {
  return static_cast<std::size_t>(
      std::count_if(cells_.begin(), cells_.end(), [](std::uint8_t c) { return (c & 3u) != ((c >> 2) & 3u); }));
}

}  // namespace henav::plan
