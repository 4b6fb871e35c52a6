// The mission's chunk model and its fit (fit_chunk): the merit function of
// thm_cal_fgm_spintone_removal.pro, minimised by details/bfgs.h.
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "details/bfgs.h"
#include "fgmcal/spin_tone.h"

namespace fgmcal {
namespace {

using details::kN;
using details::Vec;

// cos and sin of p2 (k - p3) for k = 0..n-1. An exact sincos every 16
// samples and angle-addition steps between: the values agree with the
// library's to ~1e-15 relative, at a seventh of its cost (the fits are the
// cost of the whole removal). Pure IEEE arithmetic, so the same on every machine.
void chunk_trig(double p2, double p3, size_t n, double* c, double* s) {
  const double cw = std::cos(p2), sw = std::sin(p2);
  for (size_t k0 = 0; k0 < n; k0 += 16) {
    const double th = p2 * (static_cast<double>(k0) - p3);
    c[k0] = std::cos(th);
    s[k0] = std::sin(th);
  }
  // The blocks' steps are independent chains: interleaved, they overlap.
  for (size_t j = 1; j < 16; ++j) {
    for (size_t k = j; k < n; k += 16) {
      c[k] = c[k - 1] * cw - s[k - 1] * sw;
      s[k] = s[k - 1] * cw + c[k - 1] * sw;
    }
  }
}

// The mission's merit function and its gradient (fitfunct_cosplus and
// fitfunct_diff_cosplus), in the same order of operations. The trig of the
// last (p2, p3) is kept: the gradient is asked for where the line search
// last evaluated the function.
struct Objective {
  std::span<const double> y;
  mutable std::vector<double> c, s;
  mutable double p2 = std::numeric_limits<double>::quiet_NaN(), p3 = 0.0;

  explicit Objective(std::span<const double> yy) : y(yy), c(yy.size()), s(yy.size()) {}

  void trig(const Vec& p) const {
    if (p[2] == p2 && p[3] == p3) return;
    p2 = p[2];
    p3 = p[3];
    chunk_trig(p2, p3, y.size(), c.data(), s.data());
  }

  // Four partial sums (the order differs from IDL's TOTAL in the last bits,
  // as the trig does) let the loops overlap.
  double value(const Vec& p) const {
    trig(p);
    const size_t n = y.size();
    double acc[4] = {0, 0, 0, 0};
    size_t k = 0;
    for (; k + 4 <= n; k += 4)
      for (size_t l = 0; l < 4; ++l) {
        const double x = static_cast<double>(k + l);
        const double d = (p[0] + p[1] * x) * c[k + l] + p[4] - y[k + l];
        acc[l] += d * d;
      }
    for (; k < n; ++k) {
      const double x = static_cast<double>(k);
      const double d = (p[0] + p[1] * x) * c[k] + p[4] - y[k];
      acc[0] += d * d;
    }
    return ((acc[0] + acc[1]) + (acc[2] + acc[3])) / static_cast<double>(n);
  }

  Vec gradient(const Vec& p) const {
    trig(p);
    const size_t n = y.size();
    const double two_over_n = 2.0 / static_cast<double>(n);
    double g[5][4] = {};
    const auto term = [&](size_t k, size_t l) {
      const double x = static_cast<double>(k);
      const double partx0 = x - p[3];
      const double partab = p[0] + p[1] * x;
      const double part2 = (partab * c[k] + p[4] - y[k]) * two_over_n;
      const double dda1 = part2 * c[k];
      const double ddomega1 = part2 * partab * s[k];
      g[0][l] += dda1;
      g[1][l] += x * dda1;
      g[2][l] -= ddomega1 * partx0;
      g[3][l] += ddomega1;
      g[4][l] += part2;
    };
    size_t k = 0;
    for (; k + 4 <= n; k += 4)
      for (size_t l = 0; l < 4; ++l) term(k + l, l);
    for (; k < n; ++k) term(k, 0);
    Vec out{};
    for (size_t i = 0; i < 5; ++i) out[i] = (g[i][0] + g[i][1]) + (g[i][2] + g[i][3]);
    out[3] *= p[2];  // d/dx0 = P2 * sum(part2 partab sin)
    return out;
  }
};

}  // namespace

SpinToneConstants spin_tone_constants(DataType type) {
  switch (type) {
    case DataType::kFge:
      return {0.125, 20, 15.0 * 60.0, 120, 1.0};
    case DataType::kFgh:
      return {0.0078125, 320, 5.0 * 60.0, 40, 1.0 / std::sqrt(3.0)};
    case DataType::kFgl:
    default:
      return {0.25, 10, 15.0 * 60.0, 120, 1.0};
  }
}

ChunkFit fit_chunk(std::span<const double> y) {
  assert(y.size() >= 2);
  ChunkFit r;
  // MAX with subscript_min: the first maximum and the first minimum.
  size_t imax = 0, imin = 0;
  for (size_t k = 1; k < y.size(); ++k) {
    if (y[k] > y[imax]) imax = k;
    if (y[k] < y[imin]) imin = k;
  }
  const double ymax = y[imax], ymin = y[imin];
  const double dist = std::fabs(static_cast<double>(imax) - static_cast<double>(imin));
  Vec p{(ymax - ymin) / 2.0, 0.0, std::numbers::pi / dist, static_cast<double>(imax), (ymax + ymin) / 2.0};
  for (double v : p)
    if (!std::isfinite(v)) return r;
  for (double v : y)
    if (!std::isfinite(v)) return r;
  const Objective obj(y);
  double fmin = 0.0;
  r.ok = details::bfgs(obj, &p, &fmin, &r.iterations);
  r.p = p;
  r.fmin = fmin;
  return r;
}

}  // namespace fgmcal
