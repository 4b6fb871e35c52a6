// Spin-tone removal: the chunk fit against chunks of known parameters, the
// mission's batch and window rules worked by hand, and recovery of an
// injected offset from a spinning field.
#include "fgmcal/spin_tone.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace fgmcal {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kNever = std::numeric_limits<double>::infinity();

std::vector<double> chunk(double a, double b, double w, double x0, double c, size_t n) {
  std::vector<double> y(n);
  for (size_t k = 0; k < n; ++k) y[k] = (a + b * k) * std::cos(w * (k - x0)) + c;
  return y;
}

TEST(SpinToneFit, RecoversTheParametersOfAnExactChunk) {
  // FGL at 4 Hz, spin 3 s: 12 samples per spin, 10 per chunk.
  const auto y = chunk(25.0, 0.2, 2 * kPi / 12, 2.3, 7.5, 10);
  const ChunkFit f = fit_chunk(y);
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.p[4], 7.5, 1e-6);
  EXPECT_NEAR(f.p[0] + f.p[1] * 0, 25.0, 1e-4);
  EXPECT_NEAR(std::fabs(f.p[2]), 2 * kPi / 12, 1e-6);
  EXPECT_LT(f.fmin, 1e-12);
}

TEST(SpinToneFit, RecoversTheOffsetOfAnFghChunk) {
  // FGH at 128 Hz, spin 3 s: 384 samples per spin, 320 per chunk.
  const auto y = chunk(-40.0, 0.01, 2 * kPi / 384, 100.0, -3.25, 320);
  const ChunkFit f = fit_chunk(y);
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.p[4], -3.25, 1e-6);
  EXPECT_LT(std::sqrt(f.fmin), 1e-6);
}

TEST(SpinToneFit, NoisyChunkHasAResidualAboveTheThreshold) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.5);
  auto y = chunk(25.0, 0.0, 2 * kPi / 12, 0.0, 1.0, 10);
  for (double& v : y) v += noise(rng);
  const ChunkFit f = fit_chunk(y);
  ASSERT_TRUE(f.ok);
  // 10 points, 5 parameters, noise 0.5: the rms residual is about 0.35.
  EXPECT_GT(std::sqrt(f.fmin), kSpinToneMaxResidual);
}

TEST(SpinToneFit, ConstantChunkIsNotFitted) {
  // max and min at the same index: the start frequency pi/0 is not finite.
  const std::vector<double> y(10, 3.0);
  EXPECT_FALSE(fit_chunk(y).ok);
}

CalFile cal_with_records(const std::vector<double>& times) {
  std::string text;
  for (double t : times) {
    const auto s = static_cast<long long>(t);
    char buf[160];
    // 1970-01-01 + s seconds (s < 1 day in these tests).
    std::snprintf(buf, sizeof buf, "1970-01-01T%02lld:%02lld:%02lldZ 0 0 0 1 0 0 0 1 0 0 0 1 3\n", s / 3600,
                  (s / 60) % 60, s % 60);
    text += buf;
  }
  auto r = CalFile::parse(text, "thx_fgmcal.txt");
  EXPECT_TRUE(r.is_ok()) << r.status().message();
  return r.value();
}

std::vector<double> seconds(double t0, double t1, double dt) {
  std::vector<double> t;
  for (double v = t0; v < t1; v += dt) t.push_back(v);
  return t;
}

TEST(SpinToneBatches, OneRecordIsOneBatch) {
  const auto t = seconds(100, 200, 1);
  const auto b = spin_tone_batches(t, cal_with_records({0}));
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].first, 0u);
  EXPECT_EQ(b[0].last, t.size() - 1);
}

TEST(SpinToneBatches, ShortBatchesMergeWithoutRecomputingDurations) {
  // Records at 0, 1000, 1300, 1500, 2500; samples 0..2999 s at 1 Hz.
  // Durations: 999, 299, 199, 999, 499 s.
  //  - batch 1 (299 s) takes batch 2's end (1499) and flags batch 2;
  //  - batch 2 (199 s by its old duration) hands its end to nobody (its
  //    start is flagged) and flags batch 3: samples 1500..2499 are dropped;
  //  - batch 4 (499 s, the last) takes batch 3's start (flagged) and flags
  //    batch 3: it is dropped too.
  const auto t = seconds(0, 3000, 1);
  const auto b = spin_tone_batches(t, cal_with_records({0, 1000, 1300, 1500, 2500}));
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b[0].first, 0u);
  EXPECT_EQ(b[0].last, 999u);
  EXPECT_EQ(b[1].first, 1000u);
  EXPECT_EQ(b[1].last, 1499u);
}

