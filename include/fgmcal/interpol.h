// IDL's linear INTERPOL, which the mission's code uses for every table it
// reads between rows (the spin-tone knots, the attitude, the spin-harmonic
// tables): VALUE_LOCATE's segment clamped to a valid pair, so a value below
// the first knot or above the last is extrapolated from the first two or the
// last two.
// Thread-safety: pure functions.
#pragma once

#include <algorithm>
#include <cstddef>

namespace fgmcal {

// The segment [i, i+1] of `n` increasing knots, key(k) the k-th, that
// INTERPOL uses at u. REQUIRES: n >= 2.
template <typename Key>
size_t interpol_segment(size_t n, double u, Key key) {
  // VALUE_LOCATE: the last knot <= u (a binary search), then clamped.
  size_t lo = 0, hi = n;  // the first knot > u is in [lo, hi]
  while (lo < hi) {
    const size_t mid = lo + (hi - lo) / 2;
    if (u < key(mid))
      hi = mid;
    else
      lo = mid + 1;
  }
  return lo == 0 ? 0 : std::min(lo - 1, n - 2);
}

// The value at u on the line through (x0, v0) and (x1, v1), in INTERPOL's order of operations.
inline double interpol_linear(double u, double x0, double x1, double v0, double v1) {
  return (u - x0) * (v1 - v0) / (x1 - x0) + v0;
}

}  // namespace fgmcal
