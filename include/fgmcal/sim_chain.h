// SimChain: the calibration run backwards for a simulated probe - the raw
// counts the FGM would report for a constant field B_dsl on a probe spinning
// at `spin_period` about SSL z, through a cal file's records. fgm-sim's
// physics, on which the end-to-end tests rely; unit-tested against the
// forward Calibrator (tests/core/sim_chain_test.cpp).
//
// The field in SSL at time t is Rz(-phi) B_dsl, phi = 2 pi (t - phase_t0) /
// spin_period (the probe spins positively, so a fixed field turns backwards
// in SSL). When `averaged`, the counts are those of the on-board boxcar over
// [t, t + 1/f_s]: spin-plane amplitude sin(x)/x and phase advanced by x,
// x = pi / (f_s spin_period) - the time-tag convention the seed Mfilter
// undoes (README "Conventions"). Counts = (Mcal kr)^-1 (B + Ocal'), with the
// probe-E Bz drift in Ocal', rounded to integers.
// Thread-safety: const methods may run on any thread.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "fgmcal/cal_file.h"

namespace fgmcal {

struct SimParams {
  Eigen::Vector3d dsl = Eigen::Vector3d::Zero();  // nT
  double spin_period = 3.0;                       // s
  double rate_hz = 128.0;                         // f_s
  double phase_t0 = 0.0;                          // unix time of phi = 0
  unsigned range = 8;                             // header range: kr = 50000/2^(16+range)
  bool averaged = false;                          // on-board averaging (the header filter mode says so)
};

class SimChain {
 public:
  // REQUIRES: cal.size() > 0, p.spin_period > 0, p.rate_hz > 0.
  SimChain(const CalFile& cal, const SimParams& p);

  // The SSL field the sensor sees at t (averaged when p.averaged).
  Eigen::Vector3d ssl_field(double t) const;
  // The counts for time t.
  std::array<int32_t, 3> counts(double t) const;

 private:
  const CalFile& cal_;
  SimParams p_;
  std::vector<Eigen::Matrix3d> inverse_;  // (Mcal kr)^-1 per record, computed once
};

}  // namespace fgmcal
