#include "fgmcal/spin_model.h"

#include <algorithm>
#include <cmath>

#include "fgmcal/interpol.h"

namespace fgmcal {
namespace {

using Segment = SpinModel::Segment;

// segment_interp_t.pro for one segment and one time; `mask` is its keyword
// (interp_t passes 3; addseg passes none, which the procedure makes 1).
SpinModelAt segment_interp_t(const Segment& s, double t, int64_t mask) {
  SpinModelAt a;
  a.segflags = s.segflags;
  a.eclipse_delta_phi = 0.0;  // "important that this variable is initialized to 0"
  const bool branch2 = (s.segflags & mask) == mask && s.idpu_spinper > 1.0;
  if (t < s.t1) {
    const double dt = s.t1 - t;
    const double spinper = 360.0 / s.b;
    const double fracspins = dt / spinper;
    const double intspins = std::ceil(fracspins);
    a.spin_period = spinper;
    a.phase = (intspins - fracspins) * 360.0;
    a.spin_count = static_cast<double>(s.c1) - intspins;
    a.last_pulse = s.t1 - intspins * spinper;
  } else if (t > s.t2) {
    const double dt = t - s.t2;
    const double bp = s.b + 2.0 * s.c * (s.t2 - s.t1);
    const double spinper = 360.0 / bp;
    const double fracspins = dt / spinper;
    if (branch2) {
      const double model_phi = fracspins * 360.0;
      const double idpu_phi = dt * (360.0 / s.idpu_spinper);
      a.eclipse_delta_phi = s.initial_delta_phi + (model_phi - idpu_phi);
    }
    const double intspins = std::floor(fracspins);
    a.spin_period = spinper;
    a.phase = (fracspins - intspins) * 360.0;
    a.spin_count = static_cast<double>(s.c2) + intspins;
    a.last_pulse = s.t2 + intspins * spinper;
  } else {
    const double dt = t - s.t1;
    const double phi = s.b * dt + s.c * dt * dt;
    const double bp = s.b + 2.0 * s.c * dt;
    a.spin_period = 360.0 / bp;
    a.phase = std::fmod(phi, 360.0);
    const double fracspins = phi / 360.0;
    const double count = std::floor(fracspins);
    const double phi_lastpulse = count * 360.0;
    // The time of the last pulse: the root of the quadratic (linear when c is ~0).
    const double tlast_dt = std::fabs(s.c) < 1e-12
                                ? phi_lastpulse / s.b
                                : (-s.b + std::sqrt(s.b * s.b - 4.0 * s.c * (-phi_lastpulse))) / (2.0 * s.c);
    if (branch2) {
      const double model_phi = fracspins * 360.0;
      const double idpu_phi = dt * (360.0 / s.idpu_spinper);
      a.eclipse_delta_phi = s.initial_delta_phi + (model_phi - idpu_phi);
    }
    a.last_pulse = s.t1 + tlast_dt;
    a.spin_count = count + static_cast<double>(s.c1);
  }
  return a;
}

// segment_interp_n.pro: the time of spin number n of a segment.
double segment_interp_n(const Segment& s, int64_t n) {
  if (n < s.c1) {
    const double spinper = 360.0 / s.b;
    return s.t1 - static_cast<double>(s.c1 - n) * spinper;
  }
  if (n > s.c2) {
    const double bp = s.b + 2.0 * s.c * (s.t2 - s.t1);
    return s.t2 + (360.0 / bp) * static_cast<double>(n - s.c2);
  }
  const double phi = 360.0 * static_cast<double>(n - s.c1);
  const double dt =
      std::fabs(s.c) < 1e-12 ? phi / s.b : (-s.b + std::sqrt(s.b * s.b - 4.0 * s.c * (-phi))) / (2.0 * s.c);
  return s.t1 + dt;
}

}  // namespace

Status SpinModel::add(Segment n, const std::string& source) {
  if (segs_.empty()) {
    segs_.push_back(n);
    return Status::ok();
  }
  Segment& l = segs_.back();
  // Contiguous within a microsecond, as SPEDAS since 2023; IDL's 1.0e-06 is a single-precision literal.
  if (std::fabs(n.t1 - l.t2) <= static_cast<double>(1.0e-6f)) {
    n.c1 = l.c2;
    n.c2 = l.c2 + n.c2;
    segs_.push_back(n);
    return Status::ok();
  }
  const double gap_spin_count = (n.t1 - l.t2) / (360.0 / l.b);
  const double gap_idpu_spinper = (n.idpu_spinper + l.idpu_spinper) / 2.0;
  const int64_t gap_segflags = n.segflags & l.segflags;
  Segment fill;
  fill.c = 0.0;
  fill.npts = 0;
  fill.phaserr = 0.0;
  fill.idpu_spinper = gap_idpu_spinper;
  fill.segflags = gap_segflags;
  if (gap_spin_count > 0.5) {  // a gap of a spin or more: a bridge of whole spins
    const auto gap_nspins = static_cast<int64_t>(std::floor(gap_spin_count + 0.5));
    const double gap_spinper = (n.t1 - l.t2) / (1.0 * static_cast<double>(gap_nspins));
    fill.t1 = l.t2;
    fill.t2 = n.t1;
    fill.c1 = l.c2;
    fill.c2 = l.c2 + gap_nspins;
    fill.b = 360.0 / gap_spinper;
    fill.maxgap = n.t1 - l.t2;
    fill.initial_delta_phi = segment_interp_t(l, l.t2, 1).eclipse_delta_phi;
    n.c1 = fill.c2;
    n.c2 = n.c1 + n.c2;
    segs_.push_back(fill);
    segs_.push_back(n);
    return Status::ok();
  }
  if (gap_spin_count > -0.5) {  // under half a spin: take a spin from one side, then bridge it
    if (l.c2 - l.c1 >= 2) {
      const int64_t c2_new = l.c2 - 1;
      const double t_last = segment_interp_n(l, c2_new);
      // IDL's seven-argument call: the "delta phi" it keeps is the segment flags.
      fill.initial_delta_phi = static_cast<double>(segment_interp_t(l, t_last, 1).segflags);
      l.c2 = c2_new;
      l.t2 = t_last;
      fill.t1 = t_last;
      fill.t2 = n.t1;
      fill.c1 = c2_new;
      fill.c2 = c2_new + 1;
      fill.b = 360.0 / (n.t1 - t_last);
      fill.maxgap = n.t1 - t_last;
      n.c1 = fill.c2;
      n.c2 = n.c2 + n.c1;
      segs_.push_back(fill);
      segs_.push_back(n);
      return Status::ok();
    }
    if (n.c2 >= 2) {
      const double t_last = segment_interp_n(n, 1);
      // Both seven-argument calls: segment flags where delta phi was meant.
      fill.initial_delta_phi = static_cast<double>(segment_interp_t(l, l.t2, 1).segflags);
      const double n_initial_delta_phi = static_cast<double>(segment_interp_t(n, t_last, 1).segflags);
      const double dt = t_last - n.t1;
      n.b = n.b + 2.0 * n.c * dt;
      n.t1 = n.t1 + dt;
      n.c1 = l.c2 + 1;
      n.c2 = n.c2 + n.c1;
      n.initial_delta_phi = n_initial_delta_phi;
      fill.t1 = l.t2;
      fill.t2 = n.t1;
      fill.c1 = l.c2;
      fill.c2 = l.c2 + 1;
      fill.b = 360.0 / (n.t1 - l.t2);
      fill.maxgap = n.t1 - l.t2;
      segs_.push_back(fill);
      segs_.push_back(n);
      return Status::ok();
    }
    return Status::parse_error(source + ": a gap of under half a spin at unix " + std::to_string(l.t2) +
                               " between segments of one spin each (SPEDAS: \"should not happen\")");
  }
  return Status::parse_error(source + ": segments out of order: one starts at unix " + std::to_string(n.t1) +
                             ", more than half a spin before the previous one ends (" + std::to_string(l.t2) + ")");
}

Result<SpinModel> SpinModel::build(const SpinModelInput& in, const SpinModelOptions& opts, const std::string& source) {
  // spinmodel_post_process: the eclipse model when asked and present, else the standard one.
  const bool ecl = opts.eclipse_level > 0 && in.eclipse.size() > 0;
  const SpinSegmentRecords& r = ecl ? in.eclipse : in.standard;
  const std::string var = ecl ? "th?_spin_ecl_" : "th?_spin_";
  const size_t n = r.size();
  if (n == 0) return Status::parse_error(source + ": " + var + "tend: no spin model segments");
  for (const auto* v : {&r.t2, &r.spinper, &r.c, &r.phaserr, &r.maxgap, &r.initial_delta_phi, &r.idpu_spinper})
    if (v->size() != n)
      return Status::parse_error(source + ": " + var + "*: the segment variables disagree in records");
  if (r.nspins.size() != n || r.npts.size() != n || r.segflags.size() != n)
    return Status::parse_error(source + ": " + var + "*: the segment variables disagree in records");
  // SPEDAS: "spinper[0] = 0 ..., probably due to empty tplot variable" (no model).
  if (r.spinper[0] == 0.0)
    return Status::parse_error(source + ": " + var + "spinper: the first spin period is 0 (no model)");
  SpinModel m;
  m.model_used_ = ecl ? 1 : 0;
  m.use_correction_ = opts.phase_correction;
  m.corr_ = in.correction;
  m.segs_.reserve(2 * n);
  for (size_t i = 0; i < n; ++i) {
    if (!(std::isfinite(r.spinper[i]) && r.spinper[i] > 0.0) || !std::isfinite(r.t1[i]) || !std::isfinite(r.t2[i]) ||
        !std::isfinite(r.c[i]))
      return Status::parse_error(source + ": " + var + "spinper: segment " + std::to_string(i) +
                                 " has no usable spin period, start or end");
    if (r.t2[i] < r.t1[i])
      return Status::parse_error(source + ": " + var + "tend: segment " + std::to_string(i) + " ends before it starts");
    Segment s;
    s.t1 = r.t1[i];
    s.t2 = r.t2[i];
    s.c1 = 0;
    s.c2 = r.nspins[i];
    s.b = 360.0 / r.spinper[i];
    s.c = r.c[i];
    s.npts = r.npts[i];
    s.maxgap = r.maxgap[i];
    s.phaserr = r.phaserr[i];
    s.initial_delta_phi = r.initial_delta_phi[i];
    s.idpu_spinper = r.idpu_spinper[i];
    s.segflags = r.segflags[i];
    if (Status st = m.add(s, source + ": " + var + "time"); !st.is_ok()) return st;
  }
  if (opts.eclipse_level == 2 && ecl) {
    // adjust_delta_phi: every segment whose midpoint lies in [start, end].
    const size_t k = std::min({in.fgm_corr_start.size(), in.fgm_corr_end.size(), in.fgm_corr_offset.size()});
    for (size_t j = 0; j < k; ++j) {
      for (Segment& s : m.segs_) {
        const double mid = (s.t1 + s.t2) / 2.0;
        if (mid >= in.fgm_corr_start[j] && mid <= in.fgm_corr_end[j]) {
          s.initial_delta_phi += in.fgm_corr_offset[j];
          s.segflags |= 4;
        }
      }
    }
  }
  return m;
}

size_t SpinModel::find(double t) const {
  // findseg_t: VALUE_LOCATE of the start times, clamped into the segments.
  const auto it = std::upper_bound(segs_.begin(), segs_.end(), t, [](double u, const Segment& s) { return u < s.t1; });
  return it == segs_.begin() ? 0 : static_cast<size_t>(it - segs_.begin()) - 1;
}

double SpinModel::correction(double t) const {
  // adjust_spinphase: INTERPOL between the correction's times, held at the first
  // value before them and at the last from the last time on.
  const std::vector<double>& x = corr_.time;
  const std::vector<double>& v = corr_.value;
  if (x.empty()) return 0.0;
  if (x.size() < 2 || t < x.front()) return v.front();
  if (t >= x.back()) return v.back();
  const size_t s = interpol_segment(x.size(), t, [&](size_t k) { return x[k]; });
  if (corr_.single_precision) {
    // CDF_FLOAT values: IDL subtracts the two floats in single precision.
    const auto dv = static_cast<double>(static_cast<float>(v[s + 1]) - static_cast<float>(v[s]));
    return (t - x[s]) * dv / (x[s + 1] - x[s]) + v[s];
  }
  return interpol_linear(t, x[s], x[s + 1], v[s], v[s + 1]);
}

SpinModelAt SpinModel::at(double t) const {
  SpinModelAt a = segment_interp_t(segs_[find(t)], t, 3);
  if (use_correction_) {
    double p = a.phase - correction(t);
    if (p < 0.0) p += 360.0;
    if (p >= 360.0) p -= 360.0;
    a.phase = p;
  }
  return a;
}

std::vector<std::pair<double, double>> SpinModel::shadows() const {
  std::vector<std::pair<double, double>> out;
  bool in_shadow = false;
  for (const Segment& s : segs_) {
    const bool eclipse = (s.segflags & 1) != 0;
    if (eclipse && !in_shadow) out.emplace_back(s.t1, s.t2);
    if (eclipse && in_shadow) out.back().second = s.t2;
    in_shadow = eclipse;
  }
  return out;
}

}  // namespace fgmcal