TEST(SpinToneBatches, ShortLastBatchJoinsThePrevious) {
  // Records at 0 and 2000; samples 0..2299: the last batch (299 s) merges back.
  const auto t = seconds(0, 2300, 1);
  const auto b = spin_tone_batches(t, cal_with_records({0, 2000}));
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].first, 0u);
  EXPECT_EQ(b[0].last, 2299u);
}

TEST(SpinToneBatches, FirstBatchStartsAtTheFirstSampleNotItsRecord) {
  // The first record is a week before the data; the batch edge is the first sample.
  const auto t = seconds(604800, 604800 + 1800, 1);
  // cal_with_records formats within one day only: the two lines here.
  auto r = CalFile::parse(
      "1970-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3\n1970-01-08T00:15:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3\n", "f");
  ASSERT_TRUE(r.is_ok());
  const auto b = spin_tone_batches(t, r.value());
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b[0].first, 0u);
  EXPECT_EQ(b[0].last, 899u);
  EXPECT_EQ(b[1].first, 900u);
  EXPECT_EQ(b[1].last, 1799u);
}

// A spinning field at FGL 4 Hz (spin 3 s) with the given offsets on x and y.
struct Series {
  std::vector<double> t, x, y, z;
};
Series spinning(double duration_s, double (*off_x)(double), double (*off_y)(double)) {
  Series s;
  for (size_t i = 0; i < static_cast<size_t>(duration_s * 4); ++i) {
    const double t = 1e6 + i * 0.25;
    const double ph = 2 * kPi * (t - 1e6) / 3.0 + 0.4;
    s.t.push_back(t);
    s.x.push_back(30.0 * std::cos(ph) + off_x(t - 1e6));
    s.y.push_back(30.0 * std::sin(ph) + off_y(t - 1e6));
    s.z.push_back(10.0);
  }
  return s;
}

double zero(double) { return 0.0; }
double const_x(double) { return 2.0; }
double drift_x(double t) { return 1.0 + 1.5 * t / 3600.0; }
double drift_y(double t) { return -2.0 - 0.8 * t / 3600.0; }

TEST(SpinToneExact, BatchOfOneBlockGetsNoRemoval) {
  // 900 s of FGL: the chunk times span 897.5 s, never more than the 15-min
  // block, so the window's index list is never assigned.
  Series s = spinning(900, const_x, zero);
  std::vector<double> off(s.t.size());
  std::vector<uint8_t> mask(s.t.size());
  spin_tone_batch_offsets(s.t, s.x, DataType::kFgl, off, mask);
  for (size_t i = 0; i < off.size(); ++i) ASSERT_EQ(off[i], 0.0) << i;
  // 905 s: two chunks more; the window spans more than a block once.
  s = spinning(905, const_x, zero);
  off.assign(s.t.size(), 0.0);
  mask.assign(s.t.size(), 0);
  spin_tone_batch_offsets(s.t, s.x, DataType::kFgl, off, mask);
  EXPECT_NEAR(off.front(), 2.0, 1e-6);
  EXPECT_NEAR(off.back(), 2.0, 1e-6);
  EXPECT_EQ(mask.front(), 1);
}

TEST(SpinToneExact, DriftingOffsetIsRecoveredAwayFromTheEnds) {
  Series s = spinning(3600, drift_x, drift_y);
  std::vector<double> ox(s.t.size()), oy(s.t.size());
  std::vector<uint8_t> mask(s.t.size());
  std::vector<double> x = s.x, y = s.y;
  remove_spin_tone_exact(s.t, x, y, DataType::kFgl, cal_with_records({0}), ox, oy, mask);
  double worst = 0.0;
  size_t checked = 0;
  for (size_t i = 0; i < s.t.size(); ++i) {
    const double rel = s.t[i] - 1e6;
    if (rel < 600 || rel > 3000) continue;  // the ends hold the first and last medians
    const double ex = std::fabs(ox[i] - drift_x(rel)), ey = std::fabs(oy[i] - drift_y(rel));
    ASSERT_TRUE(std::isfinite(ex) && std::isfinite(ey)) << i;
    worst = std::max({worst, ex, ey});
    ASSERT_EQ(x[i], s.x[i] - ox[i]);
    ++checked;
  }
  EXPECT_EQ(checked, 2400u * 4 + 1);
  EXPECT_LE(worst, 0.01);
}

