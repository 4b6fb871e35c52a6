// fgm-sim's inverse chain against the forward calibration: counts simulated
// for a constant DSL field on a spinning probe, calibrated by the Calibrator,
// give back the field as it turns in SSL - computed here independently
// (Rz(-2 pi (t - t0) / T) B_dsl) - to the quantisation error.
#include "fgmcal/sim_chain.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "fgmcal/calibrator.h"

namespace fgmcal {
namespace {

constexpr double kPi = 3.14159265358979323846;

CalFile two_records() {
  auto r = CalFile::parse(
      "2024-01-01T00:00:00Z 3.61 11.00 5.35 0.08291 -0.0032 -0.99635 -0.00041 -1 0.00116 -0.99654 -0.00292 "
      "-0.08448 3.0\n"
      "2024-01-01T00:00:05Z -20 30 -40 -0.0821 0.0041 -0.9961 0.0012 -0.9999 -0.0021 -0.9962 -0.0031 0.0849 2.97\n",
      "sim");
  EXPECT_TRUE(r.is_ok()) << r.status().message();
  return r.value();
}

// Max over samples of |calibrated - true SSL field|, and the quantisation bound.
void check(bool averaged, double rate, uint8_t filter) {
  const CalFile cal = two_records();
  const double t0 = 1704067200.0 - 1.0, T = 3.0;
  SimParams p;
  p.dsl = Eigen::Vector3d(-18.25, 42.5, -27.125);
  p.spin_period = T;
  p.rate_hz = rate;
  p.phase_t0 = t0;
  p.range = 8;
  p.averaged = averaged;
  const SimChain sim(cal, p);
  const size_t n = static_cast<size_t>(rate * 10);  // 10 s: both records
  std::vector<int32_t> b1(n), b2(n), b3(n);
  for (size_t i = 0; i < n; ++i) {
    const auto c = sim.counts(t0 + static_cast<double>(i) / rate);
    b1[i] = c[0], b2[i] = c[1], b3[i] = c[2];
  }
  std::vector<double> x(n), y(n), z(n);
  SampleParams sp;
  sp.type = rate == 128.0 ? DataType::kFgh : DataType::kFgl;
  sp.rate_hz = rate;
  sp.filter = filter;
  sp.spin_period = T;
  Calibrator calib(CalOptions{FilterModel::kSeed, KrMode::kHeader, 2});
  const ApplyReport rep = calib.apply(cal, 1, sp, TimeAxis{t0, rate, {}}, CountsView{b1, b2, b3}, SslView{x, y, z});
  EXPECT_EQ(rep.records_used, 2u);
  const double kr = 50000.0 / std::pow(2.0, 24);
  // Half a count through the larger matrix, and (averaged) through 1/d.
  const double xq = kPi / (rate * T), bound = 0.5 * kr * 1.01 * 3 / (averaged ? std::sin(xq) / xq : 1.0);
  double worst = 0;
  for (size_t i = 0; i < n; ++i) {
    const double t = t0 + static_cast<double>(i) / rate, phi = 2 * kPi * (t - t0) / T;
    const double want[3] = {std::cos(phi) * p.dsl[0] + std::sin(phi) * p.dsl[1],
                            -std::sin(phi) * p.dsl[0] + std::cos(phi) * p.dsl[1], p.dsl[2]};
    const double got[3] = {x[i], y[i], z[i]};
    for (int k = 0; k < 3; ++k) {
      ASSERT_TRUE(std::isfinite(got[k])) << i;
      worst = std::max(worst, std::abs(got[k] - want[k]));
    }
  }
  EXPECT_LT(worst, bound) << (averaged ? "averaged" : "instantaneous") << " at " << rate << " Hz";
}

TEST(SimChain, InstantaneousCountsCalibrateBackToTheTurningField) {
  check(false, 128.0, 0);
}

TEST(SimChain, AveragedCountsCalibrateBackThroughTheSeedFilterModel) {
  check(true, 16.0, 2);
}

TEST(SimChain, TheAveragedFieldHasTheBoxcarsAmplitudeAndPhase) {
  const CalFile cal = two_records();
  SimParams p;
  p.dsl = Eigen::Vector3d(100, 0, 5);
  p.spin_period = 3.0;
  p.rate_hz = 4.0;
  p.averaged = true;
  const SimChain sim(cal, p);
  // The mean of Rz(-phi) B over [t, t + 1/f_s], integrated numerically.
  const double t = 0.3;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  const int m = 20000;
  for (int k = 0; k < m; ++k) {
    const double tk = t + (k + 0.5) / (m * p.rate_hz), phi = 2 * kPi * tk / p.spin_period;
    mean += Eigen::Vector3d(std::cos(phi) * 100, -std::sin(phi) * 100, 5) / m;
  }
  EXPECT_LT((sim.ssl_field(t) - mean).cwiseAbs().maxCoeff(), 1e-6);
}

}  // namespace
}  // namespace fgmcal
