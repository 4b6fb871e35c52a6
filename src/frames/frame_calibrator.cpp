#include "fgmcal/frame_calibrator.h"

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
  // Cache key: one per (probe, cal version).
  const ApplyReport rep = calib.apply(cal.file, cal.version * kNumProbes + info.probe, info.params,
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
  const double spin_period = info.params.spin_period > 0 ? info.params.spin_period : rec.spin_period;
  r.phase = PhaseReference::from_pulse(info.sun_pulse_time, spin_period);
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
    r.spin_tone_corrected = live.process(info.params.type, info.start_time, info.params.rate_hz, spin_period, rec.time,
                                         cal.file.next_change(rep.first_record), ov.x, ov.y,
                                         std::span<double>(tone_x_.data(), n), std::span<double>(tone_y_.data(), n));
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

uint32_t FrameCalibrator::remove_harmonics(const CalSnapshot& cal, const FrameInfo& info, const SslView& ov,
                                           Report* r) {
  const size_t n = ov.x.size();
  if (!r->phase.valid()) {
    r->harmonics_no_phase = n;
    return kFlagSpinHarmonicsSkipped;
  }
  const TimeAxis axis{info.start_time, info.params.rate_hz, {}};
  uint32_t flags = 0;
  size_t rec = cal.file.size();  // the record of `m` (none yet)
  HarmonicMatrix m{};
  for (size_t i = 0; i < n; ++i) {
    const double t = axis.at(i);
    if (shadows_ && shadows_->contains(t)) {
      ++r->harmonics_shadow;
      continue;
    }
    auto table = harmonics_->table_for(info.probe, t);
    if (!table.is_ok()) {
      if (r->harmonics.is_ok()) r->harmonics = table.status();
      ++r->harmonics_no_table;
      flags |= kFlagSpinHarmonicsSkipped;
      continue;
    }
    const auto s = table.value()->at(r->phase.degrees(t));
    if (const size_t r_i = cal.file.select(t); r_i != rec) {  // once per record in the frame
      rec = r_i;
      m = harmonic_matrix(cal.file[rec], info.params, opts_);
    }
    apply_spin_harmonics(m, s, &ov.x[i], &ov.y[i], &ov.z[i]);
    ++r->harmonics_corrected;
    flags |= kFlagSpinHarmonics;
  }
  return flags;
}

}  // namespace fgmcal
