#include "henav/sim/primitive.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "primitive_math.hpp"

namespace henav::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

// World vector -> primitive frame (rotation by -yaw about z).
inline Eigen::Vector3d to_local(const Eigen::Vector3d& v, double cy, double sy) {
  return {cy * v.x() + sy * v.y(), -sy * v.x() + cy * v.y(), v.z()};
}

// Clip [t0, t1] to the slab |o + t d| <= h along one axis. Returns false when empty.
inline bool clip_slab(double o, double d, double h, double& t0, double& t1) {
  if (d == 0.0) return std::abs(o) <= h;
  const double inv = 1.0 / d;
  double a = (-h - o) * inv;
  double b = (h - o) * inv;
  if (a > b) std::swap(a, b);
  t0 = std::max(t0, a);
  t1 = std::min(t1, b);
  return t0 <= t1;
}

// Clip [t0, t1] to |(o + t d)_xy| <= r (infinite vertical cylinder).
inline bool clip_disc(double ox, double oy, double dx, double dy, double r, double& t0, double& t1) {
  const double a = dx * dx + dy * dy;
  const double c = ox * ox + oy * oy - r * r;
  if (a == 0.0) return c <= 0.0;
  const double b = ox * dx + oy * dy;  // half of the linear coefficient
  const double disc = b * b - a * c;
  if (disc < 0.0) return false;
  const double sq = std::sqrt(disc);
  // Numerically stable pair of roots.
  const double q = b >= 0.0 ? -(b + sq) : -(b - sq);
  double ta = q / a;
  double tb = q != 0.0 ? c / q : -ta;
  if (ta > tb) std::swap(ta, tb);
  t0 = std::max(t0, ta);
  t1 = std::min(t1, tb);
  return t0 <= t1;
}

inline bool clip_ball(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r, double& t0, double& t1) {
  const double b = o.dot(d);
  const double c = o.squaredNorm() - r * r;
  const double disc = b * b - c;  // |d| = 1
  if (disc < 0.0) return false;
  const double sq = std::sqrt(disc);
  t0 = std::max(t0, -b - sq);
  t1 = std::min(t1, -b + sq);
  return t0 <= t1;
}

inline double poly_eval(const double* c, int n, double x) {
  double r = c[n];
  for (int i = n - 1; i >= 0; --i) r = r * x + c[i];
  return r;
}

// Root of sum c[i] x^i in [a, b] given a sign change: Newton steps, falling back to bisection
// when a step leaves the bracket, which shrinks every iteration.
double solve_bracket(const double* c, int n, double a, double b, bool neg_lo) {
  double dc[4] = {0.0, 0.0, 0.0, 0.0};
  for (int i = 1; i <= n; ++i) dc[i - 1] = i * c[i];
  double x = 0.5 * (a + b);
  for (int it = 0; it < 100; ++it) {
    const double fx = poly_eval(c, n, x);
    if (fx == 0.0) break;
    if ((fx < 0.0) == neg_lo)
      a = x;
    else
      b = x;
    const double dfx = poly_eval(dc, n - 1, x);
    double next = dfx != 0.0 ? x - fx / dfx : 0.5 * (a + b);
    if (!(next > a && next < b)) next = 0.5 * (a + b);
    const bool done = std::abs(next - x) <= 1e-15 * (1.0 + std::abs(x)) || !(next > a && next < b);
    x = next;
    if (done) break;
  }
  return x;
}

