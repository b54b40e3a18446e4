#include "henav/map/esdf.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "henav/core/error.hpp"

namespace henav::map {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

}  // namespace

Status EsdfOptions::validate() const {
  if (!(std::isfinite(max_distance) && max_distance > 0.0))
    return Status::failure("EsdfOptions.max_distance must be finite and > 0");
  if (max_cells == 0) return Status::failure("EsdfOptions.max_cells must be > 0");
  return Status::ok();
}

void squared_distance_transform_1d(const double* f, int n, double* d, int* v, double* z) {
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (!(f[q] < kEdtInfinity)) continue;  // no site here
    if (k < 0) {
      k = 0;
      v[0] = q;
      z[0] = -std::numeric_limits<double>::infinity();
      z[1] = std::numeric_limits<double>::infinity();
      continue;
    }
    const double fq = f[q] + static_cast<double>(q) * q;
    double s = 0.0;
    for (;;) {
      const int p = v[k];
      s = (fq - (f[p] + static_cast<double>(p) * p)) / (2.0 * (q - p));
      if (s > z[k]) break;
      --k;  // z[0] = -inf, so k never drops below 0 here
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = std::numeric_limits<double>::infinity();
  }
  if (k < 0) {
    for (int q = 0; q < n; ++q) d[q] = kEdtInfinity;
    return;
  }
  int j = 0;
  for (int q = 0; q < n; ++q) {
    while (z[j + 1] < q) ++j;
    const double dq = static_cast<double>(q - v[j]);
    d[q] = dq * dq + f[v[j]];
  }
}

Esdf::Esdf(const EsdfOptions& options) : options_(options) {
  if (Status s = options_.validate(); !s) throw Error(ErrorCode::InvalidArgument, s.message());
}

void Esdf::clear() noexcept {
  dist_.clear();
  obstacle_.clear();
  n_[0] = n_[1] = n_[2] = 0;
  res_ = 0.0;
}

Aabb Esdf::bounds() const {
  Aabb b;
  b.min = origin_;
  b.max = origin_ + res_ * Eigen::Vector3d(n_[0], n_[1], n_[2]);
  return b;
}

Status Esdf::build(const OccupancyQuery& map, const Aabb& region, EsdfBuildStats* stats) {
  clear();
  const double res = map.resolution();
  if (!(std::isfinite(res) && res > 0.0)) return Status::failure("Esdf::build: map resolution must be finite and > 0");
  if (!(region.min.allFinite() && region.max.allFinite()))
    return Status::failure("Esdf::build: region must be finite");
  int lo[3], n[3];
  std::size_t cells = 1;
  for (int a = 0; a < 3; ++a) {
    lo[a] = static_cast<int>(std::floor(region.min[a] / res + 1e-9));
    const int hi = static_cast<int>(std::ceil(region.max[a] / res - 1e-9));
    n[a] = hi - lo[a];
    if (n[a] <= 0) return Status::failure("Esdf::build: region is empty");
    cells *= static_cast<std::size_t>(n[a]);
    if (cells > options_.max_cells) {
      std::ostringstream s;
      s << "Esdf::build: region needs more than max_cells (" << options_.max_cells << ") cells";
      return Status::failure(s.str());
    }
  }
  const auto t0 = Clock::now();
  obstacle_.assign(cells, 0);
  std::size_t obstacles = 0;
  Eigen::Vector3d c;
  std::size_t idx = 0;
  for (int k = 0; k < n[2]; ++k) {
    c.z() = (lo[2] + k + 0.5) * res;
    for (int j = 0; j < n[1]; ++j) {
      c.y() = (lo[1] + j + 0.5) * res;
      for (int i = 0; i < n[0]; ++i, ++idx) {
        c.x() = (lo[0] + i + 0.5) * res;
        bool occ;
        if (options_.use_inflated) {
          occ = map.is_occupied_inflated(c, options_.predictions);
          if (!occ && options_.unknown_is_occupied) occ = map.state(c, options_.predictions) == CellState::Unknown;
        } else {
          const CellState s = map.state(c, options_.predictions);
          occ = s == CellState::Occupied || (options_.unknown_is_occupied && s == CellState::Unknown);
        }
        if (occ) {
          obstacle_[idx] = 1;
          ++obstacles;
        }
      }
    }
  }
  const double occ_ms = ms_since(t0);
  res_ = res;
  for (int a = 0; a < 3; ++a) {
    n_[a] = n[a];
    origin_[a] = lo[a] * res;
  }
  const auto t1 = Clock::now();
  transform();
  if (stats) {
    stats->cells = cells;
    stats->obstacle_cells = obstacles;
    stats->occupancy_ms = occ_ms;
    stats->transform_ms = ms_since(t1);
  }
  return Status::ok();
}

Status Esdf::build_from_grid(const std::vector<std::uint8_t>& obstacle, const Eigen::Vector3i& dims, double resolution,
                             const Eigen::Vector3d& origin) {
  clear();
  if (!(std::isfinite(resolution) && resolution > 0.0))
    return Status::failure("Esdf::build_from_grid: resolution must be finite and > 0");
  if (!origin.allFinite()) return Status::failure("Esdf::build_from_grid: origin must be finite");
  if ((dims.array() <= 0).any()) return Status::failure("Esdf::build_from_grid: dims must be > 0");
  const std::size_t cells = static_cast<std::size_t>(dims.x()) * static_cast<std::size_t>(dims.y()) *
                            static_cast<std::size_t>(dims.z());
  if (cells > options_.max_cells) return Status::failure("Esdf::build_from_grid: more than max_cells cells");
  if (obstacle.size() != cells) return Status::failure("Esdf::build_from_grid: obstacle size != dims product");
  obstacle_ = obstacle;
  res_ = resolution;
  for (int a = 0; a < 3; ++a) n_[a] = dims[a];
  origin_ = origin;
  transform();
  return Status::ok();
}

