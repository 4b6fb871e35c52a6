#include "fgmcal/cal_math.h"

#include <gtest/gtest.h>

#include <cmath>

namespace fgmcal {
namespace {

TEST(CalMath, RangeFactor) {
  EXPECT_DOUBLE_EQ(kr_for_range(8), 25000.0 / 8388608.0);
  EXPECT_DOUBLE_EQ(kr_for_range(8), kFixedKr);
  EXPECT_NEAR(kr_for_range(8), 2.98023e-3, 1e-8);
  EXPECT_DOUBLE_EQ(kr_for_range(0), 50000.0 / 65536.0);
  EXPECT_DOUBLE_EQ(kr_for_range(9) * 2, kr_for_range(8));
}

TEST(CalMath, FilterFactorsOfTheDocumentAndTheFlightData) {
  // CALIBRATION.md: f_s = 4 Hz, T = 3 s.
  EXPECT_NEAR(seed_amplitude_factor(4.0, 3.0), 1.0115152, 5e-8);
  EXPECT_NEAR(spedas_amplitude_factor(4.0, 3.0), 1.0115039, 5e-8);
  // At 128 Hz the SPEDAS factor is exactly one (normalised to that stage).
  EXPECT_NEAR(spedas_amplitude_factor(128.0, 3.0), 1.0, 1e-15);
}

TEST(CalMath, SeedRotationSenseIsTheAuthorsImplementation) {
  const double fs = 4.0, T = 3.0, a = -M_PI / (fs * T), k = seed_amplitude_factor(fs, T);
  const Eigen::Matrix3d m = filter_matrix(FilterModel::kSeed, fs, T);
  // [[cos a, sin a],[-sin a, cos a]] scaled by 1/d; z untouched.
  EXPECT_NEAR(m(0, 0), k * std::cos(a), 1e-15);
  EXPECT_NEAR(m(0, 1), k * std::sin(a), 1e-15);
  EXPECT_NEAR(m(1, 0), -k * std::sin(a), 1e-15);
  EXPECT_LT(m(0, 1), 0.0);
  EXPECT_EQ(m(2, 2), 1.0);
  EXPECT_EQ(m(0, 2), 0.0);
  EXPECT_EQ(m(2, 0), 0.0);
  const Eigen::Matrix3d c = filter_matrix(FilterModel::kSeedCalmd, fs, T);
  EXPECT_NEAR(c(0, 1), -m(0, 1), 1e-15);
  const Eigen::Matrix3d s = filter_matrix(FilterModel::kSpedas, fs, T);
  EXPECT_EQ(s(0, 1), 0.0);
  EXPECT_NEAR(s(1, 1), 1.0115039, 5e-8);
}

TEST(CalMath, FilterAppliesOnlyToAveragedSubRateNonFgeStandardData) {
  CalOptions o;
  SampleParams p;
  p.rate_hz = 4;
  p.filter = 2;
  EXPECT_TRUE(filter_applies(o, p));
  p.filter = 3;
  EXPECT_FALSE(filter_applies(o, p));
  o.averaging_mode = 3;
  EXPECT_TRUE(filter_applies(o, p));
  p.rate_hz = 128;
  EXPECT_FALSE(filter_applies(o, p));
  p.rate_hz = 8;
  p.type = DataType::kFge;
  EXPECT_FALSE(filter_applies(o, p));
  p.type = DataType::kFgh;
  EXPECT_TRUE(filter_applies(o, p));
  p.mode = 1;
  EXPECT_FALSE(filter_applies(o, p));
  p.mode = 0;
  o.filter_model = FilterModel::kNone;
  EXPECT_FALSE(filter_applies(o, p));
}

TEST(CalMath, FoldEqualsTheFormula) {
  CalRecord r;
  r.matrix << 0.08291, -0.0032, -0.99635, -0.00041, -1.0, 0.00116, -0.99654, -0.00292, -0.08448;
  r.offset << 3.61, 11.0, 5.35;
  r.spin_period = 3.1;
  SampleParams p;
  p.rate_hz = 16;
  p.filter = 2;
  p.range[0] = 7;
  p.range[1] = 8;
  p.range[2] = 9;
  for (FilterModel m : {FilterModel::kSeed, FilterModel::kSpedas, FilterModel::kNone}) {
    CalOptions o;
    o.filter_model = m;
    const Affine3 f = fold(r, p, o);
    const Eigen::Vector3d c(12345, -54321, 999);
    const Eigen::Vector3d kc(c[0] * kr_for_range(7), c[1] * kr_for_range(8), c[2] * kr_for_range(9));
    const Eigen::Vector3d want = filter_matrix(m, 16, 3.1) * (r.matrix * kc - r.offset);
    for (int i = 0; i < 3; ++i) {
      const double got = f.m[3 * i] * c[0] + f.m[3 * i + 1] * c[1] + f.m[3 * i + 2] * c[2] - f.o[i];
      EXPECT_NEAR(got, want[i], 1e-12) << filter_model_name(m) << " row " << i;
    }
  }
}

TEST(CalMath, FrameSpinPeriodOverridesTheRecord) {
  CalRecord r;
  r.spin_period = 3.0;
  SampleParams p;
  p.rate_hz = 4;
  p.filter = 2;
  CalOptions o;
  const double from_record = fold(r, p, o).m[0];
  p.spin_period = 2.5;
  EXPECT_NEAR(fold(r, p, o).m[0], filter_matrix(FilterModel::kSeed, 4, 2.5)(0, 0) * kFixedKr, 1e-18);
  EXPECT_NE(fold(r, p, o).m[0], from_record);
}

TEST(CalMath, ParsesNames) {
  EXPECT_EQ(parse_filter_model("spedas"), FilterModel::kSpedas);
  EXPECT_FALSE(parse_filter_model("SEED").has_value());
  EXPECT_EQ(parse_kr_mode("fixed"), KrMode::kFixed);
  EXPECT_FALSE(parse_kr_mode("auto").has_value());
}

}  // namespace
}  // namespace fgmcal
