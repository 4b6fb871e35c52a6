// CalBuilder: composes a cal record (Mcal, Ocal) from the components of
// THM_SOC_113 section 2.2, by the formulas of CALIBRATION.md:
//   Mcal = Mphase Msun Mscale Mspin Mprobe Munit Mort
//   Ocal = Mcal Ofgm + Mphase Msun Osc
//
// Conventions the document leaves open (each one an explicit input or a
// documented choice, see README "Conventions"):
// - Rz(p) = [[cos p, -sin p, 0],[sin p, cos p, 0],[0,0,1]] (Msun as decoded).
// - Munit = Rz(unit_z_rotation) * M_k3 * M_k2 * M_k1, where k1..k3 is
//   `beta_order` (applied first to last; the document's title formula reads
//   Munit = Myz Mxz Mxy, the default order xy, xz, yz), and
//     Mxy = rotation turning x towards y by beta_xy  = Rz(beta_xy)
//     Mxz = rotation turning x towards z by beta_xz  = Ry(-beta_xz)
//     Myz = rotation turning y towards z by beta_yz  = Rx(beta_yz)
// - Mort = [[1,0,0],[a_xy,1,0],[a_xz,a_yz,1]], angles in radians.
// Thread-safety: pure functions.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>

#include "fgmcal/cal_file.h"

namespace fgmcal {

enum class BetaAxis : uint8_t { kXy, kXz, kYz };

struct CalComponents {
  double time = 0.0;                                   // unix seconds of the record
  double spin_period = 3.0;                            // seconds (the record's token 14)
  Eigen::Vector3d ofgm = Eigen::Vector3d::Zero();      // sensor offset, FS
  Eigen::Vector3d alpha = Eigen::Vector3d::Zero();     // a_xy, a_xz, a_yz (rad)
  Eigen::Vector3d beta_deg = Eigen::Vector3d::Zero();  // beta_xy, beta_xz, beta_yz
  std::array<BetaAxis, 3> beta_order = {BetaAxis::kXy, BetaAxis::kXz, BetaAxis::kYz};
  double unit_z_rotation_deg = 0.0;
  Eigen::Matrix3d mprobe = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d mspin = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d mscale = Eigen::Matrix3d::Identity();
  Eigen::Vector3d osc = Eigen::Vector3d::Zero();  // spacecraft offset, SR
  double phi_sun_deg = 135.0;
  Eigen::Matrix3d mphase = Eigen::Matrix3d::Identity();
};

Eigen::Matrix3d rot_x(double rad);
Eigen::Matrix3d rot_y(double rad);
Eigen::Matrix3d rot_z(double rad);
Eigen::Matrix3d make_mort(const Eigen::Vector3d& alpha);
Eigen::Matrix3d make_munit(const CalComponents& c);
Eigen::Matrix3d make_msun(double phi_sun_deg);

// The folded record.
CalRecord build_record(const CalComponents& c);

// Steps 2..10 of section 3 applied one at a time to kr*Bfs (step 1 done by
// the caller), returning the field after each step: [0] after Ofgm
// subtraction ... [8] after Mphase. Used to check the fold.
std::array<Eigen::Vector3d, 9> apply_stepwise(const CalComponents& c, const Eigen::Vector3d& kr_bfs);

}  // namespace fgmcal
