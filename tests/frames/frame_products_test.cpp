// The daemon's product frames (frame_products.h) against the per-sample
// functions `fgmcal apply` calls on rows (coordinates.h), bit for bit, and
// against the exact formulas (libm's sin and cos; the exact geometry) within
// 1e-11 of |B|: one pulse for a 1024-sample frame, and the spin model's
// phase per sample.
#include "fgmcal/frame_products.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "fgm.pb.h"

namespace fgmcal {
namespace {

namespace pb = themis::fgm::v1;

pb::SslFrame ssl_frame(double start, double rate, int n) {
  pb::SslFrame f;
  f.set_probe("tha");
  f.set_start_time(start);
  f.set_sample_rate(rate);
  f.set_coordinates(pb::SSL);
  for (int i = 0; i < n; ++i) {  // 25000 nT, every direction
    f.add_bx(25000.0 * std::cos(0.01 * i) * std::cos(0.003 * i));
    f.add_by(25000.0 * std::sin(0.01 * i) * std::cos(0.003 * i));
    f.add_bz(25000.0 * std::sin(0.003 * i));
  }
  return f;
}

// The worst |DSL - exact| of a despun frame in nT, each sample also checked bit for bit against
// ssl_to_dsl on its own (the offline rows' call).
double despin_worst(const pb::SslFrame& ssl, const FramePhases& phases) {
  pb::SslFrame dsl;
  despin_frame(ssl, phases, &dsl);
  double worst = 0.0;
  for (int i = 0; i < ssl.bx_size(); ++i) {
    const double t = frame_sample_time(ssl, i), phi = phases.at(static_cast<size_t>(i)).radians(t);
    const Vec3 row = ssl_to_dsl(phi, ssl.bx(i), ssl.by(i), ssl.bz(i));
    EXPECT_EQ(dsl.bx(i), row[0]) << i;
    EXPECT_EQ(dsl.by(i), row[1]) << i;
    EXPECT_EQ(dsl.bz(i), row[2]) << i;
    const double c = std::cos(phi), s = std::sin(phi);
    worst = std::max({worst, std::fabs(dsl.bx(i) - (c * ssl.bx(i) - s * ssl.by(i))),
                      std::fabs(dsl.by(i) - (s * ssl.bx(i) + c * ssl.by(i)))});
  }
  return worst;
}

TEST(FrameProducts, DespinIsThePerSampleFunctionAndWithinItsBoundOfLibm) {
  const pb::SslFrame f = ssl_frame(1.7e9 + 0.3, 128.0, 1024);
  double worst = 0.0;
  // One pulse: the last before the frame, one long before (phases up to 1e6 rad), one beyond
  // the fast range (libm for the frame).
  for (double back : {1.7, 1000.0, 4.7e5, 5e5}) {
    const PhaseReference ref = PhaseReference::from_pulse(f.start_time() - back, 3.0);
    worst = std::max(worst, despin_worst(f, FramePhases{&ref, 1}));
  }
  // The spin model: a phase reference a sample, the step from one to the next not constant.
  std::vector<PhaseReference> refs;
  for (int i = 0; i < f.bx_size(); ++i) {
    const double t = frame_sample_time(f, i), period = 3.0 + 1e-4 * std::sin(i * 0.01);
    refs.push_back(PhaseReference::from_model(t - 0.5, period, std::fmod(i * 7.3 + 0.1 * i * i, 360.0)));
  }
  worst = std::max(worst, despin_worst(f, FramePhases{refs.data(), refs.size()}));
  std::printf("despin_frame: worst departure from libm's sin and cos %.3g nT at 25000 nT\n", worst);
  EXPECT_LE(worst, 1e-11 * 25000.0);
}

TEST(FrameProducts, GeoFramesAreThePerSampleFunctionAcrossPiecesAndMidnight) {
  // 8 s frames of 1024 samples across a UT midnight and a 64-s piece's end; one interpolator
  // kept from frame to frame (the daemon's), rows through at() (`fgmcal apply`'s).
  const double midnight = 1577836800.0;  // 2020-01-01
  auto att = Attitude::from_rows(
      {{midnight - 100.0, 40.0, 63.0}, {midnight - 20.3, 40.02, 62.99}, {midnight + 100.0, 40.05, 62.97}}, "att");
  ASSERT_TRUE(att.is_ok());
  GeoInterpolator live, rows;
  for (double start = midnight - 40.0; start < midnight + 40.0; start += 8.0) {
    pb::SslFrame dsl = ssl_frame(start, 128.0, 1024), gse, gsm;
    dsl.set_coordinates(pb::DSL);
    geo_frames(dsl, att.value(), live, &gse, &gsm);
    ASSERT_EQ(gse.coordinates(), pb::GSE);
    ASSERT_EQ(gsm.bx_size(), 1024);
    pb::SslFrame only_gsm;
    geo_frames(dsl, att.value(), live, nullptr, &only_gsm);
    for (int i = 0; i < dsl.bx_size(); ++i) {
      const GeoVectors g = rows.at(att.value(), frame_sample_time(dsl, i), {dsl.bx(i), dsl.by(i), dsl.bz(i)});
      ASSERT_EQ(gse.bx(i), g.gse[0]);
      ASSERT_EQ(gse.by(i), g.gse[1]);
      ASSERT_EQ(gse.bz(i), g.gse[2]);
      ASSERT_EQ(gsm.bx(i), g.gsm[0]);
      ASSERT_EQ(gsm.by(i), g.gsm[1]);
      ASSERT_EQ(gsm.bz(i), g.gsm[2]);
      ASSERT_EQ(only_gsm.bz(i), g.gsm[2]);
    }
  }
}

}  // namespace
}  // namespace fgmcal
