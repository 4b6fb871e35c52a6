#include "fgmcal/spin_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "alloc_counter.h"

namespace fgmcal {
namespace {

constexpr double kPi = std::numbers::pi;

std::vector<SpinFit> feed(SpinFitter& f, double t0, double rate, double seconds, double sun, double period,
                          double (*x)(double, double, double)) {
  std::vector<SpinFit> out;
  for (long i = 0; i < static_cast<long>(seconds * rate); ++i) {
    const double t = t0 + static_cast<double>(i) / rate;
    f.push(t, x(t, sun, period), 5.0, PhaseReference{sun, period}, [&](const SpinFit& s) { out.push_back(s); });
  }
  return out;
}

double sinusoid(double t, double sun, double period) {
  const double ph = 2 * kPi / period * (t - sun);
  return 1.5 + 20 * std::cos(ph) - 10 * std::sin(ph);
}

TEST(SpinFit, ASinusoidIsFittedAndTheFirstPartialSpinIsNotReported) {
  SpinFitter f;
  const auto fits = feed(f, 1000.0, 32, 31, 999.0, 3.0, sinusoid);
  // Pulses 999 + 3k within [1000, 1030.97]: 1002 .. 1029, nine spins.
  ASSERT_EQ(fits.size(), 9u);
  EXPECT_DOUBLE_EQ(fits[0].time, 1003.5);
  for (const SpinFit& s : fits) {
    EXPECT_NEAR(s.a, 1.5, 1e-9);
    EXPECT_NEAR(s.bx, 20.0, 1e-9);
    EXPECT_NEAR(s.by, -10.0, 1e-9);
    EXPECT_EQ(s.bz, 5.0);
    EXPECT_LT(s.npoints, 96u);  // even a clean sinusoid loses its peaks at pass 0
    EXPECT_GT(s.npoints, 5u);
  }
}

TEST(SpinFit, ClipFactorsAreSinglePrecision) {
  // k_0 = 1.4f, k_1 = 1.8f as the mission evaluates alpha + beta j.
  EXPECT_EQ(static_cast<double>(kSpinFitAlpha), 1.399999976158142);
  EXPECT_EQ(static_cast<double>(kSpinFitAlpha + kSpinFitBeta * 1.0f), 1.7999999523162842);
  EXPECT_EQ(static_cast<double>(kSpinFitAlpha + kSpinFitBeta * 2.0f), 2.200000047683716);
}

TEST(SpinFit, TooFewPointsOrANanGiveNanAndNpointsZero) {
  const double t[4] = {1, 2, 3, 4}, x[4] = {1, 2, 3, 4}, z[4] = {0, 0, 0, 0};
  SpinFit s = fit_spin(t, x, z, 4, 0.0, 5.0, 2.5);
  EXPECT_EQ(s.npoints, 0u);
  EXPECT_TRUE(std::isnan(s.bx) && std::isnan(s.bz) && std::isnan(s.sigma) && std::isnan(s.a));
  const double t8[8] = {1, 2, 3, 4, 5, 6, 7, 8}, x8[8] = {1, 2, NAN, 4, 5, 6, 7, 8}, z8[8] = {};
  s = fit_spin(t8, x8, z8, 8, 0.0, 9.0, 4.5);
  EXPECT_EQ(s.npoints, 0u);
  EXPECT_TRUE(std::isnan(s.bz));
}

TEST(SpinFit, FiveOrFewerKeptHaveBzAndSigmaButNoFit) {
  // Seven samples, two far out: passes keep 5 -> no fit, bz and sigma set.
  const double t[7] = {1, 2, 3, 4, 5, 6, 7}, x[7] = {0, 0.1, -0.1, 0.05, 0, 50, -50};
  const double z[7] = {1, 1, 1, 1, 1, 9, 9};
  const SpinFit s = fit_spin(t, x, z, 7, 0.0, 8.0, 4.0);
  EXPECT_EQ(s.npoints, 5u);
  EXPECT_DOUBLE_EQ(s.bz, 1.0);
  EXPECT_FALSE(std::isnan(s.sigma));
  EXPECT_TRUE(std::isnan(s.bx) && std::isnan(s.a));
}

TEST(SpinFit, AGapGivesEmptySpinsAndALongGapNone) {
  SpinFitter f;
  std::vector<SpinFit> out;
  const auto push = [&](double t) {
    f.push(t, sinusoid(t, 0.0, 3.0), 1.0, PhaseReference{0.0, 3.0}, [&](const SpinFit& s) { out.push_back(s); });
  };
  // (0,3] is partial; 9.0 lands on a pulse and closes (6,9] at once.
  for (double t = 0.5; t < 10; t += 0.25) push(t);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_DOUBLE_EQ(out[1].time, 7.5);
  EXPECT_GT(out[1].npoints, 5u);
  // (9,12] has 3 samples (no fit), then (12,15] and (15,18] are empty.
  for (double t = 18.25; t < 20.9; t += 0.25) push(t);
  ASSERT_EQ(out.size(), 5u);
  EXPECT_EQ(out[2].npoints, 0u);
  for (size_t k = 3; k < 5; ++k) {
    EXPECT_EQ(out[k].npoints, 0u);
    EXPECT_TRUE(std::isnan(out[k].bx));
  }
  EXPECT_DOUBLE_EQ(out[4].time, 16.5);
  out.clear();
  for (double t = 18.25 + 2 * kMaxGapSeconds; t < 18.25 + 2 * kMaxGapSeconds + 7; t += 0.25) push(t);
  // The spin in progress, (18, 21], closes; then nothing until after the gap.
  ASSERT_FALSE(out.empty());
  EXPECT_DOUBLE_EQ(out[0].time, 19.5);
  for (size_t k = 1; k < out.size(); ++k)
    EXPECT_GT(out[k].time, 18.25 + 2 * kMaxGapSeconds) << "no empty spins over hours";
}

TEST(SpinFit, TimeGoingBackAndNoPhaseAreCountedNotFitted) {
  SpinFitter f;
  int n = 0;
  const auto cb = [&](const SpinFit&) { ++n; };
  f.push(10.0, 1, 1, PhaseReference{9.0, 3.0}, cb);
  f.push(9.5, 1, 1, PhaseReference{9.0, 3.0}, cb);
  f.push(11.0, 1, 1, PhaseReference{NAN, 3.0}, cb);
  f.push(11.0, 1, 1, PhaseReference{9.0, 0.0}, cb);
  f.push(12.0, 1, 1, PhaseReference{9.0, 1e-300}, cb);  // not a spin period: would make every sample a spin
  f.push(13.0, 1, 1, PhaseReference{9.0, 61.0}, cb);
  EXPECT_EQ(f.backwards(), 1u);
  EXPECT_EQ(f.no_phase(), 4u);
  EXPECT_EQ(n, 0);
}

TEST(SpinFit, NoAllocationAfterConstruction) {
  SpinFitter f(1024);
  std::vector<SpinFit> out;
  out.reserve(64);
  const long before = test::allocation_count();
  for (int i = 0; i < 128 * 30; ++i) {
    const double t = 100.0 + i / 128.0;
    f.push(t, sinusoid(t, 99.0, 3.0), 2.0, PhaseReference{99.0, 3.0}, [&](const SpinFit& s) { out.push_back(s); });
  }
  EXPECT_EQ(test::allocation_count() - before, 0);
  EXPECT_EQ(out.size(), 9u);
}

}  // namespace
}  // namespace fgmcal
