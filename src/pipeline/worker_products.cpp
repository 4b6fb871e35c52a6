// The worker's product stages on the SSL frame just published (README "Spin
// fits and GSE/GSM"): DSL, GSE, GSM frames and spin fits, each computed by
// the functions `fgmcal apply` uses, into messages allocated at start-up.
#include "worker.h"

namespace fgmcal::details {

namespace pb = themis::fgm::v1;

void Worker::publish_products(const FrameSlot& s, const FramePhases& phases) {
  const bool geo = cfg_.output_gse || cfg_.output_gsm;
  if (!cfg_.output_dsl && !geo && !cfg_.output_spin_fits) return;
  const bool phase = phases.all_valid();
  if (!phase) counters_.dsl_no_phase.fetch_add(1, std::memory_order_relaxed);
  if (phase && (cfg_.output_dsl || geo)) {
    despin_frame(out_, phases, &dsl_out_);
    if (cfg_.output_dsl && send(s, dsl_topics_[s.probe].c_str(), dsl_out_, false)) {
      counters_.dsl_frames_out.fetch_add(1, std::memory_order_relaxed);
      counters_.dsl_frames_out_per_probe[s.probe].fetch_add(1, std::memory_order_relaxed);
      counters_.dsl_samples_out_per_probe[s.probe].fetch_add(s.n, std::memory_order_relaxed);
    }
  }
  // A new attitude is taken between frames, as a new cal file is.
  const uint64_t gen = attitude_reg_.generation();
  if (gen != seen_attitude_generation_) {
    attitude_ = attitude_reg_.get();
    seen_attitude_generation_ = gen;
    for (GeoInterpolator& g : geo_) g.invalidate();  // the new attitude may live at the old one's address
  }
  if (phase && geo) publish_geo(s);
  if (cfg_.output_spin_fits) publish_spin_fits(s, phases);
}

void Worker::publish_geo(const FrameSlot& s) {
  if (!attitude_) {
    counters_.geo_no_attitude.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  // Outside the attitude's span the mission extrapolates; live, a frame there gets none (counted).
  if (!attitude_covers(dsl_out_, *attitude_)) {
    counters_.geo_outside_attitude.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  geo_frames(dsl_out_, *attitude_, geo_[s.probe], cfg_.output_gse ? &gse_out_ : nullptr,
             cfg_.output_gsm ? &gsm_out_ : nullptr);
  if (cfg_.output_gse && send(s, gse_topics_[s.probe].c_str(), gse_out_, false))
    counters_.gse_frames_out_per_probe[s.probe].fetch_add(1, std::memory_order_relaxed);
  if (cfg_.output_gsm && send(s, gsm_topics_[s.probe].c_str(), gsm_out_, false))
    counters_.gsm_frames_out_per_probe[s.probe].fetch_add(1, std::memory_order_relaxed);
}

void Worker::publish_spin_fits(const FrameSlot& s, const FramePhases& phases) {
  SpinFitter& fitter = *fitters_[s.probe * 3 + static_cast<size_t>(s.params.type)];
  const uint64_t overflows = fitter.overflows();
  // As `fgmcal apply --spin-fits` feeds it: the frame's sample clock, SSL x and z, the frame's phase.
  for (int i = 0; i < out_.bx_size(); ++i) {
    fitter.push(frame_sample_time(out_, i), out_.bx(i), out_.bz(i), phases.at(static_cast<size_t>(i)),
                [&](const SpinFit& f) {
                  spin_fit_message(f, kProbeNames[s.probe], out_.datatype(), out_.cal_version(), out_.profile(),
                                   attitude_.get(), cfg_.output_gse, cfg_.output_gsm, &fit_out_);
                  send_fit(s, fit_out_);
                });
  }
  if (fitter.overflows() != overflows)
    counters_.spin_fit_overflows.fetch_add(fitter.overflows() - overflows, std::memory_order_relaxed);
}

void Worker::send_fit(const FrameSlot& s, pb::SpinFit& fit) {
  if (send(s, fgs_topics_[s.probe].c_str(), fit, false))
    counters_.spin_fits_out_per_probe[s.probe].fetch_add(1, std::memory_order_relaxed);
}

void Worker::refresh_harmonics() {
  // A new table set is taken between frames, as a new cal file is.
  const uint64_t gen = harmonics_reg_.generation();
  if (gen == seen_harmonics_generation_) return;
  seen_harmonics_generation_ = gen;
  harmonics_ = harmonics_reg_.get();
  calibrator_.set_spin_harmonics(harmonics_ ? &harmonics_->source : nullptr,
                                 harmonics_ && harmonics_->shadows ? &*harmonics_->shadows : nullptr);
}

void Worker::refresh_spin_models() {
  // A new model is taken between frames, as a new cal file is.
  const uint64_t gen = spin_model_reg_.generation();
  if (gen == seen_spin_model_generation_) return;
  seen_spin_model_generation_ = gen;
  spin_models_ = spin_model_reg_.get();
  std::array<const SpinModel*, kNumProbes> m{};
  if (spin_models_)
    for (size_t p = 0; p < kNumProbes; ++p) m[p] = (*spin_models_)[p].get();
  calibrator_.set_spin_models(m, cfg_.spin_model_every_frame ? SpinModelSource::kModel : SpinModelSource::kFrames);
}

void Worker::count_harmonics(const FrameSlot& s, const FrameCalibrator::Report& rep) {
  counters_.harmonics_corrected[s.probe].fetch_add(rep.harmonics_corrected, std::memory_order_relaxed);
  counters_.harmonics_no_phase.fetch_add(rep.harmonics_no_phase, std::memory_order_relaxed);
  counters_.harmonics_shadow.fetch_add(rep.harmonics_shadow, std::memory_order_relaxed);
  if (rep.harmonics_no_table == 0) return;
  // Published uncorrected (flag bit 11) and counted; the log names the month and the files looked for.
  counters_.harmonics_no_table.fetch_add(rep.harmonics_no_table, std::memory_order_relaxed);
  limited_.warn(RateLimitedLog::kKeyHarmonics,
                [&] { return rep.harmonics.message() + "; frames published uncorrected"; });
}

}  // namespace fgmcal::details
