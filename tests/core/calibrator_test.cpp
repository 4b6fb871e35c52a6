#include "fgmcal/calibrator.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "../support/alloc_counter.h"
#include "fgmcal/cal_builder.h"
#include "fgmcal/iso_time.h"

namespace fgmcal {
namespace {

struct Buffers {
  explicit Buffers(size_t n) : b1(n), b2(n), b3(n), x(n), y(n), z(n), xr(n), yr(n), zr(n), t(n) {}
  std::vector<int32_t> b1, b2, b3;
  std::vector<double> x, y, z, xr, yr, zr, t;
  CountsView in() const { return {b1, b2, b3}; }
  SslView out() { return {x, y, z}; }
  SslView ref() { return {xr, yr, zr}; }
};

CalFile mixed_file() {
  auto r = CalFile::parse(
      "2024-01-01T00:00:00Z 3.61 11.00 5.35 0.08291 -0.0032 -0.99635 -0.00041 -1 0.00116 -0.99654 -0.00292 "
      "-0.08448 3.0 0.5 0.2\n"
      "2024-01-01T00:00:10Z 100 200 300 1 0 0 0 1 0 0 0 1 2.5\n"
      "2024-01-01T00:00:10.5Z -1 -2 -3 0 1 0 -1 0 0 0 0 1 3.2 1.5 -0.3\n"
      "2024-01-01T00:01:00Z 0 0 0 0 0 -1 0 -1 0 -1 0 0 2.9 -0.5 0.7\n",
      "mixed");
  EXPECT_TRUE(r.is_ok()) << r.status().message();
  return r.value();
}

TEST(Calibrator, MatchesTheScalarOracleAcrossRecordBoundaries) {
  const CalFile cal = mixed_file();
  const double t0 = cal[0].time - 2.0;  // starts before the first record
  std::mt19937 rng(1);
  std::uniform_int_distribution<int32_t> c(-8000000, 8000000);
  const size_t n = 20000;
  Buffers b(n);
  for (size_t i = 0; i < n; ++i) b.b1[i] = c(rng), b.b2[i] = c(rng), b.b3[i] = c(rng);
  for (FilterModel m : {FilterModel::kSeed, FilterModel::kSpedas}) {
    for (KrMode k : {KrMode::kHeader, KrMode::kFixed}) {
      for (double rate : {4.0, 32.0, 128.0}) {
        CalOptions o{m, k, 2};
        SampleParams p;
        p.rate_hz = rate;
        p.filter = 2;
        p.range[1] = 9;
        Calibrator cal_simd(o);
        const TimeAxis axis{t0, rate, {}};
        const size_t len = std::min(n, static_cast<size_t>(rate * 80));  // spans all four records
        const ApplyReport rep = cal_simd.apply(cal, 1, p, axis, b.in().subview(0, len), b.out());
        Calibrator::apply_reference(cal, o, p, axis, b.in().subview(0, len), b.ref());
        EXPECT_EQ(rep.records_used, 4u);
        EXPECT_TRUE(rep.flags & kFlagRecordChange);
        EXPECT_TRUE(rep.flags & kFlagBeforeFirstRecord);
        EXPECT_EQ(rep.flags & kFlagFilterCorrected ? 1 : 0, rate < 128 ? 1 : 0);
        ASSERT_EQ(0, std::memcmp(b.x.data(), b.xr.data(), len * sizeof(double)));
        ASSERT_EQ(0, std::memcmp(b.y.data(), b.yr.data(), len * sizeof(double)));
        ASSERT_EQ(0, std::memcmp(b.z.data(), b.zr.data(), len * sizeof(double)));
      }
    }
  }
}

// An oracle sharing nothing with the calibrator but the inputs: the records
// as numbers (the same ones the test writes as text), the record in force
// chosen here (README "Conventions": last t_rec <= t, the first before it),
// kr per axis 50000/2^(16+range), and Mfilter written out from the README's
// table for each model; B = Mfilter (M (kr b) - O).
TEST(Calibrator, MatchesAComputationFromTheRecordTextAlone) {
  struct Rec {
    double t, o[3], m[9], spin;
  };
  const double t_first = 1704067200.0;  // 2024-01-01T00:00:00Z
  const Rec recs[] = {
      {t_first,
       {3.61, 11.00, 5.35},
       {0.08291, -0.0032, -0.99635, -0.00041, -1, 0.00116, -0.99654, -0.00292, -0.08448},
       3.0},
      {t_first + 10.0, {100, 200, 300}, {1.01, 0.02, 0.001, -0.01, 0.99, 0.03, 0.002, 0.01, 1.02}, 2.5},
      {t_first + 10.5, {-1, -2, -3}, {0, 1, 0, -1, 0, 0, 0, 0, 1}, 3.2},
  };
  auto r = CalFile::parse(
      "2024-01-01T00:00:00Z 3.61 11.00 5.35 0.08291 -0.0032 -0.99635 -0.00041 -1 0.00116 -0.99654 -0.00292 "
      "-0.08448 3.0\n"
      "2024-01-01T00:00:10Z 100 200 300 1.01 0.02 0.001 -0.01 0.99 0.03 0.002 0.01 1.02 2.5\n"
      "2024-01-01T00:00:10.5Z -1 -2 -3 0 1 0 -1 0 0 0 0 1 3.2\n",
      "text");
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const CalFile& cal = r.value();
  const double rate = 32.0, t0 = t_first - 2.0, pi = 3.14159265358979323846;
  const size_t n = 32 * 20;
  Buffers b(n);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int32_t> c(-8000000, 8000000);
  for (size_t i = 0; i < n; ++i) b.b1[i] = c(rng), b.b2[i] = c(rng), b.b3[i] = c(rng);
  const int ranges[3] = {7, 9, 11};
  for (FilterModel model : {FilterModel::kNone, FilterModel::kSeed, FilterModel::kSeedCalmd, FilterModel::kSpedas}) {
    SampleParams p;
    p.type = DataType::kFgl;
    p.rate_hz = rate;
    p.filter = 2;
    for (int k = 0; k < 3; ++k) p.range[k] = static_cast<uint8_t>(ranges[k]);
    Calibrator calib(CalOptions{model, KrMode::kHeader, 2});
    calib.apply(cal, 1, p, TimeAxis{t0, rate, {}}, b.in(), b.out());
    double worst = 0;
    for (size_t i = 0; i < n; ++i) {
      const double t = t0 + static_cast<double>(i) / rate;
      const Rec* rec = &recs[0];
      for (const Rec& x : recs)
        if (x.t <= t) rec = &x;
      const double cnt[3] = {static_cast<double>(b.b1[i]), static_cast<double>(b.b2[i]), static_cast<double>(b.b3[i])};
      double v[3];
      for (int row = 0; row < 3; ++row) {
        v[row] = -rec->o[row];
        for (int col = 0; col < 3; ++col)
          v[row] += rec->m[3 * row + col] * (50000.0 / std::pow(2.0, 16 + ranges[col])) * cnt[col];
      }
      const double x = pi / (rate * rec->spin), a = -x, d = std::sin(x) / x;
      double want[3] = {v[0], v[1], v[2]};
      if (model == FilterModel::kSeed) {  // R = [[cos a, sin a], [-sin a, cos a]], then x, y / d
        want[0] = (std::cos(a) * v[0] + std::sin(a) * v[1]) / d;
        want[1] = (-std::sin(a) * v[0] + std::cos(a) * v[1]) / d;
      } else if (model == FilterModel::kSeedCalmd) {  // R = [[cos a, -sin a], [sin a, cos a]]
        want[0] = (std::cos(a) * v[0] - std::sin(a) * v[1]) / d;
        want[1] = (std::sin(a) * v[0] + std::cos(a) * v[1]) / d;
      } else if (model == FilterModel::kSpedas) {
        const double g = 128.0 / rate * std::sin(pi / 128.0 / rec->spin) / std::sin(pi / rate / rec->spin);
        want[0] = g * v[0];
        want[1] = g * v[1];
      }
      const double got[3] = {b.x[i], b.y[i], b.z[i]};
      for (int k = 0; k < 3; ++k) {
        ASSERT_TRUE(std::isfinite(got[k])) << i;
        worst = std::max(worst, std::abs(got[k] - want[k]) / std::max(1.0, std::abs(want[k])));
      }
    }
    EXPECT_LT(worst, 1e-12) << "model " << static_cast<int>(model);
  }
}

TEST(Calibrator, EverySampleGetsTheRecordInForceAtItsTime) {
  auto r = CalFile::parse(
      "2024-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3\n"
      "2024-01-01T00:00:01Z -1000 0 0 1 0 0 0 1 0 0 0 1 3\n",
      "step");
  ASSERT_TRUE(r.is_ok());
  const CalFile& cal = r.value();
  const size_t n = 16;
  Buffers b(n);
  SampleParams p;
  p.rate_hz = 8;
  CalOptions o;
  o.kr_mode = KrMode::kFixed;
  Calibrator c(o);
  // Samples at t1 - 1 + i/8: samples 0..7 before the change, 8..15 at/after it.
  c.apply(cal, 1, p, TimeAxis{cal[1].time - 1.0, 8.0, {}}, b.in(), b.out());
  for (size_t i = 0; i < n; ++i) EXPECT_EQ(b.x[i], i < 8 ? 0.0 : 1000.0) << i;
  // Per-sample times, the same boundary.
  for (size_t i = 0; i < n; ++i) b.t[i] = cal[1].time - 0.5 + 0.0625 * static_cast<double>(i);
  c.apply(cal, 1, p, TimeAxis{0, 1, b.t}, b.in(), b.out());
  for (size_t i = 0; i < n; ++i) EXPECT_EQ(b.x[i], i < 8 ? 0.0 : 1000.0) << i;
}

TEST(Calibrator, NonStandardModeGivesNanAndAFlag) {
  const CalFile cal = mixed_file();
  Buffers b(10);
  SampleParams p;
  p.rate_hz = 4;
  p.mode = 1;
  Calibrator c;
  const ApplyReport rep = c.apply(cal, 1, p, TimeAxis{cal[0].time, 4, {}}, b.in(), b.out());
  EXPECT_EQ(rep.nan_samples, 10u);
  EXPECT_TRUE(rep.flags & kFlagNonStandardMode);
  for (size_t i = 0; i < 10; ++i) EXPECT_TRUE(std::isnan(b.x[i]) && std::isnan(b.y[i]) && std::isnan(b.z[i]));
}

TEST(Calibrator, ReportsEachSamplesRecordInStandardAndNonStandardModes) {
  // mixed_file's records start at 0 s, 10 s, 10.5 s and 60 s; samples at 4 Hz from 9.5 s:
  // 9.5 9.75 | 10 10.25 | 10.5 ... 59.75 | 60 ...
  const CalFile cal = mixed_file();
  const size_t n = 204;
  Buffers b(n);
  SampleParams p;
  p.rate_hz = 4;
  std::vector<uint32_t> rec(n, 99);
  for (uint8_t mode : {0, 1}) {
    p.mode = mode;
    std::fill(rec.begin(), rec.end(), 99u);
    Calibrator c;
    c.apply(cal, 1, p, TimeAxis{cal[0].time + 9.5, 4, {}}, b.in(), b.out(), rec);
    for (size_t i = 0; i < n; ++i) {
      const uint32_t want = i < 2 ? 0 : i < 4 ? 1 : i < 202 ? 2 : 3;
      ASSERT_EQ(rec[i], want) << "mode " << int(mode) << " sample " << i;
    }
  }
}

TEST(Calibrator, CachesFoldsAndAllocatesNothingInSteadyState) {
  const CalFile cal = mixed_file();
  Buffers b(4096);
  SampleParams p;
  p.rate_hz = 16;
  p.filter = 2;
  Calibrator c;
  const TimeAxis axis{cal[1].time + 0.01, 16, {}};
  c.apply(cal, 7, p, axis, b.in(), b.out());
  const uint64_t misses = c.cache_misses();
  const long before = test::allocation_count();
  for (int i = 0; i < 100; ++i) c.apply(cal, 7, p, axis, b.in(), b.out());
  EXPECT_EQ(test::allocation_count(), before);
  EXPECT_EQ(c.cache_misses(), misses);
  EXPECT_GE(c.cache_hits(), 100u);
  c.apply(cal, 8, p, axis, b.in(), b.out());  // a new cal version must refold
  EXPECT_GT(c.cache_misses(), misses);
}

TEST(Calibrator, AllocationCounterSeesAlignedAndPlainNew) {
  // The "no allocation" tests are only as good as the counter: the aligned
  // forms (Affine3 is alignas(64)) must count too.
  // The compiler may drop a new/delete pair whose memory is never used: escape each pointer.
  const auto keep = [](void* p) { asm volatile("" : : "g"(p) : "memory"); };
  const long before = test::allocation_count();
  auto* a = new Affine3();
  keep(a);
  auto* v = new std::vector<int>(3);
  keep(v);
  keep(v->data());
  auto* arr = new Affine3[2];
  keep(arr);
  const long after = test::allocation_count();
  delete a;
  delete v;
  delete[] arr;
  EXPECT_EQ(after - before, 4);  // Affine3, the vector object and its buffer, the array
}

// A known constant field on a probe spinning at T, seen in SSL:
// B_ssl(t) = Rz(-2 pi t / T) B_dsl (the probe spins positively about SSL z).
Eigen::Vector3d spinning_field(const Eigen::Vector3d& dsl, double t, double T) {
  return rot_z(-2.0 * M_PI * t / T) * dsl;
}

CalRecord realistic_record() {
  CalComponents k;
  k.time = 0;
  k.spin_period = 3.03;
  k.ofgm << -5, -11, -4;
  k.alpha << 0.0031, 0.0016, 0.0023;
  k.beta_deg << -0.1166, 0.1218, -0.1248;
  k.mprobe = rot_x(-M_PI / 2) * rot_z(0.7);
  k.mspin << 1, 0, 0.0031, 0, 1, 0.0031, -0.0031, -0.0031, 1;
  k.osc << 0.3, -0.2, 0.1;
  k.phi_sun_deg = 135.17;
  return build_record(k);
}

// Inverse chain: counts that the sensor reports for the (possibly on-board
// averaged) SSL field `b`, quantised to integers.
void to_counts(const CalRecord& r, double kr, const Eigen::Vector3d& b, int32_t* c) {
  const Eigen::Vector3d fs = (r.matrix * kr).inverse() * (b + r.offset);
  for (int i = 0; i < 3; ++i) c[i] = static_cast<int32_t>(std::lround(fs[i]));
}

TEST(CalibratorPhysics, SpinningFieldRoundTripsWithinQuantisation) {
  const CalRecord rec = realistic_record();
  const CalFile cal = CalFile::from_records({rec}, "phys");
  const Eigen::Vector3d dsl(-1234.5, 20876.25, -5000.125);
  const double T = rec.spin_period, kr = kr_for_range(8);
  const size_t n = 128 * 6;  // two spins at 128 Hz, no filter
  Buffers b(n);
  for (size_t i = 0; i < n; ++i) {
    int32_t c[3];
    to_counts(rec, kr, spinning_field(dsl, static_cast<double>(i) / 128.0, T), c);
    b.b1[i] = c[0], b.b2[i] = c[1], b.b3[i] = c[2];
  }
  SampleParams p;
  p.type = DataType::kFgh;
  p.rate_hz = 128;
  Calibrator c;
  c.apply(cal, 1, p, TimeAxis{0.0, 128.0, {}}, b.in(), b.out());
  const double tol = 0.5 * kr * rec.matrix.cwiseAbs().rowwise().sum().maxCoeff() * 1.000001;
  double worst = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d want = spinning_field(dsl, static_cast<double>(i) / 128.0, T);
    const Eigen::Vector3d got(b.x[i], b.y[i], b.z[i]);
    ASSERT_TRUE(got.allFinite()) << "sample " << i;  // std::max(worst, NaN) would keep worst
    worst = std::max(worst, (got - want).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(worst, tol);
  EXPECT_GT(worst, 0.0);  // quantisation is real: the comparison is not vacuous
}

// On-board averaging over the window [t, t + 1/f_s] that is time-tagged t:
// the average of Rz(-w s) B over the window is d Rz(-w (t + 1/(2 f_s))) B in
// the spin plane, z unchanged. With this tag convention the seed model's
// rotation (the document authors' implementation) restores B_ssl(t) exactly.
Eigen::Vector3d averaged_field(const Eigen::Vector3d& dsl, double t, double T, double fs) {
  const double x = M_PI / (fs * T);
  const double d = std::sin(x) / x;
  Eigen::Vector3d v = spinning_field(dsl, t + 0.5 / fs, T);
  v[0] *= d;
  v[1] *= d;
  return v;
}

// Quantisation bound of the calibrated output: half a count through Mfilter Mcal kr.
double quantisation_bound(double fs) {
  const CalRecord rec = realistic_record();
  const Eigen::Matrix3d a = filter_matrix(FilterModel::kSeed, fs, rec.spin_period) * rec.matrix;
  return 0.5 * kr_for_range(8) * a.cwiseAbs().rowwise().sum().maxCoeff() * 1.000001;
}

double worst_filtered_error(FilterModel m, double fs) {
  const CalRecord rec = realistic_record();
  const CalFile cal = CalFile::from_records({rec}, "phys");
  const Eigen::Vector3d dsl(3000.0, -2000.0, 500.0);
  const double T = rec.spin_period, kr = kr_for_range(8);
  const size_t n = static_cast<size_t>(fs * T * 2);
  Buffers b(n);
  for (size_t i = 0; i < n; ++i) {
    int32_t c[3];
    to_counts(rec, kr, averaged_field(dsl, static_cast<double>(i) / fs, T, fs), c);
    b.b1[i] = c[0], b.b2[i] = c[1], b.b3[i] = c[2];
  }
  SampleParams p;
  p.rate_hz = fs;
  p.filter = 2;
  CalOptions o;
  o.filter_model = m;
  Calibrator c(o);
  c.apply(cal, 1, p, TimeAxis{0.0, fs, {}}, b.in(), b.out());
  double worst = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d want = spinning_field(dsl, static_cast<double>(i) / fs, T);
    const Eigen::Vector3d got(b.x[i], b.y[i], b.z[i]);
    if (!got.allFinite()) return std::numeric_limits<double>::infinity();  // max(worst, NaN) would keep worst
    worst = std::max(worst, (got - want).cwiseAbs().maxCoeff());
  }
  return worst;
}

TEST(CalibratorPhysics, SeedFilterModelUndoesOnBoardAveraging) {
  for (double fs : {4.0, 8.0, 16.0, 32.0, 64.0}) {
    const double quant = quantisation_bound(fs);
    EXPECT_LE(worst_filtered_error(FilterModel::kSeed, fs), quant) << fs;
    // Neither the opposite rotation sense nor the amplitude-only model does.
    EXPECT_GT(worst_filtered_error(FilterModel::kSeedCalmd, fs), 10 * quant) << fs;
    EXPECT_GT(worst_filtered_error(FilterModel::kNone, fs), 10 * quant) << fs;
  }
}

}  // namespace
}  // namespace fgmcal
