// The coordinate systems of the products: SSL -> DSL (despin), DSL -> GSE ->
// GSM as SPEDAS thm_cotrans computes them (MISSION_PROCESSING.md section 5),
// evaluated in double precision (as pyspedas does; SPEDAS uses single
// precision for the sun, dipole and GSM angle: up to ~3e-3 nT apart at 6500 nT).
//
// Conventions (stated once, here):
//  - phase: phi from the sample's phase reference (phase_reference.h); at the
//    sun pulse SSL x looks at the sun. B_dsl = Rz(phi) B_ssl.
//  - attitude: the spin axis right ascension and declination in GEI of date,
//    degrees, the values to use (spin-axis corrections already applied).
//  - times: unix seconds UTC, no leap seconds.
// Thread-safety: pure functions; an Attitude is immutable after load.
#pragma once

#include <array>
#include <cmath>
#include <numbers>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fgmcal/status.h"

namespace fgmcal {

using Vec3 = std::array<double, 3>;

// sin and cos of a despin phase, within 3e-16 of libm's (worst over
// |phi| < 1e6, the products' tests): libm's pair costs ~25 ns (a rounding
// mode saved and restored each call), the despin's largest part. A
// Cody-Waite reduction by pi/2 (k pi/2 exact for |k| < 2^20: pi/2's head
// has 33 bits, its tail's error is k * 1e-27), then fdlibm's kernel
// polynomials on [-pi/4, pi/4] (< 1 ulp each) and the quadrant chosen
// without a branch, so a loop of it vectorises; the same bits whether
// vectorised or not (-ffp-contract=off, no reassociation). Beyond 1e6 rad (a
// pulse 5 days before the sample at a 3 s spin) and for NaN: libm.
struct SinCos {
  double sin, cos;
};
inline constexpr double kFastSinCosLimit = 1.0e6;  // |phi| / (pi / 2) < 2^20
// REQUIRES: |phi| < kFastSinCosLimit (else spin_sincos).
inline SinCos spin_sincos_fast(double phi) {
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPio2Hi = 1.57079632673412561417e+00;  // 33 bits: k * kPio2Hi is exact
  constexpr double kPio2Lo = 6.07710050650619224932e-11;  // pi/2 - kPio2Hi
  constexpr double kRound = 0x1.8p52;                     // adding it rounds to an integer (ulp 1)
  const double k = (phi * kTwoOverPi + kRound) - kRound;  // the nearest integer to phi / (pi / 2)
  const double r = (phi - k * kPio2Hi) - k * kPio2Lo;
  const double z = r * r, w = z * z;
  // fdlibm __kernel_sin and __kernel_cos (musl's arrangement), |r| <= pi/4.
  const double sr = 8.33333333332248946124e-03 + z * (-1.98412698298579493134e-04 + z * 2.75573137070700676789e-06) +
                    z * w * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10);
  const double s = r + z * r * (-1.66666666666666324348e-01 + z * sr);
  const double cr =
      z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03 + z * 2.48015872894767294178e-05)) +
      w * w * (-2.75573143513906633035e-07 + z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11));
  const double hz = 0.5 * z, one_minus_hz = 1.0 - hz;
  const double c = one_minus_hz + (((1.0 - one_minus_hz) - hz) + z * cr);
  // The quadrant: k - 4 round(k / 4) in {-2, ..., 2} (k / 4 is exact), chosen by
  // comparisons and negations, which vectorise (SSE2 has no such bit casts).
  const double q = k - 4.0 * ((k * 0.25 + kRound) - kRound);
  const bool odd = q == 1.0 || q == -1.0;
  const double sv = odd ? c : s, cv = odd ? s : c;
  return {q < -0.5 || q > 1.5 ? -sv : sv, q > 0.5 || q < -1.5 ? -cv : cv};
}
inline SinCos spin_sincos(double phi) {
  if (!(std::fabs(phi) < kFastSinCosLimit)) return {std::sin(phi), std::cos(phi)};
  return spin_sincos_fast(phi);
}