// Real roots of x^3 + a x^2 + b x + c, ascending (closed form, one Newton polish each).
int cubic_roots(double a, double b, double c, double* out) {
  const double q = (a * a - 3.0 * b) / 9.0;
  const double r = (2.0 * a * a * a - 9.0 * a * b + 27.0 * c) / 54.0;
  const double q3 = q * q * q;
  int n = 0;
  if (r * r < q3) {
    const double theta = std::acos(std::clamp(r / std::sqrt(q3), -1.0, 1.0));
    const double m = -2.0 * std::sqrt(q);
    out[0] = m * std::cos(theta / 3.0) - a / 3.0;
    out[1] = m * std::cos((theta + 2.0 * kPi) / 3.0) - a / 3.0;
    out[2] = m * std::cos((theta - 2.0 * kPi) / 3.0) - a / 3.0;
    n = 3;
  } else {
    double u = -std::cbrt(std::abs(r) + std::sqrt(r * r - q3));
    if (r < 0.0) u = -u;
    out[0] = u + (u != 0.0 ? q / u : 0.0) - a / 3.0;
    n = 1;
  }
  for (int i = 0; i < n; ++i) {
    const double x = out[i];
    const double f = ((x + a) * x + b) * x + c;
    const double df = (3.0 * x + 2.0 * a) * x + b;
    if (df != 0.0) out[i] = x - f / df;
  }
  std::sort(out, out + n);
  return n;
}

std::optional<double> ring_intersect(const Primitive& p, double cy, double sy, const Eigen::Vector3d& o,
                                     const Eigen::Vector3d& d, double t_max) {
  const Eigen::Vector3d ol = to_local(o - p.centre, cy, sy);
  const Eigen::Vector3d dl = to_local(d, cy, sy);
  double t0 = 0.0;
  double t1 = t_max;
  // The torus lies in the slab |x| <= tube_radius and in the ball of radius R + r.
  if (!clip_slab(ol.x(), dl.x(), p.tube_radius, t0, t1) || !clip_ball(ol, dl, p.radius + p.tube_radius, t0, t1))
    return std::nullopt;
  // Cheap rejections: in the ring plane the chord must reach the annulus R - r <= rho <= R + r.
  {
    const double inner = p.radius - p.tube_radius, outer = p.radius + p.tube_radius;
    auto rho2 = [&](double t) {
      const double y = ol.y() + t * dl.y(), z = ol.z() + t * dl.z();
      return y * y + z * z;
    };
    if (std::max(rho2(t0), rho2(t1)) < inner * inner) return std::nullopt;  // through the hole
    const double dd = dl.y() * dl.y() + dl.z() * dl.z();
    const double ts = dd > 0.0 ? std::clamp(-(ol.y() * dl.y() + ol.z() * dl.z()) / dd, t0, t1) : t0;
    if (rho2(ts) > outer * outer) return std::nullopt;
  }
  // Shift the parameter to the bounding-ball entry so coefficients stay O(radius).
  const Eigen::Vector3d a = ol + t0 * dl;
  const double big_r2 = p.radius * p.radius;
  const double k = a.squaredNorm() + big_r2 - p.tube_radius * p.tube_radius;
  const double m = a.dot(dl);
  const double bb = dl.y() * dl.y() + dl.z() * dl.z();
  const double ab = a.y() * dl.y() + a.z() * dl.z();
  const double aa = a.y() * a.y() + a.z() * a.z();
  // (|q|^2 + R^2 - r^2)^2 - 4 R^2 (q_y^2 + q_z^2), axis along local x.
  const double c[5] = {k * k - 4.0 * big_r2 * aa, 4.0 * m * k - 8.0 * big_r2 * ab,
                       4.0 * m * m + 2.0 * k - 4.0 * big_r2 * bb, 4.0 * m, 1.0};
  if (c[0] <= 0.0) return t0;  // the entry point (or origin) is inside the tube
  // f > 0 at s = 0; f is monotone between its critical points (roots of f'), so the first
  // root lies in the first piece whose right end is <= 0.
  const double len = t1 - t0;
  double crit[3];
  const int nc = cubic_roots(0.75 * c[3], 0.5 * c[2], 0.25 * c[1], crit);
  double a0 = 0.0;
  for (int i = 0; i < nc; ++i) {
    if (crit[i] <= a0) continue;
    if (crit[i] >= len) break;
    if (poly_eval(c, 4, crit[i]) <= 0.0) return t0 + solve_bracket(c, 4, a0, crit[i], false);
    a0 = crit[i];
  }
  if (poly_eval(c, 4, len) <= 0.0) return t0 + solve_bracket(c, 4, a0, len, false);
  return std::nullopt;
}

}  // namespace

