// The IDL library routines the spin-tone batch algorithm leans on, with
// IDL's semantics: MEAN, STDDEV (n - 1 denominator) and INTERPOL (linear,
// VALUE_LOCATE's clamped segment, extrapolating at both ends).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>

#include "fgmcal/interpol.h"

namespace fgmcal::details {

inline double mean_of(std::span<const double> v) {
  double s = 0.0;
  for (double d : v) s += d;
  return s / static_cast<double>(v.size());
}

// IDL STDDEV: sqrt of the sample variance about the mean, n - 1 denominator.
inline double idl_stddev(std::span<const double> v) {
  const double m = mean_of(v);
  double s = 0.0;
  for (double d : v) s += (d - m) * (d - m);
  return std::sqrt(s / (static_cast<double>(v.size()) - 1.0));
}

// IDL INTERPOL (linear) at u between knots xs (increasing).
inline double interpolate(std::span<const double> xs, std::span<const double> vs, double u) {
  const size_t i = interpol_segment(xs.size(), u, [&](size_t k) { return xs[k]; });
  return interpol_linear(u, xs[i], xs[i + 1], vs[i], vs[i + 1]);
}

}  // namespace fgmcal::details
