#include "fgmcal/coordinates.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "fgmcal/phase_reference.h"

namespace fgmcal {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(Attitude, ParsesUnixAndIsoTimesWithBomCrlfAndComments) {
  auto a = Attitude::parse(
      "\xEF\xBB\xBFtime,spinras,spindec\r\n# state\r\n1600000000,10,20\r\n"
      "2020-09-13T12:27:40Z,11,21\r\n",
      "att.csv");
  ASSERT_TRUE(a.is_ok()) << a.status().message();
  EXPECT_EQ(a.value().size(), 2u);
  const auto v = a.value().at(1600000030.0);
  EXPECT_DOUBLE_EQ(v[0], 10.5);  // 12:27:40Z is 1600000060
  EXPECT_DOUBLE_EQ(v[1], 20.5);
}

TEST(Attitude, ErrorsNameTheLineAndTheReason) {
  auto a = Attitude::parse("time,spinras,spindec\n1,2,3\n0,2,3\n", "a.csv");
  ASSERT_FALSE(a.is_ok());
  EXPECT_EQ(a.status().message(), "a.csv:3: time does not increase");
  a = Attitude::parse("time,spinras,spindec\n1,2,95\n2,2,3\n", "a.csv");
  EXPECT_NE(a.status().message().find("a.csv:2: spindec"), std::string::npos);
  a = Attitude::parse("time,ra,dec\n", "a.csv");
  EXPECT_NE(a.status().message().find("a.csv:1: expected the header"), std::string::npos);
  a = Attitude::parse("time,spinras,spindec\n1,2,3\n", "a.csv");
  EXPECT_NE(a.status().message().find("at least two rows"), std::string::npos);
  a = Attitude::parse("time,spinras,spindec\n1e20,2,3\n2e20,2,3\n", "a.csv");  // no calendar date
  EXPECT_NE(a.status().message().find("a.csv:2: time"), std::string::npos);
  a = Attitude::parse("time,spinras,spindec\n1,x,3\n2,2,3\n", "a.csv");
  EXPECT_NE(a.status().message().find("a.csv:2: spinras"), std::string::npos);
}

TEST(Attitude, RightAscensionIsUnwrappedAcross360AndExtrapolated) {
  auto a = Attitude::parse("time,spinras,spindec\n0,359,10\n60,1,12\n", "a.csv");
  ASSERT_TRUE(a.is_ok());
  EXPECT_NEAR(a.value().at(30.0)[0], 360.0, 1e-12);  // not 180, the raw mean
  EXPECT_NEAR(a.value().at(90.0)[0], 362.0, 1e-12);  // extrapolated from the last two rows
  EXPECT_NEAR(a.value().at(-30.0)[1], 9.0, 1e-12);
  EXPECT_FALSE(a.value().covers(90.0));
  EXPECT_TRUE(a.value().covers(60.0));
}

TEST(Coordinates, DespinHasPhaseZeroAtThePulseAndTurnsWithTheSpin) {
  const Vec3 v = ssl_to_dsl(PhaseReference{100.0, 3.0}.radians(100.0), 1.0, 2.0, 3.0);
  EXPECT_EQ(v[0], 1.0);
  EXPECT_EQ(v[1], 2.0);
  // A quarter spin later SSL x points along DSL y.
  const Vec3 q = ssl_to_dsl(PhaseReference{100.0, 3.0}.radians(100.75), 1.0, 0.0, 0.0);
  EXPECT_NEAR(q[0], 0.0, 1e-15);
  EXPECT_NEAR(q[1], 1.0, 1e-15);
}

TEST(Coordinates, SpinAxisAlongTheEclipticPoleIsGseZ) {
  // The ecliptic pole in GEI is (0, -sin e, cos e): RA 270 deg, dec 90 - e.
  const double t = 1553040000.0;  // 2019-03-20
  const GeoFrame g = geo_frame(t);
  const double e = std::atan2(-g.gei_to_gse[2][1], g.gei_to_gse[2][2]) / kDeg;  // obliquity
  EXPECT_NEAR(e, 23.44, 0.01);
  const Vec3 z = dsl_to_gse(g, 270.0, 90.0 - e, Vec3{0, 0, 1});
  EXPECT_NEAR(z[2], 1.0, 1e-12);
  const Vec3 x = dsl_to_gse(g, 270.0, 90.0 - e, Vec3{1, 0, 0});
  EXPECT_NEAR(x[1], 0.0, 1e-12);  // DSL x in the plane of GSE x and the spin axis
  EXPECT_GT(x[0], 0.99);
}

TEST(Coordinates, TheDipoleLiesInTheGsmXzPlaneWithTheExpectedTilt) {
  // At the June solstice near 16:40 UT the northern dipole leans furthest
  // towards the sun: a tilt near +34 deg; at the December solstice near 04:40 UT, -34.
  for (const auto& [t, tilt] :
       {std::pair{1592757600.0 + 3600 * 0.7, 33.5}, std::pair{1608551100.0 - 3600 * 7.8, -33.5}}) {
    const GeoFrame g = geo_frame(t);
    // The dipole in GEI (as tgsegsm_vect builds it), then GSE, then GSM.
    int year = 2020;
    const Vec3 d = dipole_direction_geo(year, t < 1600000000.0 ? 173 : 356);
    const double cg = std::cos(g.gst_deg * kDeg), sg = std::sin(g.gst_deg * kDeg);
    const Vec3 gei{d[0] * cg - d[1] * sg, d[0] * sg + d[1] * cg, d[2]};
    Vec3 gse{};
    for (int r = 0; r < 3; ++r)
      gse[r] = g.gei_to_gse[r][0] * gei[0] + g.gei_to_gse[r][1] * gei[1] + g.gei_to_gse[r][2] * gei[2];
    const Vec3 gsm = gse_to_gsm(g, gse);
    EXPECT_NEAR(gsm[1], 0.0, 1e-12);
    EXPECT_NEAR(std::asin(gsm[0]) / kDeg, tilt, 1.5) << t;
  }
}

TEST(Coordinates, DipoleEpochsInterpolateAndTheYearIsClamped) {
  // 2025 exactly: the 2025 coefficients; 1950 is 1965's.
  const Vec3 d25 = dipole_direction_geo(2025, 1);
  const double sqr = std::sqrt(29350.0 * 29350.0 + 1410.3 * 1410.3 + 4545.5 * 4545.5);
  EXPECT_NEAR(d25[0], 1410.3 / sqr, 1e-15);
  EXPECT_NEAR(d25[1], -4545.5 / sqr, 1e-15);
  EXPECT_NEAR(d25[2], 29350.0 / sqr, 1e-15);
  const Vec3 a = dipole_direction_geo(1950, 100), b = dipole_direction_geo(1965, 100);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(a[k], b[k]);
  // Constant through a UT day.
  const GeoFrame g1 = geo_frame(1600000000.0), g2 = geo_frame(1600000000.0 + 10);
  EXPECT_NE(g1.gsm_cos, g2.gsm_cos);  // gst moves
}

TEST(Coordinates, FastSinCosIsWithinItsBoundOfLibm) {
  // Phases a despin meets (a pulse up to a few spins back, the model's [0, 2 pi)), quadrant
  // edges, and up to the fast range's end; libm beyond it and for NaN.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> small(-50.0, 50.0), large(-kFastSinCosLimit, kFastSinCosLimit);
  double worst = 0.0;
  const auto check = [&](double phi) {
    const SinCos f = spin_sincos(phi);
    worst = std::max({worst, std::fabs(f.sin - std::sin(phi)), std::fabs(f.cos - std::cos(phi))});
  };
  for (int i = 0; i < 1000000; ++i) check(i % 2 ? small(rng) : large(rng));
  for (int k = -64; k <= 64; ++k)
    for (double e : {-1e-9, -1e-16, 0.0, 1e-16, 1e-9}) check(k * std::numbers::pi / 4 + e);
  for (double phi : {0.0, -0.0, 1e-300, kFastSinCosLimit * (1 - 1e-16), -kFastSinCosLimit * (1 - 1e-16)}) check(phi);
  std::printf("spin_sincos: worst |fast - libm| %.3g\n", worst);
  EXPECT_LE(worst, 3e-16);
  EXPECT_EQ(spin_sincos(kFastSinCosLimit).sin, std::sin(kFastSinCosLimit));
  EXPECT_EQ(spin_sincos(1e9).cos, std::cos(1e9));
  EXPECT_TRUE(std::isnan(spin_sincos(std::numeric_limits<double>::quiet_NaN()).sin));
  const SinCos q = spin_sincos(std::numbers::pi / 2);  // the quadrants: sin and cos swap and change sign
  EXPECT_EQ(q.sin, 1.0);
  EXPECT_NEAR(q.cos, 0.0, 1e-16);
  EXPECT_NEAR(spin_sincos(-std::numbers::pi).cos, -1.0, 1e-16);
  EXPECT_NEAR(spin_sincos(-std::numbers::pi / 2).sin, -1.0, 1e-16);
}

TEST(Attitude, KnotsAroundAreTheRowsEitherSide) {
  auto a = Attitude::parse("time,spinras,spindec\n100,10,60\n160,10,60\n220,10,60\n", "a.csv");
  ASSERT_TRUE(a.is_ok());
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(a.value().knots_around(50.0), (std::array<double, 2>{-inf, 100.0}));
  EXPECT_EQ(a.value().knots_around(100.0), (std::array<double, 2>{100.0, 160.0}));
  EXPECT_EQ(a.value().knots_around(159.9), (std::array<double, 2>{100.0, 160.0}));
  EXPECT_EQ(a.value().knots_around(220.0), (std::array<double, 2>{220.0, inf}));
}

// An attitude of rows a minute apart from t0 - 60 s at an odd offset, a kink at every row (the
// spin axis precesses and wobbles), one row 0.2 ms after a 64-s grid line (a piece too short
// for a cubic); the exact transform against the interpolation of it.
struct GeoCase {
  Attitude att;
  double short_piece = 0.0;  // a grid line 0.2 ms before a row
  explicit GeoCase(double t0, double seconds) {
    std::vector<Attitude::Row> rows;
    for (int k = 0; k * 60.0 < seconds + 180.0; ++k)
      rows.push_back({t0 - 60.0 + 17.3 + 60.0 * k, 40.0 + 0.02 * k + 0.01 * std::sin(k), 63.0 - 0.01 * k});
    size_t j = rows.size() / 2;
    const auto next_line = [&](size_t i) { return std::ceil(rows[i].time / kGeoPieceSeconds) * kGeoPieceSeconds; };
    while (!(next_line(j) + 1e-3 < rows[j + 1].time)) ++j;
    short_piece = next_line(j);
    rows.insert(rows.begin() + static_cast<std::ptrdiff_t>(j + 1), {short_piece + 2e-4, rows[j].ra, rows[j].dec});
    att = Attitude::from_rows(rows, "case").value();
  }
  // The worst departure of GSE and GSM from the exact per-sample formula, of |B| (b unit vectors).
  double worst(GeoInterpolator& geo, double t) const {
    const GeoTransform x = geo_transform(att, t);
    double w = 0.0;
    for (size_t k = 0; k < 3; ++k) {
      Vec3 b{};
      b[k] = 1.0;
      const GeoVectors g = geo.at(att, t, b);
      const Vec3& e = x.axes[k];
      const Vec3 m{e[0], x.gsm_cos * e[1] + x.gsm_sin * e[2], -x.gsm_sin * e[1] + x.gsm_cos * e[2]};
      for (size_t r = 0; r < 3; ++r) w = std::max({w, std::fabs(g.gse[r] - e[r]), std::fabs(g.gsm[r] - m[r])});
    }
    return w;
  }
};

TEST(Coordinates, TheGeoInterpolationIsWithinItsBoundOverWholeDays) {
  // Whole UT days (a solstice, an equinox, a leap day, the last of a year), each from 10 s
  // before its midnight to 10 s after the next: every 0.37 s, and at 128 Hz over the last and
  // first seconds around both midnights and around attitude rows. Bound: 1e-11 of |B|.
  double worst = 0.0;
  for (double day : {1592697600.0, 1600560000.0, 1204243200.0, 1609372800.0}) {  // 2020-06-21, 2020-09-20,
    const GeoCase c(day - 10.0, 86420.0);                                        // 2008-02-29, 2020-12-31
    GeoInterpolator geo;
    for (double t = day - 10.0; t < day + 86410.0; t += 0.37) worst = std::max(worst, c.worst(geo, t));
    for (double mid : {day, day + 86400.0})
      for (int i = -128; i < 128; ++i) worst = std::max(worst, c.worst(geo, mid + i / 128.0));
    for (int i = -128; i < 128; ++i) worst = std::max(worst, c.worst(geo, c.short_piece + i / 128.0));
    for (int i = 0; i < 10; ++i) worst = std::max(worst, c.worst(geo, c.short_piece + i * 2e-5));
    for (int k = 0; k < 40; ++k) {
      const double knot = day - 70.0 + 17.3 + 60.0 * k;
      for (int i = -128; i < 128; ++i) worst = std::max(worst, c.worst(geo, knot + i / 128.0));
    }
  }
  std::printf("GeoInterpolator: worst departure from the exact transform %.3g of |B|\n", worst);
  EXPECT_LE(worst, 1e-11);
  EXPECT_GT(worst, 0.0);  // it is an interpolation
}

TEST(Coordinates, TheGeoInterpolationIsTheSameForEveryCaller) {
  // One interpolator along the samples, a fresh one per sample (a spin fit's), and frames cut
  // anywhere (the daemon's) give the same bits: the pieces are absolute.
  const GeoCase c(1600000000.0, 400.0);
  const Vec3 b{20000.0, -15000.0, 5000.0};
  const double rate = 128.0, start = 1600000003.0;
  const size_t n = 128 * 300;
  std::vector<double> bx(n, b[0]), by(n, b[1]), bz(n, b[2]), out(6 * n);
  const GeoOutput o{&out[0], &out[n], &out[2 * n], &out[3 * n], &out[4 * n], &out[5 * n]};
  GeoInterpolator framed;
  for (size_t i = 0, len = 1; i < n; i += len, len = len * 7 % 1500 + 1) {
    const size_t m = std::min(len, n - i);
    const double t0 = start + static_cast<double>(i) / rate;  // the frame's own start: its samples' times
    for (size_t k = 0; k < m; ++k) ASSERT_EQ(t0 + static_cast<double>(k) / rate, t0 + k / rate);
    framed.frame(c.att, t0, rate, m, &bx[i], &by[i], &bz[i],
                 {o.gse_x + i, o.gse_y + i, o.gse_z + i, o.gsm_x + i, o.gsm_y + i, o.gsm_z + i});
    GeoInterpolator along;
    for (size_t k = 0; k < m; ++k) {
      const double t = t0 + static_cast<double>(k) / rate;
      const GeoVectors g = along.at(c.att, t, b), once = dsl_to_geo(c.att, t, b);
      for (size_t r = 0; r < 3; ++r) {
        ASSERT_EQ(g.gse[r], once.gse[r]) << t;
        ASSERT_EQ(g.gsm[r], once.gsm[r]) << t;
        ASSERT_EQ(out[r * n + i + k], g.gse[r]) << t;
        ASSERT_EQ(out[(3 + r) * n + i + k], g.gsm[r]) << t;
      }
    }
  }
  // Beyond the calendar: NaN, in a frame too.
  framed.frame(c.att, 2e11, rate, 4, bx.data(), by.data(), bz.data(), o);
  EXPECT_TRUE(std::isnan(out[0]) && std::isnan(out[3 * n + 3]));
}

}  // namespace
}  // namespace fgmcal
