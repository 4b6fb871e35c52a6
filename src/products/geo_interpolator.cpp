// GeoInterpolator: DSL -> GSE -> GSM per sample from cubics through exact
// evaluations of the geometry (the accuracy argument is beside the class in
// coordinates.h). at() and frame() share eval(), so one sample and a frame
// of them give the same bits.
#include <algorithm>
#include <cmath>
#include <limits>

#include "fgmcal/coordinates.h"

namespace fgmcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// geo_frame's calendar ends here: beyond, every GSE/GSM value is NaN.
constexpr double kNoCalendar = 1e11;
// The Chebyshev nodes of [-1, 1] for a cubic, cos((2j + 1) pi / 8): the
// smallest worst-case interpolation error for 4 nodes (the 2^-3 above).
constexpr std::array<double, 4> kNodes{-0.92387953251128675613, -0.38268343236508977173, 0.38268343236508977173,
                                       0.92387953251128675613};

double number(const GeoTransform& x, size_t e) {
  if (e < 9) return x.axes[e / 3][e % 3];
  return e == 9 ? x.gsm_cos : x.gsm_sin;
}

}  // namespace

void GeoInterpolator::build(const Attitude& att, double t) {
  // t / 64 and its multiples are exact (a power of two), so t lies in its cell; +-1e11 (the
  // calendar's end, at() NaN beyond) are grid lines, so no piece holds both sides.
  const double cell = std::floor(t * (1.0 / kGeoPieceSeconds)) * kGeoPieceSeconds;
  const auto [before, after] = att.knots_around(t);
  lo_ = std::max(cell, before);
  hi_ = std::min(cell + kGeoPieceSeconds, after);
  const double half = 0.5 * (hi_ - lo_);
  p_.mid = lo_ + half;
  const bool cubic = hi_ - lo_ >= kGeoShortPiece;
  std::array<double, 4> u{};  // the nodes' offsets from the middle, as evaluated
  std::array<GeoTransform, 4> f{};
  for (size_t j = 0; j < (cubic ? 4u : 2u); ++j) {
    const double tj = cubic ? p_.mid + half * kNodes[j] : (j == 0 ? lo_ : hi_);
    // The piece's UT day is lo_'s (hi_ may be the next midnight: its left limit).
    f[j] = geo_transform(att, tj, lo_);
    u[j] = tj - p_.mid;
  }
  p_.x = {u[0], cubic ? u[1] : 0.0, cubic ? u[2] : 0.0};
  for (size_t e = 0; e < kNumbers; ++e) {
    const double v0 = number(f[0], e), v1 = number(f[1], e);
    const double d01 = (v1 - v0) / (u[1] - u[0]);
    p_.d[0][e] = v0;
    p_.d[1][e] = d01;
    p_.d[2][e] = p_.d[3][e] = 0.0;
    if (!cubic) continue;
    const double v2 = number(f[2], e), v3 = number(f[3], e);
    const double d12 = (v2 - v1) / (u[2] - u[1]), d23 = (v3 - v2) / (u[3] - u[2]);
    const double d012 = (d12 - d01) / (u[2] - u[0]), d123 = (d23 - d12) / (u[3] - u[1]);
    p_.d[2][e] = d012;
    p_.d[3][e] = (d123 - d012) / (u[3] - u[0]);
  }
  att_ = &att;
  have_ = true;
}

inline GeoVectors GeoInterpolator::eval(const Piece& p, double t, const Vec3& b) {
  const double u = t - p.mid;
  const double u0 = u - p.x[0], u1 = u - p.x[1], u2 = u - p.x[2];
  std::array<double, kNumbers> m{};
  for (size_t e = 0; e < kNumbers; ++e) m[e] = p.d[0][e] + u0 * (p.d[1][e] + u1 * (p.d[2][e] + u2 * p.d[3][e]));
  Vec3 gse{};
  for (size_t r = 0; r < 3; ++r) gse[r] = b[0] * m[r] + b[1] * m[3 + r] + b[2] * m[6 + r];
  const double c = m[9], s = m[10];
  return {gse, {gse[0], c * gse[1] + s * gse[2], -s * gse[1] + c * gse[2]}};
}

