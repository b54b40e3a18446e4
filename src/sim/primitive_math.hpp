#pragma once
// Internal: primitive queries with the yaw's cosine and sine precomputed (the world index
// caches them so the raycast hot loop calls no trigonometry).
#include <optional>

#include <Eigen/Core>

#include "henav/sim/primitive.hpp"

namespace henav::sim::detail {

std::optional<double> intersect(const Primitive& p, double cy, double sy, const Eigen::Vector3d& o,
                                const Eigen::Vector3d& d, double t_max);
double signed_distance(const Primitive& p, double cy, double sy, const Eigen::Vector3d& x);
bool overlaps(const Primitive& p, double cy, double sy, const Aabb& box);
Aabb aabb(const Primitive& p, double cy, double sy);

// Real roots of sum c[i] x^i (degree n <= 4, c[n] != 0) in [lo, hi], ascending; returns the count.
int poly_roots(const double* c, int n, double lo, double hi, double* out);

}  // namespace henav::sim::detail