namespace detail {

int poly_roots(const double* c, int n, double lo, double hi, double* out) {
  if (n == 1) {
    const double x = -c[0] / c[1];
    if (x >= lo && x <= hi) {
      out[0] = x;
      return 1;
    }
    return 0;
  }
  double dc[4] = {0.0, 0.0, 0.0, 0.0};
  for (int i = 1; i <= n; ++i) dc[i - 1] = i * c[i];
  double pts[6];
  const int nc = poly_roots(dc, n - 1, lo, hi, pts + 1);
  pts[0] = lo;
  pts[nc + 1] = hi;
  int count = 0;
  auto add = [&](double x) {
    if (count == 0 || x > out[count - 1]) out[count++] = x;
  };
  double fa = poly_eval(c, n, lo);
  for (int i = 0; i <= nc; ++i) {
    double a = pts[i];
    double b = pts[i + 1];
    const double fb = poly_eval(c, n, b);
    if (fa == 0.0) {
      add(a);
    } else if ((fa < 0.0) != (fb < 0.0) && fb != 0.0) {
      add(solve_bracket(c, n, a, b, fa < 0.0));
    }
    fa = fb;
  }
  if (fa == 0.0) add(hi);
  return count;
}

std::optional<double> intersect(const Primitive& p, double cy, double sy, const Eigen::Vector3d& o,
                                const Eigen::Vector3d& d, double t_max) {
  double t0 = -kInf;
  double t1 = kInf;
  switch (p.type) {
    case PrimitiveType::Box: {
      const Eigen::Vector3d ol = to_local(o - p.centre, cy, sy);
      const Eigen::Vector3d dl = to_local(d, cy, sy);
      if (!clip_slab(ol.x(), dl.x(), p.half_size.x(), t0, t1) || !clip_slab(ol.y(), dl.y(), p.half_size.y(), t0, t1) ||
          !clip_slab(ol.z(), dl.z(), p.half_size.z(), t0, t1))
        return std::nullopt;
      break;
    }
    case PrimitiveType::Cylinder: {
      const Eigen::Vector3d ol = o - p.centre;
      if (!clip_slab(ol.z(), d.z(), p.half_height, t0, t1) ||
          !clip_disc(ol.x(), ol.y(), d.x(), d.y(), p.radius, t0, t1))
        return std::nullopt;
      break;
    }
    case PrimitiveType::Sphere:
      if (!clip_ball(o - p.centre, d, p.radius, t0, t1)) return std::nullopt;
      break;
    case PrimitiveType::Ring:
      return ring_intersect(p, cy, sy, o, d, t_max);
  }
  // Convex shapes: [t0, t1] is the chord.
  if (t1 < 0.0) return std::nullopt;
  const double t = std::max(t0, 0.0);
  if (t > t_max) return std::nullopt;
  return t;
}

double signed_distance(const Primitive& p, double cy, double sy, const Eigen::Vector3d& x) {
  switch (p.type) {
    case PrimitiveType::Box: {
      const Eigen::Vector3d q = to_local(x - p.centre, cy, sy).cwiseAbs() - p.half_size;
      return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    }
    case PrimitiveType::Cylinder: {
      const Eigen::Vector3d l = x - p.centre;
      const double qa = std::hypot(l.x(), l.y()) - p.radius;
      const double qb = std::abs(l.z()) - p.half_height;
      return std::hypot(std::max(qa, 0.0), std::max(qb, 0.0)) + std::min(std::max(qa, qb), 0.0);
    }
    case PrimitiveType::Sphere:
      return (x - p.centre).norm() - p.radius;
    case PrimitiveType::Ring: {
      const Eigen::Vector3d l = to_local(x - p.centre, cy, sy);
      return std::hypot(std::hypot(l.y(), l.z()) - p.radius, l.x()) - p.tube_radius;
    }
  }
  return kInf;
}

Aabb aabb(const Primitive& p, double cy, double sy) {
  Eigen::Vector3d h = Eigen::Vector3d::Zero();
  switch (p.type) {
    case PrimitiveType::Box:
      h = {std::abs(cy) * p.half_size.x() + std::abs(sy) * p.half_size.y(),
           std::abs(sy) * p.half_size.x() + std::abs(cy) * p.half_size.y(), p.half_size.z()};
      break;
    case PrimitiveType::Cylinder: h = {p.radius, p.radius, p.half_height}; break;
    case PrimitiveType::Sphere: h = Eigen::Vector3d::Constant(p.radius); break;
    case PrimitiveType::Ring:
      h = {p.radius * std::abs(sy) + p.tube_radius, p.radius * std::abs(cy) + p.tube_radius,
           p.radius + p.tube_radius};
      break;
  }
  Aabb out;
  out.min = p.centre - h;
  out.max = p.centre + h;
  return out;
}

bool overlaps(const Primitive& p, double cy, double sy, const Aabb& box) {
  const Aabb pb = aabb(p, cy, sy);
  for (int i = 0; i < 3; ++i)
    if (!(pb.min[i] < box.max[i] && box.min[i] < pb.max[i])) return false;
  const Eigen::Vector3d bc = 0.5 * (box.min + box.max);
  const Eigen::Vector3d bh = 0.5 * (box.max - box.min);
  switch (p.type) {
    case PrimitiveType::Box: {
      // 2D separating axes in xy: the box's own axes (world axes were tested by the AABBs).
      const Eigen::Vector3d dl = to_local(bc - p.centre, cy, sy);
      const double ex = std::abs(cy) * bh.x() + std::abs(sy) * bh.y();
      const double ey = std::abs(sy) * bh.x() + std::abs(cy) * bh.y();
      return std::abs(dl.x()) < p.half_size.x() + ex && std::abs(dl.y()) < p.half_size.y() + ey;
    }
    case PrimitiveType::Cylinder: {
      const double dx = std::max({box.min.x() - p.centre.x(), 0.0, p.centre.x() - box.max.x()});
      const double dy = std::max({box.min.y() - p.centre.y(), 0.0, p.centre.y() - box.max.y()});
      return dx * dx + dy * dy < p.radius * p.radius;
    }
    case PrimitiveType::Sphere: {
      const Eigen::Vector3d q = (box.min - p.centre).cwiseMax(p.centre - box.max).cwiseMax(0.0);
      return q.squaredNorm() < p.radius * p.radius;
    }
    case PrimitiveType::Ring: {
      const double half_diag = bh.norm();
      const double sd = signed_distance(p, cy, sy, bc);
      if (sd >= half_diag) return false;
      if (sd < 0.0) return true;
      // Sample the centre circle near the box: a point of the tube lies in the open box iff
      // some centre-circle point is closer than tube_radius to it.
      const Eigen::Vector3d l = to_local(bc - p.centre, cy, sy);
      const double phi_c = std::atan2(l.z(), l.y());
      const double reach = half_diag + p.tube_radius;
      const double span = reach >= p.radius ? kPi : 2.0 * std::asin(reach / p.radius);
      const double step = (2.0 * bh.minCoeff() / 64.0) / p.radius;
      const int n = std::min(8192, static_cast<int>(std::ceil(2.0 * span / step)) + 1);
      const Eigen::Vector3d u(-sy, cy, 0.0);
      const double r2 = p.tube_radius * p.tube_radius;
      for (int i = 0; i <= n; ++i) {
        const double phi = phi_c - span + 2.0 * span * i / n;
        const Eigen::Vector3d q = p.centre + p.radius * (std::cos(phi) * u + Eigen::Vector3d(0, 0, std::sin(phi)));
        const Eigen::Vector3d g = (box.min - q).cwiseMax(q - box.max).cwiseMax(0.0);
        if (g.squaredNorm() < r2) return true;
      }
      return false;
    }
  }
  return false;
}

}  // namespace detail

