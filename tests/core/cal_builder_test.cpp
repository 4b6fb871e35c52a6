#include "fgmcal/cal_builder.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <random>

namespace fgmcal {
namespace {

CalComponents probe1_like() {
  CalComponents c;
  c.ofgm << -5, -11, -4;
  c.alpha << 0.0031, 0.0016, 0.0023;
  c.beta_deg << -0.1166, 0.1218, -0.1248;
  c.unit_z_rotation_deg = 37.5;
  c.mprobe = rot_x(0.3) * rot_y(-1.1) * rot_z(2.0);
  c.mspin << 1, 0, 0.0031, 0, 1, 0.0031, -0.0031, -0.0031, 1;
  c.mscale = Eigen::Vector3d(1.001, 0.999, 1.002).asDiagonal();
  c.osc << 0.5, -0.7, 1.3;
  c.phi_sun_deg = 135.17;
  c.mphase = rot_z(0.001);
  return c;
}

TEST(CalBuilder, StepwiseChainEqualsFoldedRecord) {
  const CalComponents c = probe1_like();
  const CalRecord r = build_record(c);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-60000, 60000);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d b(u(rng), u(rng), u(rng));
    const Eigen::Vector3d stepwise = apply_stepwise(c, b)[8];
    const Eigen::Vector3d folded = r.matrix * b - r.offset;
    EXPECT_LT((stepwise - folded).cwiseAbs().maxCoeff(), 1e-12 * 60000) << i;
  }
}

TEST(CalBuilder, OffsetIdentity) {
  const CalComponents c = probe1_like();
  const CalRecord r = build_record(c);
  const Eigen::Vector3d want = r.matrix * c.ofgm + c.mphase * make_msun(c.phi_sun_deg) * c.osc;
  EXPECT_LT((r.offset - want).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::Matrix3d mcal =
      c.mphase * make_msun(c.phi_sun_deg) * c.mscale * c.mspin * c.mprobe * make_munit(c) * make_mort(c.alpha);
  EXPECT_LT((r.matrix - mcal).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(CalBuilder, ComponentMatricesFollowTheDocumentedConventions) {
  Eigen::Matrix3d mort = make_mort(Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(mort(1, 0), 0.1);
  EXPECT_EQ(mort(2, 0), 0.2);
  EXPECT_EQ(mort(2, 1), 0.3);
  EXPECT_EQ(mort(0, 1), 0.0);
  // Msun turns SR x by +phi about z (x -> (cos, sin, 0)).
  const Eigen::Vector3d x = make_msun(90.0) * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(x[1], 1.0, 1e-15);
  // Munit: beta_xy turns x towards y; beta_xz turns x towards z; beta_yz turns y towards z.
  CalComponents c;
  c.beta_deg << 1, 0, 0;
  EXPECT_GT((make_munit(c) * Eigen::Vector3d::UnitX())[1], 0.0);
  c.beta_deg << 0, 1, 0;
  EXPECT_GT((make_munit(c) * Eigen::Vector3d::UnitX())[2], 0.0);
  c.beta_deg << 0, 0, 1;
  EXPECT_GT((make_munit(c) * Eigen::Vector3d::UnitY())[2], 0.0);
  // The order matters and is honoured: xy then yz differs from yz then xy.
  c.beta_deg << 20, 0, 30;
  const Eigen::Matrix3d a = make_munit(c);
  c.beta_order = {BetaAxis::kYz, BetaAxis::kXz, BetaAxis::kXy};
  const Eigen::Matrix3d b = make_munit(c);
  EXPECT_GT((a - b).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((a * a.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(CalBuilder, DocumentSection4RecordImpliesProbe1Offsets) {
  // The example record with the lost minus of m11 restored.
  Eigen::Matrix3d m;
  m << 0.08291, -0.003200, -0.99635, -0.00041, -1.00000, 0.00116, -0.99654, -0.00292, -0.08448;
  const Eigen::Vector3d ocal(3.61, 11.00, 5.35);
  const Eigen::Vector3d ofgm = m.inverse() * ocal;
  EXPECT_NEAR(ofgm[0], -5.0, 0.01);
  EXPECT_NEAR(ofgm[1], -11.0, 0.01);
  EXPECT_NEAR(ofgm[2], -4.0, 0.01);
  EXPECT_GT(m.determinant(), 0.99);
  // As printed (m11 = +1) it is improper: why the minus was restored.
  m(1, 1) = 1.0;
  EXPECT_NEAR(m.determinant(), -0.9999, 5e-4);
}

}  // namespace
}  // namespace fgmcal
