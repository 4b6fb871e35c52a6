#include "fgmcal/sim_chain.h"

#include <Eigen/LU>
#include <cmath>
#include <numbers>

#include "fgmcal/cal_math.h"

namespace fgmcal {

SimChain::SimChain(const CalFile& cal, const SimParams& p) : cal_(cal), p_(p) {
  const double kr = kr_for_range(p.range);
  inverse_.reserve(cal.size());
  for (const CalRecord& rec : cal.records()) inverse_.push_back((rec.matrix * kr).inverse());
}

Eigen::Vector3d SimChain::ssl_field(double t) const {
  double phi = 2.0 * std::numbers::pi * (t - p_.phase_t0) / p_.spin_period;
  double d = 1.0;
  if (p_.averaged) {  // boxcar over [t, t + 1/f_s]: centre phase, amplitude sin(x)/x
    const double x = std::numbers::pi / (p_.rate_hz * p_.spin_period);
    phi += x;
    d = std::sin(x) / x;
  }
  const double c = std::cos(-phi), s = std::sin(-phi);
  return {d * (c * p_.dsl[0] - s * p_.dsl[1]), d * (s * p_.dsl[0] + c * p_.dsl[1]), p_.dsl[2]};
}

std::array<int32_t, 3> SimChain::counts(double t) const {
  const size_t r = cal_.select(t);
  Eigen::Vector3d o = cal_[r].offset;
  o[2] -= cal_.bz_correction(r, t);
  const Eigen::Vector3d c = inverse_[r] * (ssl_field(t) + o);
  return {static_cast<int32_t>(std::lround(c[0])), static_cast<int32_t>(std::lround(c[1])),
          static_cast<int32_t>(std::lround(c[2]))};
}

}  // namespace fgmcal
