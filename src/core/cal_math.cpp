#include "fgmcal/cal_math.h"

#include <cmath>
#include <numbers>

namespace fgmcal {

CalOptions options_for_profile(Profile p) {
  CalOptions o;
  o.profile = p;
  if (p == Profile::kSpedas) {
    o.filter_model = FilterModel::kSpedas;
    o.kr_mode = KrMode::kFixed;
    o.filter_below_128_only = false;
    o.fge_ignores_mode = true;
    o.probe_e_bz_unusable = true;
    o.bz_drift_probe_e_only = true;
    o.dac_correction = true;
    o.spin_tone = SpinToneMode::kExact;
  }
  return o;
}

double kr_for_range(unsigned range) {
  return std::ldexp(50000.0, -static_cast<int>(16 + range));
}

double seed_amplitude_factor(double fs, double T) {
  const double x = std::numbers::pi / (fs * T);  // pi f_spin / f_s
  return x / std::sin(x);
}

double spedas_amplitude_factor(double fs, double T) {
  return 128.0 / fs * std::sin(std::numbers::pi / 128.0 / T) / std::sin(std::numbers::pi / fs / T);
}

bool filter_applies(const CalOptions& opts, const SampleParams& p) {
  return opts.filter_model != FilterModel::kNone && p.mode == 0 && p.filter == opts.averaging_mode &&
         (!opts.filter_below_128_only || p.rate_hz < 128.0) && p.type != DataType::kFge;
}

Eigen::Matrix3d filter_matrix(FilterModel model, double fs, double T) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  switch (model) {
    case FilterModel::kNone:
      break;
    case FilterModel::kSpedas: {
      const double k = spedas_amplitude_factor(fs, T);
      m(0, 0) = k;
      m(1, 1) = k;
      break;
    }
    case FilterModel::kSeed:
    case FilterModel::kSeedCalmd: {
      const double k = seed_amplitude_factor(fs, T);
      const double a = -std::numbers::pi / (fs * T);  // alpha_delay
      const double c = std::cos(a), s = std::sin(a);
      const double sgn = model == FilterModel::kSeed ? 1.0 : -1.0;
      // diag(1/d, 1/d, 1) * R
      m(0, 0) = k * c;
      m(0, 1) = k * sgn * s;
      m(1, 0) = -k * sgn * s;
      m(1, 1) = k * c;
      break;
    }
  }
  return m;
}

Affine3 fold(const CalRecord& rec, const SampleParams& p, const CalOptions& opts) {
  Eigen::Vector3d kr;
  for (int i = 0; i < 3; ++i) kr[i] = opts.kr_mode == KrMode::kFixed ? kFixedKr : kr_for_range(p.range[i]);
  Eigen::Matrix3d mf = Eigen::Matrix3d::Identity();
  if (filter_applies(opts, p)) {
    const double T = p.spin_period > 0.0 ? p.spin_period : rec.spin_period;
    mf = filter_matrix(opts.filter_model, p.rate_hz, T);
  }
  const Eigen::Matrix3d a = mf * rec.matrix * kr.asDiagonal();
  const Eigen::Vector3d o = mf * rec.offset;
  Affine3 f;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) f.m[3 * r + c] = a(r, c);
    f.o[r] = o[r];
  }
  return f;
}

}  // namespace fgmcal