// B_dsl = Rz(phi) B_ssl, given phi's sin and cos.
inline Vec3 rotate_z(const SinCos& sc, double x, double y, double z) {
  return {sc.cos * x - sc.sin * y, sc.sin * x + sc.cos * y, z};
}
// B_dsl = Rz(phi) B_ssl. The daemon's DSL frames (despin_frame) and `fgmcal
// apply --coordinates dsl` both come here, so the two agree bit for bit.
inline Vec3 ssl_to_dsl(double phi, double x, double y, double z) {
  return rotate_z(spin_sincos(phi), x, y, z);
}

// The spin axis attitude over time: rows (time, ra, dec), strictly
// increasing times, at least two rows. Right ascension is unwrapped at load
// (a step of more than 180 degrees between rows is taken as a crossing of
// 0/360), where SPEDAS interpolates the raw values; the two differ only
// between rows that straddle 0/360.
class Attitude {
 public:
  struct Row {
    double time, ra, dec;  // unix s, degrees, degrees
  };
  // Parses CSV text with the header `time,spinras,spindec` (time in unix s
  // or ISO-8601 UTC). Errors name `source:line` and the reason.
  static Result<Attitude> parse(std::string_view text, const std::string& source);
  static Result<Attitude> load(const std::string& path);
  // The same checks over rows from elsewhere (a state CDF, attitude_file.h):
  // times increasing, declinations in [-90, 90], right ascensions unwrapped,
  // at least two rows. Errors name `source` and the row (0-based).
  static Result<Attitude> from_rows(std::vector<Row> rows, const std::string& source);

  // The attitude at t (IDL INTERPOL: linear within a row pair, extrapolated
  // linearly from the first two or last two rows outside the span).
  // Returns {ra, dec} in degrees.
  std::array<double, 2> at(double t) const;
  // The rows' times around t, where at() has its kinks: the last <= t and
  // the first > t (-inf, +inf past the ends).
  std::array<double, 2> knots_around(double t) const;
  // Returns true iff t lies within [first row, last row].
  bool covers(double t) const { return t >= rows_.front().time && t <= rows_.back().time; }
  double first_time() const { return rows_.front().time; }
  double last_time() const { return rows_.back().time; }
  size_t size() const { return rows_.size(); }

 private:
  std::vector<Row> rows_;
};

// The Earth-related geometry of one instant (the sun direction, the GEI ->
// GSE matrix and the GSE -> GSM rotation), as cotrans_lib computes them.
struct GeoFrame {
  std::array<Vec3, 3> gei_to_gse;       // rows: sun (gs), gegs, ecliptic pole (ge)
  double gsm_cos = 1.0, gsm_sin = 0.0;  // cdze, sdze: the rotation about GSE x into GSM
  double gst_deg = 0.0;                 // Greenwich sidereal time
};
GeoFrame geo_frame(double t);
// The same with the dipole of the UT day of `dipole_day` (the rest at t): at
// a midnight t, the limit of the day before (the dipole steps at 00:00).
GeoFrame geo_frame(double t, double dipole_day);

// The dipole axis in GEO (cdipdir): constant through each UT day.
Vec3 dipole_direction_geo(int year, int day_of_year);

// DSL -> GSE with the spin axis (ra, dec in degrees) at t: the DSL axes
// expressed in GSE, applied to b. REQUIRES: g = geo_frame(t).
Vec3 dsl_to_gse(const GeoFrame& g, double ra_deg, double dec_deg, const Vec3& b);
// GSE -> GSM: a rotation about x.
inline Vec3 gse_to_gsm(const GeoFrame& g, const Vec3& b) {
  return {b[0], g.gsm_cos * b[1] + g.gsm_sin * b[2], -g.gsm_sin * b[1] + g.gsm_cos * b[2]};
}

// The DSL -> GSE -> GSM transform of one instant: the DSL axes in GSE and
// the GSM rotation.
struct GeoTransform {
  std::array<Vec3, 3> axes{};  // DSL x, y, z expressed in GSE
  double gsm_cos = 1.0, gsm_sin = 0.0;
};
GeoTransform geo_transform(const Attitude& att, double t);
GeoTransform geo_transform(const Attitude& att, double t, double dipole_day);  // as geo_frame's

