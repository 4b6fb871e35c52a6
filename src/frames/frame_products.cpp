#include "fgmcal/frame_products.h"

#include <cmath>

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

void despin_frame(const pb::SslFrame& ssl, const FramePhases& phases, pb::SslFrame* dsl) {
  copy_metadata(ssl, pb::DSL, dsl);
  dsl->set_spin_period(phases.at(0).period);
  dsl->set_sun_pulse_time(phases.at(0).pulse);
  double* x = dsl->mutable_bx()->mutable_data();
  double* y = dsl->mutable_by()->mutable_data();
  double* z = dsl->mutable_bz()->mutable_data();
  for (int i = 0; i < ssl.bx_size(); ++i) {
    // The convention (phi = 0 at the sun pulse) is coordinates.h's, shared with `fgmcal apply`.
    const Vec3 v = ssl_to_dsl(phases.at(static_cast<size_t>(i)).radians(frame_sample_time(ssl, i)), ssl.bx(i),
                              ssl.by(i), ssl.bz(i));
    x[i] = v[0];
    y[i] = v[1];
    z[i] = v[2];
  }
}

bool attitude_covers(const pb::SslFrame& f, const Attitude& att) {
  const int n = f.bx_size();
  return n > 0 && att.covers(frame_sample_time(f, 0)) && att.covers(frame_sample_time(f, n - 1));
}

void geo_frames(const pb::SslFrame& dsl, const Attitude& att, pb::SslFrame* gse, pb::SslFrame* gsm) {
  if (gse) copy_metadata(dsl, pb::GSE, gse);
  if (gsm) copy_metadata(dsl, pb::GSM, gsm);
  GeoInterpolator geo;
  for (int i = 0; i < dsl.bx_size(); ++i) {
    const GeoVectors g = geo.at(att, frame_sample_time(dsl, i), Vec3{dsl.bx(i), dsl.by(i), dsl.bz(i)});
    if (gse) {
      gse->set_bx(i, g.gse[0]);
      gse->set_by(i, g.gse[1]);
      gse->set_bz(i, g.gse[2]);
    }
    if (gsm) {
      gsm->set_bx(i, g.gsm[0]);
      gsm->set_by(i, g.gsm[1]);
      gsm->set_bz(i, g.gsm[2]);
    }
  }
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