TEST(SpinToneExact, FieldWithoutOffsetIsLeftUnchanged) {
  Series s = spinning(2400, zero, zero);
  std::vector<double> ox(s.t.size()), oy(s.t.size());
  std::vector<uint8_t> mask(s.t.size());
  std::vector<double> x = s.x, y = s.y;
  remove_spin_tone_exact(s.t, x, y, DataType::kFgl, cal_with_records({0}), ox, oy, mask);
  size_t corrected = 0;
  for (size_t i = 0; i < s.t.size(); ++i) {
    ASSERT_LE(std::fabs(x[i] - s.x[i]), 0.01) << i;
    ASSERT_LE(std::fabs(y[i] - s.y[i]), 0.01) << i;
    corrected += mask[i];
  }
  EXPECT_EQ(corrected, s.t.size());  // corrected by ~0, but corrected
}

TEST(SpinToneExact, NoisyChunksAreRejectedAndTheirIntervalLeftAlone) {
  // Noise of 0.5 nT rms: every fit's residual is above 0.2 nT.
  Series s = spinning(2400, const_x, zero);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, 0.5);
  for (double& v : s.x) v += noise(rng);
  std::vector<double> off(s.t.size());
  std::vector<uint8_t> mask(s.t.size());
  spin_tone_batch_offsets(s.t, s.x, DataType::kFgl, off, mask);
  for (size_t i = 0; i < off.size(); ++i) ASSERT_EQ(off[i], 0.0) << i;
}

TEST(SpinToneLive, EstimateAppearsAfterEnoughFitsAndTracksTheOffset) {
  Series s = spinning(3600, const_x, zero);
  SpinToneLive live;
  std::vector<double> x = s.x, y = s.y, ox(s.t.size()), oy(s.t.size());
  live.process(DataType::kFgl, s.t[0], 4.0, 3.0, 0.0, kNever, x, y, ox, oy);
  // 120 good fits (300 s) before the first estimate.
  EXPECT_EQ(ox[0], 0.0);
  EXPECT_EQ(ox[4 * 299], 0.0);
  for (size_t i = 4 * 301; i < s.t.size(); ++i) {
    ASSERT_NEAR(ox[i], 2.0, 1e-6) << i;
    ASSERT_NEAR(oy[i], 0.0, 1e-6) << i;
    ASSERT_EQ(x[i], s.x[i] - ox[i]);
  }
}

TEST(SpinToneLive, FrameSplitDoesNotChangeTheEstimate) {
  Series s = spinning(1800, drift_x, drift_y);
  SpinToneLive whole;
  std::vector<double> x1 = s.x, y1 = s.y, ox1(s.t.size()), oy1(s.t.size());
  whole.process(DataType::kFgl, s.t[0], 4.0, 3.0, 0.0, kNever, x1, y1, ox1, oy1);
  SpinToneLive split;
  std::vector<double> x2 = s.x, y2 = s.y, ox2(s.t.size()), oy2(s.t.size());
  std::mt19937_64 rng(3);
  for (size_t at = 0; at < s.t.size();) {
    const size_t n = std::min<size_t>(1 + rng() % 37, s.t.size() - at);
    split.process(DataType::kFgl, 1e6 + at * 0.25, 4.0, 3.0, 0.0, kNever, std::span(x2).subspan(at, n),
                  std::span(y2).subspan(at, n), std::span(ox2).subspan(at, n), std::span(oy2).subspan(at, n));
    at += n;
  }
  size_t nonzero = 0;
  for (size_t i = 0; i < s.t.size(); ++i) {
    ASSERT_EQ(ox1[i], ox2[i]) << i;
    ASSERT_EQ(oy1[i], oy2[i]) << i;
    nonzero += ox1[i] != 0.0;
  }
  EXPECT_GT(nonzero, s.t.size() / 2);
}

}  // namespace
}  // namespace fgmcal
