#include "fgmcal/frame_products.h"

#include <cmath>
#include <numbers>

#include "fgmcal/calibrator.h"

namespace fgmcal {
namespace {

namespace pb = themis::fgm::v1;

// The metadata of `from` onto `to` (not the vectors, rewritten by the caller;
// CopyFrom would copy three arrays only to overwrite them).
void copy_metadata(const pb::SslFrame& from, pb::Coordinates c, pb::SslFrame* to) {
  to->set_probe(from.probe());
  to->set_datatype(from.datatype());
  to->set_sequence(from.sequence());
  to->set_start_time(from.start_time());
  to->set_sample_rate(from.sample_rate());
  to->set_cal_time(from.cal_time());
  to->set_cal_version(from.cal_version());
  to->set_cal_file(from.cal_file());
  to->set_flags(from.flags());
  to->set_records_used(from.records_used());
  to->set_filter_model(from.filter_model());
  to->set_range(from.range());
  to->set_mode(from.mode());
  to->set_filter(from.filter());
  to->set_spin_period(from.spin_period());
  to->set_coordinates(c);
  to->set_sun_pulse_time(from.sun_pulse_time());
  to->set_profile(from.profile());
  const int n = from.bx_size();
  to->mutable_bx()->Resize(n, 0.0);
  to->mutable_by()->Resize(n, 0.0);
  to->mutable_bz()->Resize(n, 0.0);
}

}  // namespace

double frame_sample_time(const pb::SslFrame& f, int i) {
  return TimeAxis{f.start_time(), f.sample_rate(), {}}.at(static_cast<size_t>(i));
}

namespace {

// The sample time of frame_sample_time; the index as an int (the same double)
// converts in a vector register.
double sample_time(double start, double rate, size_t i) {
  return start + static_cast<double>(static_cast<int>(i)) / rate;
}

// B_dsl of n samples with one pulse reference, radians() written out, in a
// loop without a branch that the compiler vectorises (the arrays do not
// overlap: __restrict, six being more than it checks at run time).
// REQUIRES: every phase within spin_sincos_fast's range.
void despin_pulse(size_t n, double start, double rate, double w, double pulse, const double* __restrict bx,
                  const double* __restrict by, const double* __restrict bz, double* __restrict x, double* __restrict y,
                  double* __restrict z) {
  for (size_t i = 0; i < n; ++i) {
    const Vec3 v = rotate_z(spin_sincos_fast(w * (sample_time(start, rate, i) - pulse)), bx[i], by[i], bz[i]);
    x[i] = v[0];
    y[i] = v[1];
    z[i] = v[2];
  }
}

}  // namespace

void despin_frame(const pb::SslFrame& ssl, const FramePhases& phases, pb::SslFrame* dsl) {
  copy_metadata(ssl, pb::DSL, dsl);
  dsl->set_spin_period(phases.at(0).period);
  dsl->set_sun_pulse_time(phases.at(0).pulse);
  const size_t n = static_cast<size_t>(ssl.bx_size());
  const double *bx = ssl.bx().data(), *by = ssl.by().data(), *bz = ssl.bz().data();
  double* x = dsl->mutable_bx()->mutable_data();
  double* y = dsl->mutable_by()->mutable_data();
  double* z = dsl->mutable_bz()->mutable_data();
  const double start = ssl.start_time(), rate = ssl.sample_rate();
  // Each sample is ssl_to_dsl(ref.radians(t), ...) (coordinates.h, what `fgmcal apply` calls): the
  // same operations, so the same bits.
  const PhaseReference& ref = phases.at(0);
  if (n > 0 && phases.count == 1 && !ref.from_spin_model()) {
    // The phase grows with i (times and their rounding are monotonic): if both ends are within
    // spin_sincos_fast's range, every sample is.
    const double w = 2.0 * std::numbers::pi / ref.period;
    const auto phi = [&](size_t i) { return w * (sample_time(start, rate, i) - ref.pulse); };
    if (std::fabs(phi(0)) < kFastSinCosLimit && std::fabs(phi(n - 1)) < kFastSinCosLimit) {
      despin_pulse(n, start, rate, w, ref.pulse, bx, by, bz, x, y, z);
      return;
    }
  }
  // The spin model's phases (one a sample), or a phase beyond the fast range.
  for (size_t i = 0; i < n; ++i) {
    const Vec3 v = ssl_to_dsl(phases.at(i).radians(sample_time(start, rate, i)), bx[i], by[i], bz[i]);
    x[i] = v[0];
    y[i] = v[1];
    z[i] = v[2];
  }
}

bool attitude_covers(const pb::SslFrame& f, const Attitude& att) {
  const int n = f.bx_size();
  return n > 0 && att.covers(frame_sample_time(f, 0)) && att.covers(frame_sample_time(f, n - 1));
}

void geo_frames(const pb::SslFrame& dsl, const Attitude& att, GeoInterpolator& geo, pb::SslFrame* gse,
                pb::SslFrame* gsm) {
  GeoOutput o;
  if (gse) {
    copy_metadata(dsl, pb::GSE, gse);
    o.gse_x = gse->mutable_bx()->mutable_data();
    o.gse_y = gse->mutable_by()->mutable_data();
    o.gse_z = gse->mutable_bz()->mutable_data();
  }
  if (gsm) {
    copy_metadata(dsl, pb::GSM, gsm);
    o.gsm_x = gsm->mutable_bx()->mutable_data();
    o.gsm_y = gsm->mutable_by()->mutable_data();
    o.gsm_z = gsm->mutable_bz()->mutable_data();
  }
  // The samples' times are frame_sample_time's (TimeAxis::at), as `fgmcal apply` gives them to at().
  geo.frame(att, dsl.start_time(), dsl.sample_rate(), static_cast<size_t>(dsl.bx_size()), dsl.bx().data(),
            dsl.by().data(), dsl.bz().data(), o);
}

void spin_fit_message(const SpinFit& fit, const char* probe, pb::DataType type, uint64_t cal_version,
                      const std::string& profile, const Attitude* att, bool gse, bool gsm, pb::SpinFit* out) {
  out->set_probe(probe);
  out->set_datatype(type);
  out->set_time(fit.time);
  out->set_bx(fit.bx);
  out->set_by(fit.by);
  out->set_bz(fit.bz);
  out->set_a(fit.a);
  out->set_sigma(fit.sigma);
  out->set_npoints(fit.npoints);
  out->set_spin_start(fit.spin_start);
  out->set_spin_period(fit.spin_period);
  out->set_cal_version(cal_version);
  out->set_profile(profile);
  out->clear_gse();
  out->clear_gsm();
  if (!att || !(gse || gsm) || !att->covers(fit.time)) return;
  const GeoVectors g = dsl_to_geo(*att, fit.time, Vec3{fit.bx, fit.by, fit.bz});
  for (int k = 0; k < 3 && gse; ++k) out->add_gse(g.gse[static_cast<size_t>(k)]);
  for (int k = 0; k < 3 && gsm; ++k) out->add_gsm(g.gsm[static_cast<size_t>(k)]);
}

}  // namespace fgmcal