GeoVectors GeoInterpolator::at(const Attitude& att, double t, const Vec3& b) {
  if (!(std::fabs(t) < kNoCalendar)) return {{kNaN, kNaN, kNaN}, {kNaN, kNaN, kNaN}};
  if (!holds(att, t)) build(att, t);
  return eval(p_, t, b);
}

// Samples [from, to) of one piece: a loop without a branch over a copy of the
// piece, which the compiler vectorises (the nine arrays, more than it checks
// for overlap at run time, do not overlap: __restrict).
template <bool kGse, bool kGsm>
void GeoInterpolator::run(const Piece& piece, double start, double rate, size_t from, size_t to,
                          const double* __restrict bx, const double* __restrict by, const double* __restrict bz,
                          double* __restrict ex, double* __restrict ey, double* __restrict ez, double* __restrict mx,
                          double* __restrict my, double* __restrict mz) {
  const Piece p = piece;
  // The index as an int: the same double as TimeAxis::at's size_t, a conversion SSE2 has for vectors.
  for (size_t i = from; i < to; ++i) {
    const GeoVectors g = eval(p, start + static_cast<double>(static_cast<int>(i)) / rate, {bx[i], by[i], bz[i]});
    if constexpr (kGse) {
      ex[i] = g.gse[0];
      ey[i] = g.gse[1];
      ez[i] = g.gse[2];
    }
    if constexpr (kGsm) {
      mx[i] = g.gsm[0];
      my[i] = g.gsm[1];
      mz[i] = g.gsm[2];
    }
  }
}

void GeoInterpolator::frame(const Attitude& att, double start, double rate, size_t n, const double* bx,
                            const double* by, const double* bz, const GeoOutput& o) {
  const auto time = [&](size_t i) { return start + static_cast<double>(i) / rate; };  // TimeAxis::at
  const bool gse = o.gse_x != nullptr, gsm = o.gsm_x != nullptr;
  const auto some = [&](size_t from, size_t to) {
    if (gse && gsm)
      run<true, true>(p_, start, rate, from, to, bx, by, bz, o.gse_x, o.gse_y, o.gse_z, o.gsm_x, o.gsm_y, o.gsm_z);
    else if (gse)
      run<true, false>(p_, start, rate, from, to, bx, by, bz, o.gse_x, o.gse_y, o.gse_z, o.gsm_x, o.gsm_y, o.gsm_z);
    else if (gsm)
      run<false, true>(p_, start, rate, from, to, bx, by, bz, o.gse_x, o.gse_y, o.gse_z, o.gsm_x, o.gsm_y, o.gsm_z);
  };
  size_t i = 0;
  while (i < n) {
    const double t = time(i);
    if (!(rate > 0.0 && rate < std::numeric_limits<double>::infinity()) || !(std::fabs(t) < kNoCalendar)) {
      const GeoVectors g = at(att, t, {bx[i], by[i], bz[i]});  // NaN, or a sample at a time
      for (size_t r = 0; r < 3; ++r) {
        if (gse) std::array<double*, 3>{o.gse_x, o.gse_y, o.gse_z}[r][i] = g.gse[r];
        if (gsm) std::array<double*, 3>{o.gsm_x, o.gsm_y, o.gsm_z}[r][i] = g.gsm[r];
      }
      ++i;
      continue;
    }
    if (!holds(att, t)) build(att, t);
    // The samples in this piece: times increase with i (rate > 0, rounding is monotonic).
    const double ahead = std::floor((hi_ - t) * rate);
    size_t end = ahead >= static_cast<double>(n - i) ? n : i + 1 + static_cast<size_t>(ahead);
    while (end > i + 1 && !(time(end - 1) < hi_)) --end;
    while (end < n && time(end) < hi_) ++end;
    some(i, end);
    i = end;
  }
}

GeoVectors dsl_to_geo(const Attitude& att, double t, const Vec3& b_dsl) {
  GeoInterpolator g;
  return g.at(att, t, b_dsl);
}

}  // namespace fgmcal
