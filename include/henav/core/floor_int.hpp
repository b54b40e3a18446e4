#pragma once
// floor(x) as an int, saturating at +-1e9 (NaN gives -1e9): the cell lookups of the map and the
// planners. A truncating cast corrected for negatives; std::floor is a long SSE2 sequence in a
// baseline x86-64 build, and these lookups are the planners' hot path. Branch-free: the clamps
// compile to maxsd / minsd (a NaN fails the first comparison and becomes -1e9).
namespace henav {

inline int floor_to_int(double x) noexcept {
  x = x > -1e9 ? x : -1e9;
  x = x < 1e9 ? x : 1e9;
  const int i = static_cast<int>(x);
  return i - (static_cast<double>(i) > x ? 1 : 0);
}

}  // namespace henav
