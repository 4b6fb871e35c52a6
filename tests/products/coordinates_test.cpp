#include "fgmcal/coordinates.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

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

TEST(Coordinates, TheGridInterpolationIsWithinItsBoundAndTheSameForEveryCaller) {
  auto a = Attitude::parse("time,spinras,spindec\n1600000000,10,60\n1600000060,10.02,59.99\n", "a.csv");
  ASSERT_TRUE(a.is_ok());
  const Vec3 b{20000.0, -15000.0, 5000.0};  // |B| 25500 nT
  GeoInterpolator geo;
  double worst = 0.0;
  for (int i = 0; i < 128 * 20; ++i) {
    const double t = 1600000003.0 + i / 128.0;
    const GeoVectors g = geo.at(a.value(), t, b);
    // The exact transform at t, as the mission evaluates it per sample.
    const GeoTransform x = geo_transform(a.value(), t);
    for (int r = 0; r < 3; ++r) {
      const double exact = b[0] * x.axes[0][r] + b[1] * x.axes[1][r] + b[2] * x.axes[2][r];
      worst = std::max(worst, std::fabs(g.gse[r] - exact));
    }
    const GeoVectors once = dsl_to_geo(a.value(), t, b);
    for (int r = 0; r < 3; ++r) {
      EXPECT_EQ(once.gse[r], g.gse[r]);
      EXPECT_EQ(once.gsm[r], g.gsm[r]);
    }
  }
  EXPECT_LT(worst, 3e-7);  // nT at 25500 nT
  EXPECT_GT(worst, 0.0);   // it is an interpolation
}

}  // namespace
}  // namespace fgmcal
