#include "fgmcal/cal_builder.h"

#include <cmath>
#include <numbers>

namespace fgmcal {
namespace {
double deg(double d) {
  return d * std::numbers::pi / 180.0;
}
}  // namespace

Eigen::Matrix3d rot_x(double a) {
  Eigen::Matrix3d m;
  m << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  return m;
}
Eigen::Matrix3d rot_y(double a) {
  Eigen::Matrix3d m;
  m << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
  return m;
}
Eigen::Matrix3d rot_z(double a) {
  Eigen::Matrix3d m;
  m << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return m;
}

Eigen::Matrix3d make_mort(const Eigen::Vector3d& a) {
  Eigen::Matrix3d m;
  m << 1, 0, 0, a[0], 1, 0, a[1], a[2], 1;
  return m;
}

Eigen::Matrix3d make_munit(const CalComponents& c) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  for (BetaAxis ax : c.beta_order) {
    Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
    switch (ax) {
      case BetaAxis::kXy:
        r = rot_z(deg(c.beta_deg[0]));
        break;
      case BetaAxis::kXz:
        r = rot_y(-deg(c.beta_deg[1]));
        break;
      case BetaAxis::kYz:
        r = rot_x(deg(c.beta_deg[2]));
        break;
    }
    m = r * m;  // later rotations multiply from the left
  }
  return rot_z(deg(c.unit_z_rotation_deg)) * m;
}

Eigen::Matrix3d make_msun(double phi_deg) {
  return rot_z(deg(phi_deg));
}

CalRecord build_record(const CalComponents& c) {
  const Eigen::Matrix3d sun = c.mphase * make_msun(c.phi_sun_deg);
  CalRecord r;
  r.time = c.time;
  r.spin_period = c.spin_period;
  r.matrix = sun * c.mscale * c.mspin * c.mprobe * make_munit(c) * make_mort(c.alpha);
  r.offset = r.matrix * c.ofgm + sun * c.osc;
  return r;
}

std::array<Eigen::Vector3d, 9> apply_stepwise(const CalComponents& c, const Eigen::Vector3d& b) {
  std::array<Eigen::Vector3d, 9> s;
  s[0] = b - c.ofgm;                       // 2: Ofgm, FS
  s[1] = make_mort(c.alpha) * s[0];        // 3: FS -> FGS
  s[2] = make_munit(c) * s[1];             // 4: FGS -> UNIT
  s[3] = c.mprobe * s[2];                  // 5: UNIT -> probe
  s[4] = c.mspin * s[3];                   // 6: probe -> SR
  s[5] = c.mscale * s[4];                  // 7: scale, SR
  s[6] = s[5] - c.osc;                     // 8: Osc, SR
  s[7] = make_msun(c.phi_sun_deg) * s[6];  // 9: SR -> SSL
  s[8] = c.mphase * s[7];                  // 10: phase, SSL
  return s;
}

}  // namespace fgmcal
