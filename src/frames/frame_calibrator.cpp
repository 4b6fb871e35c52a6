#include "fgmcal/frame_calibrator.h"

#include <algorithm>
#include <cmath>

namespace fgmcal {

FrameCalibrator::FrameCalibrator(const CalOptions& opts, const DacTable& dac_table)
    : opts_(opts),
      calib_(opts),
      dac_(dac_table),
      model_(filter_model_name(opts.filter_model)),
      profile_(profile_name(opts.profile)) {
  if (opts.spin_tone == SpinToneMode::kLive)
    for (size_t i = 0; i < kNumProbes * 3; ++i) tone_.push_back(std::make_unique<SpinToneLive>());
}

void FrameCalibrator::reset_probe(size_t probe) {
  dac_.reset_probe(probe);
  if (!tone_.empty())
    for (size_t t = 0; t < 3; ++t) tone_[probe * 3 + t]->reset();
}

FrameCalibrator::Report FrameCalibrator::calibrate(const CalSnapshot& cal, const FrameInfo& info, std::span<int32_t> b1,
                                                   std::span<int32_t> b2, std::span<int32_t> b3,
                                                   themis::fgm::v1::SslFrame* out) {
  Report r;
  if (opts_.dac_correction) r.dac = dac_.correct_frame(info.probe, info.params.type, info.params.rate_hz, b1, b2, b3);
  const size_t n = b1.size();
  const CountsView in{b1, b2, b3};
  Calibrator& calib = calib_;
  const std::string& model = model_;
  const int ni = static_cast<int>(n);
  out->mutable_bx()->Resize(ni, 0.0);
  out->mutable_by()->Resize(ni, 0.0);
  out->mutable_bz()->Resize(ni, 0.0);
  const SslView ov{std::span<double>(out->mutable_bx()->mutable_data(), n),
                   std::span<double>(out->mutable_by()->mutable_data(), n),
                   std::span<double>(out->mutable_bz()->mutable_data(), n)};
  const bool has_pulse = std::isfinite(info.sun_pulse_time) && info.sun_pulse_time != 0.0;
  const SpinModel* spin_model = models_[info.probe] && (every_frame_ || !has_pulse) ? models_[info.probe] : nullptr;
  // Cache key: one per (probe, cal version).
  const ApplyReport rep = spin_model ? calibrate_with_model(*spin_model, cal, info, in, ov, &r)
                                     : calib.apply(cal.file, cal.version * kNumProbes + info.probe, info.params,
                                                   TimeAxis{info.start_time, info.params.rate_hz, {}}, in, ov);
  out->set_probe(kProbeNames[info.probe]);
  out->set_datatype(static_cast<themis::fgm::v1::DataType>(info.params.type));
  out->set_sequence(info.sequence);
  out->set_start_time(info.start_time);
  out->set_sample_rate(info.params.rate_hz);
  const CalRecord& rec = cal.file[rep.first_record];
  out->set_cal_time(rec.time);
  out->set_cal_version(cal.version);
  out->set_cal_file(cal.file_name);
  const double frame_period = info.params.spin_period > 0 ? info.params.spin_period : rec.spin_period;
  // The model's frames carry the first sample's period (each sample had its own).
  const double spin_period = spin_model && phases_[0].valid() ? phases_[0].period : frame_period;
  if (!spin_model) {
    frame_phase_ = PhaseReference::from_pulse(info.sun_pulse_time, spin_period);
    r.phases = FramePhases{&frame_phase_, 1};
  }
  // The spin harmonics come off before the spin tone is estimated, as in the mission's chain.
  const uint32_t harmonic_flags = harmonics_ ? remove_harmonics(cal, info, ov, &r) : 0u;
  uint32_t tone_flag = 0;
  if (!tone_.empty()) {
    // The offsets stay out of the frame: they would add two thirds to its
    // size, and `fgmcal apply --spin-tone live` on the raw recording gives
    // them back exactly.
    if (tone_x_.size() < n) {  // once per larger frame, as `out`'s arrays
      tone_x_.resize(n);
      tone_y_.resize(n);
    }
    SpinToneLive& live = *tone_[info.probe * 3 + static_cast<size_t>(info.params.type)];
    if (spin_model) {
      r.spin_tone_corrected = tone_by_sample(live, cal, info, ov);
    } else {
      r.spin_tone_corrected = live.process(info.params.type, info.start_time, info.params.rate_hz, spin_period,
                                           rec.time, cal.file.next_change(rep.first_record), ov.x, ov.y,
                                           std::span<double>(tone_x_.data(), n), std::span<double>(tone_y_.data(), n));
    }
    if (r.spin_tone_corrected) tone_flag = kFlagSpinToneEstimated;
  }
  out->set_flags(rep.flags | (r.dac.corrections ? kFlagDacCorrected : 0u) | tone_flag | harmonic_flags);
  out->set_records_used(static_cast<uint32_t>(rep.records_used));
  out->set_filter_model(model);
  out->set_range(info.params.range[0]);
  out->set_mode(info.params.mode);
  out->set_filter(info.params.filter);
  out->set_spin_period(spin_period);
  out->set_coordinates(themis::fgm::v1::SSL);
  out->set_profile(profile_);
  r.apply = rep;
  return r;
}

size_t FrameCalibrator::tone_by_sample(SpinToneLive& live, const CalSnapshot& cal, const FrameInfo& info,
                                       const SslView& ov) {
  // As `fgmcal apply --spin-tone live --state` on rows: one sample at a time, its own period and record.
  const TimeAxis axis{info.start_time, info.params.rate_hz, {}};
  size_t corrected = 0;
  for (size_t i = 0; i < ov.x.size(); ++i)
    corrected += live.process_sample(info.params.type, axis.at(i), info.params.rate_hz,
                                     phases_[i].valid() ? phases_[i].period : 0.0, cal.file, &ov.x[i], &ov.y[i],
                                     &tone_x_[i], &tone_y_[i]);
  return corrected;
}

ApplyReport FrameCalibrator::calibrate_with_model(const SpinModel& model, const CalSnapshot& cal, const FrameInfo& info,
                                                  const CountsView& in, const SslView& ov, Report* r) {
  const size_t n = ov.x.size();
  if (phases_.size() < n) phases_.resize(n);  // once per larger frame, as `out`'s arrays
  const TimeAxis axis{info.start_time, info.params.rate_hz, {}};
  ApplyReport rep;
  SampleParams p = info.params;
  for (size_t i = 0; i < n; ++i) {
    const double t = axis.at(i);
    phases_[i] = model.phase(t);
    if (model.far_outside(t)) ++r->beyond_spin_model;
    // The model's period is the sample's (thm_cal_fgm.pro L709); none valid: the frame's rule.
    p.spin_period = phases_[i].valid() ? phases_[i].period : info.params.spin_period;
    const auto one = [i](auto s) { return s.subspan(i, 1); };
    const ApplyReport a =
        calib_.apply(cal.file, cal.version * kNumProbes + info.probe, p, TimeAxis{t, p.rate_hz, {}},
                     CountsView{one(in.b1), one(in.b2), one(in.b3)}, SslView{one(ov.x), one(ov.y), one(ov.z)});
    if (i == 0 || a.first_record != rep.first_record + rep.records_used - 1) {
      if (i == 0) rep.first_record = a.first_record;
      ++rep.records_used;
    }
    rep.nan_samples += a.nan_samples;
    rep.bz_unavailable += a.bz_unavailable;
    rep.flags |= a.flags;
  }
  if (rep.records_used > 1) rep.flags |= kFlagRecordChange;
  r->phases = FramePhases{phases_.data(), n};
  r->from_spin_model = true;
  return rep;
}

uint32_t FrameCalibrator::remove_harmonics(const CalSnapshot& cal, const FrameInfo& info, const SslView& ov,
                                           Report* r) {
  const size_t n = ov.x.size();
  if (r->phases.count == 1 && !r->phases.at(0).valid()) {  // the whole frame: no phase
    r->harmonics_no_phase = n;
    return kFlagSpinHarmonicsSkipped;
  }
  const TimeAxis axis{info.start_time, info.params.rate_hz, {}};
  const ShadowIntervals* shadows = shadows_ ? shadows_ : models_[info.probe] ? &model_shadows_[info.probe] : nullptr;
  SpinHarmonicRemover remover(*harmonics_, info.probe, shadows, cal.file, opts_);
  using Outcome = SpinHarmonicRemover::Outcome;
  uint32_t flags = 0;
  for (size_t i = 0; i < n; ++i) {
    const Outcome o = remover.remove(axis.at(i), r->phases.at(i), info.params, &ov.x[i], &ov.y[i], &ov.z[i]);
    flags |= SpinHarmonicRemover::flag_of(o);
    // A month without a table: published uncorrected and counted (the daemon does not stop).
    ++(o == Outcome::kCorrected ? r->harmonics_corrected
       : o == Outcome::kNoPhase ? r->harmonics_no_phase
       : o == Outcome::kShadow  ? r->harmonics_shadow
                                : r->harmonics_no_table);
  }
  if (r->harmonics.is_ok() && !remover.table_error().is_ok()) r->harmonics = remover.table_error();
  return flags;
}

}  // namespace fgmcal