// The transform at a sample time, interpolated between exact evaluations
// (geo_transform, ~0.35 us each: bench/products_bench.cpp). Pieces: the cells
// of a grid of kGeoPieceSeconds in unix time, cut at the attitude's rows (its
// linear interpolation has a kink there). Each piece [lo, hi) lies within one
// UT day (86400 s is a multiple of 64 s), so no piece interpolates across the
// dipole's step at midnight (and every node takes lo's day: hi may be the next
// midnight). In a piece each of the 11 numbers (the DSL axes in GSE, the GSM
// cos and sin) is the cubic through its exact values at the 4 Chebyshev nodes
// of [lo, hi), in Newton form on the nodes' times as evaluated (a node's time
// rounds by up to 1.2e-7 s: taken as exact, 7.3e-5 rad/s * 1.2e-7 s = 9e-12 of
// |B|). The accuracy argument: the geometry turns at most with the Earth (the
// dipole with GST, w = 7.3e-5 rad/s; the sun and the spin axis far slower), so
// each number's fourth derivative is of order w^4 and the cubic departs from
// it by at most w^4 L^4 / (4! 2^3 2^4) = (7.3e-5 * 64)^4 / 3072 = 1.5e-13 of
// |B| (L = 64 s). Measured over whole days, midnights and attitude rows
// included: at most 3.1e-13 of |B|, about the exact formula's own rounding
// noise (its day number, ~4.4e4, rounds to 7e-12 days: ~1e-13 rad of GST and
// of the sun's longitude;
// Coordinates.TheGeoInterpolationIsWithinItsBoundOverWholeDays); the bound is
// 1e-11. A piece shorter than kGeoShortPiece is linear between its ends (the
// error (w L)^2 / 8 < 1e-15). The pieces and their cubics depend only on
// absolute times and the attitude, not on where a frame starts, so every
// caller (the daemon, `fgmcal apply`, one sample or a frame) gets the same
// bits.
inline constexpr double kGeoPieceSeconds = 64.0;      // a power of two: t / 64 and the cells are exact
inline constexpr double kGeoShortPiece = 1.0 / 1024;  // shorter: linear (the nodes would be too close)

struct GeoVectors {
  Vec3 gse, gsm;
};

// Where GeoInterpolator::frame writes: x, y, z of GSE and of GSM; either
// triple may be null (not wanted).
struct GeoOutput {
  double *gse_x = nullptr, *gse_y = nullptr, *gse_z = nullptr;
  double *gsm_x = nullptr, *gsm_y = nullptr, *gsm_z = nullptr;
};

// Memoises the piece of the last time asked. Thread-safety: one per thread.
// Allocation: none.
class GeoInterpolator {
 public:
  // GSE and GSM of b_dsl at t; NaN for |t| >= 1e11 (no calendar).
  GeoVectors at(const Attitude& att, double t, const Vec3& b_dsl);
  // The same for n samples at start + i / rate (TimeAxis::at), bit for bit
  // what at() gives each, in loops the compiler vectorises. REQUIRES: n < 2^31.
  void frame(const Attitude& att, double start, double rate, size_t n, const double* bx, const double* by,
             const double* bz, const GeoOutput& out);
  // The attitude changed (a reload: the new one may live at the old address).
  void invalidate() { have_ = false; }

 private:
  static constexpr size_t kNumbers = 11;  // axes[k][r] at 3k + r, then gsm cos, gsm sin
  // A piece's cubics in Newton form in u = t - mid:
  // p(u) = f0 + (u - x0)(d1 + (u - x1)(d2 + (u - x2) d3)).
  struct Piece {
    double mid = 0.0;
    std::array<double, 3> x{};
    std::array<std::array<double, kNumbers>, 4> d{};  // f0, d1, d2, d3 of each number
  };
  static GeoVectors eval(const Piece& p, double t, const Vec3& b);
  template <bool kGse, bool kGsm>
  static void run(const Piece& p, double start, double rate, size_t from, size_t to, const double* bx, const double* by,
                  const double* bz, double* ex, double* ey, double* ez, double* mx, double* my, double* mz);
  bool holds(const Attitude& att, double t) const { return have_ && &att == att_ && t >= lo_ && t < hi_; }
  void build(const Attitude& att, double t);

  const Attitude* att_ = nullptr;
  bool have_ = false;
  double lo_ = 0.0, hi_ = 0.0;
  Piece p_;
};

// GSE and GSM of b_dsl at t (the same values as a GeoInterpolator's).
GeoVectors dsl_to_geo(const Attitude& att, double t, const Vec3& b_dsl);

}  // namespace fgmcal