std::string_view to_string(PrimitiveType type) noexcept {
  switch (type) {
    case PrimitiveType::Box: return "box";
    case PrimitiveType::Cylinder: return "cylinder";
    case PrimitiveType::Ring: return "ring";
    case PrimitiveType::Sphere: return "sphere";
  }
  return "unknown";
}

Primitive Primitive::box(SemanticClass cls, const Eigen::Vector3d& centre, const Eigen::Vector3d& half_size,
                         double yaw) {
  Primitive p;
  p.type = PrimitiveType::Box;
  p.cls = cls;
  p.centre = centre;
  p.half_size = half_size;
  p.yaw = yaw;
  return p;
}

Primitive Primitive::cylinder(SemanticClass cls, const Eigen::Vector3d& centre, double radius, double half_height) {
  Primitive p;
  p.type = PrimitiveType::Cylinder;
  p.cls = cls;
  p.centre = centre;
  p.radius = radius;
  p.half_height = half_height;
  return p;
}

Primitive Primitive::ring(SemanticClass cls, const Eigen::Vector3d& centre, double radius, double tube_radius,
                          double yaw) {
  Primitive p;
  p.type = PrimitiveType::Ring;
  p.cls = cls;
  p.centre = centre;
  p.radius = radius;
  p.tube_radius = tube_radius;
  p.yaw = yaw;
  return p;
}