void Esdf::transform() {
  const std::size_t cells = obstacle_.size();
  const int nmax = std::max(n_[0], std::max(n_[1], n_[2]));
  line_f_.resize(static_cast<std::size_t>(nmax));
  line_d_.resize(static_cast<std::size_t>(nmax));
  line_z_.resize(static_cast<std::size_t>(nmax) + 1);
  line_v_.resize(static_cast<std::size_t>(nmax));
  sq_pos_.resize(cells);
  sq_neg_.resize(cells);
  for (std::size_t i = 0; i < cells; ++i) {
    sq_pos_[i] = obstacle_[i] ? 0.0 : kEdtInfinity;  // distance to obstacles
    sq_neg_[i] = obstacle_[i] ? kEdtInfinity : 0.0;  // distance to free cells
  }
  const std::size_t sx = 1, sy = static_cast<std::size_t>(n_[0]), sz = sy * static_cast<std::size_t>(n_[1]);
  const std::size_t stride[3] = {sx, sy, sz};
  for (std::vector<double>* g : {&sq_pos_, &sq_neg_}) {
    std::vector<double>& a = *g;
    for (int axis = 0; axis < 3; ++axis) {
      const int len = n_[axis];
      // Inner loop over the other axis with the smaller stride: consecutive lines then sit
      // next to each other in memory (x-adjacent lines for the y and z passes).
      int o1 = (axis + 1) % 3, o2 = (axis + 2) % 3;
      if (stride[o2] > stride[o1]) std::swap(o1, o2);
      for (int u = 0; u < n_[o1]; ++u)
        for (int w = 0; w < n_[o2]; ++w) {
          const std::size_t base = static_cast<std::size_t>(u) * stride[o1] + static_cast<std::size_t>(w) * stride[o2];
          const std::size_t st = stride[axis];
          for (int q = 0; q < len; ++q) line_f_[static_cast<std::size_t>(q)] = a[base + static_cast<std::size_t>(q) * st];
          squared_distance_transform_1d(line_f_.data(), len, line_d_.data(), line_v_.data(), line_z_.data());
          for (int q = 0; q < len; ++q) a[base + static_cast<std::size_t>(q) * st] = line_d_[static_cast<std::size_t>(q)];
        }
    }
  }
  dist_.resize(cells);
  const double cap = options_.max_distance;
  for (std::size_t i = 0; i < cells; ++i) {
    double d;
    if (obstacle_[i]) {
      d = sq_neg_[i] < kEdtInfinity ? -(std::sqrt(sq_neg_[i]) * res_ - res_) : -cap;
    } else {
      d = sq_pos_[i] < kEdtInfinity ? std::sqrt(sq_pos_[i]) * res_ : cap;
    }
    dist_[i] = static_cast<float>(std::clamp(d, -cap, cap));
  }
}

double Esdf::distance(const Eigen::Vector3d& p) const { return distance_and_gradient(p, nullptr); }

double Esdf::distance_and_gradient(const Eigen::Vector3d& p, Eigen::Vector3d* gradient) const {
  if (gradient) gradient->setZero();
  if (dist_.empty() || !p.allFinite()) return 0.0;
  int i0[3], i1[3];
  double t[3];
  bool clamped[3];
  for (int a = 0; a < 3; ++a) {
    double u = (p[a] - origin_[a]) / res_ - 0.5;  // in cell-centre units
    const double umax = n_[a] - 1;
    clamped[a] = false;
    if (u < 0.0) {
      u = 0.0;
      clamped[a] = true;
    } else if (u > umax) {
      u = umax;
      clamped[a] = true;
    }
    int f = static_cast<int>(std::floor(u));
    if (f > n_[a] - 2) f = std::max(0, n_[a] - 2);
    i0[a] = f;
    i1[a] = std::min(f + 1, n_[a] - 1);
    t[a] = u - f;
  }
  double c[2][2][2];
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx)
        c[dz][dy][dx] = cell_distance(dx ? i1[0] : i0[0], dy ? i1[1] : i0[1], dz ? i1[2] : i0[2]);
  const double tx = t[0], ty = t[1], tz = t[2];
  // Interpolate along x, then y, then z.
  double cy[2][2];
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy) cy[dz][dy] = (1.0 - tx) * c[dz][dy][0] + tx * c[dz][dy][1];
  double cz[2];
  for (int dz = 0; dz < 2; ++dz) cz[dz] = (1.0 - ty) * cy[dz][0] + ty * cy[dz][1];
  const double d = (1.0 - tz) * cz[0] + tz * cz[1];
  if (gradient) {
    // d/dtx
    double gx = 0.0, gy = 0.0;
    for (int dz = 0; dz < 2; ++dz) {
      const double wz = dz ? tz : 1.0 - tz;
      for (int dy = 0; dy < 2; ++dy) {
        const double wy = dy ? ty : 1.0 - ty;
        gx += wz * wy * (c[dz][dy][1] - c[dz][dy][0]);
      }
      gy += wz * (cy[dz][1] - cy[dz][0]);
    }
    const double gz = cz[1] - cz[0];
    *gradient = Eigen::Vector3d(clamped[0] ? 0.0 : gx, clamped[1] ? 0.0 : gy, clamped[2] ? 0.0 : gz) / res_;
  }
  return d;
}

}  // namespace henav::map
