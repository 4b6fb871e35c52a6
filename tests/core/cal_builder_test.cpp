#include "fgmcal/cal_builder.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <array>
#include <cmath>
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

// An oracle that shares nothing with cal_builder.cpp but the inputs: every
// step of section 3 applied to a vector by its physical description, in plain
// arithmetic (Rodrigues' formula for each rotation, the matrices of the
// components as given), with every factor non-identity. The builder's folded
// record applied as Mcal b - Ocal must give the same field.
using V = std::array<double, 3>;

V rotate(const V& v, const V& axis, double rad) {  // right-handed, Rodrigues
  const double c = std::cos(rad), s = std::sin(rad);
  const V k = axis;
  const V kxv = {k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0]};
  const double kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
  V r;
  for (int i = 0; i < 3; ++i) r[i] = v[i] * c + kxv[i] * s + k[i] * kv * (1 - c);
  return r;
}

V times(const Eigen::Matrix3d& m, const V& v) {
  V r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r[i] += m(i, j) * v[j];
  return r;
}

V independent_chain(const CalComponents& c, const V& kr_bfs) {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  const V ex = {1, 0, 0}, ey = {0, 1, 0}, ez = {0, 0, 1};
  V v = {kr_bfs[0] - c.ofgm[0], kr_bfs[1] - c.ofgm[1], kr_bfs[2] - c.ofgm[2]};  // step 2, FS
  // Mort: the FS axes are not orthogonal; y leans on x by a_xy, z on x and y by a_xz, a_yz.
  v = {v[0], c.alpha[0] * v[0] + v[1], c.alpha[1] * v[0] + c.alpha[2] * v[1] + v[2]};
  // Munit: beta_xy turns x towards y (about +z), beta_xz turns x towards z
  // (about -y), beta_yz turns y towards z (about +x), in beta_order; then the
  // rotation about z into UNIT.
  for (BetaAxis a : c.beta_order) {
    if (a == BetaAxis::kXy) v = rotate(v, ez, c.beta_deg[0] * kDeg);
    if (a == BetaAxis::kXz) v = rotate(v, {-ey[0], -ey[1], -ey[2]}, c.beta_deg[1] * kDeg);
    if (a == BetaAxis::kYz) v = rotate(v, ex, c.beta_deg[2] * kDeg);
  }
  v = rotate(v, ez, c.unit_z_rotation_deg * kDeg);
  v = times(c.mprobe, v);
  v = times(c.mspin, v);
  v = times(c.mscale, v);
  v = {v[0] - c.osc[0], v[1] - c.osc[1], v[2] - c.osc[2]};  // step 8, SR
  v = rotate(v, ez, c.phi_sun_deg * kDeg);                  // Msun: SR -> SSL, +phi about z
  return times(c.mphase, v);
}

TEST(CalBuilder, FoldedRecordMatchesAnIndependentStepByStepChain) {
  CalComponents c = probe1_like();
  // Every factor away from identity, and a non-default beta order.
  c.beta_deg << 1.7, -2.3, 0.9;
  c.beta_order = {BetaAxis::kYz, BetaAxis::kXy, BetaAxis::kXz};
  c.unit_z_rotation_deg = -12.25;
  c.mscale << 1.01, 0.002, -0.003, 0.001, 0.98, 0.004, -0.002, 0.003, 1.02;
  c.mphase << std::cos(0.02), -std::sin(0.02), 0, std::sin(0.02), std::cos(0.02), 0, 0, 0, 1;
  const CalRecord r = build_record(c);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-60000, 60000);
  double worst = 0;
  for (int i = 0; i < 200; ++i) {
    const V b = {u(rng), u(rng), u(rng)};
    const V want = independent_chain(c, b);
    const Eigen::Vector3d got = r.matrix * Eigen::Vector3d(b[0], b[1], b[2]) - r.offset;
    for (int k = 0; k < 3; ++k) {
      const double err = std::abs(got[k] - want[k]);
      ASSERT_FALSE(std::isnan(got[k])) << i;
      worst = std::max(worst, err);
    }
  }
  EXPECT_LT(worst, 1e-9) << "nT over |B| up to 1e5 nT";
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