Primitive Primitive::sphere(SemanticClass cls, const Eigen::Vector3d& centre, double radius) {
  Primitive p;
  p.type = PrimitiveType::Sphere;
  p.cls = cls;
  p.centre = centre;
  p.radius = radius;
  return p;
}

Status Primitive::validate() const {
  const std::string name = "Primitive(" + std::string(to_string(type)) + ")";
  if (!centre.allFinite() || !std::isfinite(yaw)) return Status::failure(name + ": centre and yaw must be finite");
  if (cls == SemanticClass::Empty || cls == SemanticClass::Floor)
    return Status::failure(name + ": class must be an obstacle class, not empty or floor");
  switch (type) {
    case PrimitiveType::Box:
      if (!(half_size.array() > 0.0).all() || !half_size.allFinite())
        return Status::failure(name + ".half_size: every extent must be > 0");
      break;
    case PrimitiveType::Cylinder:
      if (!(radius > 0.0 && half_height > 0.0 && std::isfinite(radius) && std::isfinite(half_height)))
        return Status::failure(name + ": radius and half_height must be > 0");
      break;
    case PrimitiveType::Sphere:
      if (!(radius > 0.0 && std::isfinite(radius))) return Status::failure(name + ".radius must be > 0");
      break;
    case PrimitiveType::Ring:
      if (!(tube_radius > 0.0 && radius > tube_radius && std::isfinite(radius)))
        return Status::failure(name + ": need 0 < tube_radius < radius");
      break;
  }
  return Status::ok();
}

std::optional<double> Primitive::intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                           double t_max) const {
  return detail::intersect(*this, std::cos(yaw), std::sin(yaw), origin, dir, t_max);
}

double Primitive::signed_distance(const Eigen::Vector3d& p) const {
  return detail::signed_distance(*this, std::cos(yaw), std::sin(yaw), p);
}

Aabb Primitive::aabb() const { return detail::aabb(*this, std::cos(yaw), std::sin(yaw)); }

bool Primitive::overlaps(const Aabb& box) const {
  return detail::overlaps(*this, std::cos(yaw), std::sin(yaw), box);
}

}  // namespace henav::sim
