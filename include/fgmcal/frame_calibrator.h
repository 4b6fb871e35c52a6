// FrameCalibrator: one accepted RawFrame -> one SslFrame, exactly as the
// daemon publishes it, with the frame's phase reference for the products.
// Shared by fgmcald's worker and `fgmcal apply` on recordings, so live and
// offline results are bit-identical by construction.
// Thread-safety: `calib` and `out` belong to the calling thread.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fgm.pb.h"
#include "fgmcal/cal_file.h"
#include "fgmcal/calibrator.h"
#include "fgmcal/dac_correction.h"
#include "fgmcal/names.h"
#include "fgmcal/phase_reference.h"
#include "fgmcal/probe.h"
#include "fgmcal/spin_harmonics.h"
#include "fgmcal/spin_model.h"
#include "fgmcal/spin_tone.h"

namespace fgmcal {

// When the spin model is a frame's phase reference (the daemon's
// spin_model.source): only for frames without a sun pulse, or for every frame
// (archived L1 replayed through fgm-replay, `fgmcal apply --state`).
enum class SpinModelSource { kFrames, kModel };
inline constexpr NameTable<SpinModelSource, 2> kSpinModelSourceNames{
    {{{SpinModelSource::kFrames, "frames"}, {SpinModelSource::kModel, "model"}}}};

// One version of one probe's cal file, as in service.
struct CalSnapshot {
  CalFile file;
  uint64_t version = 0;   // 1 for the first load, +1 per reload
  std::string file_name;  // base name, e.g. tha_fgmcal.txt
};

struct FrameInfo {
  uint8_t probe = 0;  // index into kProbeNames
  uint64_t sequence = 0;
  double start_time = 0.0;
  SampleParams params;          // from check_raw_frame
  double sun_pulse_time = 0.0;  // the frame's sun pulse; 0 or not finite: none (PhaseReference::from_pulse)
};

// The state one thread carries from frame to frame: the calibrator's cache
// and, when opts.dac_correction, the DAC series of every probe, data type and
// component (dac_correction.h; the frame rule); when opts.spin_tone is kLive,
// the live spin-tone estimate of every probe and data type (spin_tone.h).
// Survives cal reloads: the series belongs to the data, not to a cal version.
// opts.spin_tone == kExact is not a per-frame operation: treated as off here.
// Thread-safety: one owner thread. Allocation: none per frame once `out`
// has held a frame this large.
class FrameCalibrator {
 public:
  FrameCalibrator(const CalOptions& opts, const DacTable& dac_table);

  struct Report {
    ApplyReport apply;
    DacState::FrameResult dac;
    size_t spin_tone_corrected = 0;  // samples with a live spin-tone estimate subtracted
    // Spin harmonics (set_spin_harmonics): samples corrected, left for want
    // of a phase reference, in shadow, and without a table (the first such
    // table error in `harmonics`; the frame is still calibrated).
    size_t harmonics_corrected = 0, harmonics_no_phase = 0, harmonics_shadow = 0, harmonics_no_table = 0;
    Status harmonics = Status::ok();
    // The frame's phase references (its sun pulse with the spin period it was
    // calibrated with, or the spin model's at each sample), the ones every
    // product step of the frame takes. Valid until the next calibrate().
    FramePhases phases;
    bool from_spin_model = false;  // the phases and spin periods are the spin model's
    size_t beyond_spin_model = 0;  // samples more than 1 h outside the spin model
  };
  // The spin model of each probe (null: none) and when it serves (`source`). A frame it serves gets each
  // sample's phase and spin period from the model: Mfilter, spin harmonics and
  // the live spin tone then run sample by sample with it, as `fgmcal apply
  // --state` does on rows. REQUIRES: the models outlive their use here.
  // A probe's model also gives the shadows of its spin-harmonic removal when
  // set_spin_harmonics named none (the model's eclipses, as SPEDAS).
  void set_spin_models(const std::array<const SpinModel*, kNumProbes>& models, SpinModelSource source) {
    models_ = models;
    every_frame_ = source == SpinModelSource::kModel;
    for (size_t p = 0; p < kNumProbes; ++p)
      model_shadows_[p] = models[p] ? ShadowIntervals::from_spans(models[p]->shadows()) : ShadowIntervals();
  }
  // Turns the spin-harmonic removal on (source non-null) or off; the step
  // runs after the kernel and before the live spin tone. REQUIRES: source and
  // shadows outlive their use here (the owner swaps them between frames).
  void set_spin_harmonics(SpinHarmonicTables* source, const ShadowIntervals* shadows) {
    harmonics_ = source;
    shadows_ = shadows;
  }
  // Corrects the counts in place (DAC, when on), then calibrates them into
  // `out` with every metadata field set.
  // REQUIRES: b1, b2, b3 of equal size > 0; info.probe < kNumProbes.
  Report calibrate(const CalSnapshot& cal, const FrameInfo& info, std::span<int32_t> b1, std::span<int32_t> b2,
                   std::span<int32_t> b3, themis::fgm::v1::SslFrame* out);
  // Sizes the per-sample state of the spin model's frames for frames of up
  // to `max_samples` (the daemon, at start-up: no allocation per frame then).
  void reserve_spin_model_samples(size_t max_samples) {
    if (phases_.size() < max_samples) phases_.resize(max_samples);
  }
  // A source restart (sequence reset) of `probe`: its DAC series begin again.
  void reset_probe(size_t probe);
  // kLive: the offsets subtracted from the last frame's x and y (size n).
  std::span<const double> last_tone_x(size_t n) const { return {tone_x_.data(), tone_.empty() ? 0 : n}; }
  std::span<const double> last_tone_y(size_t n) const { return {tone_y_.data(), tone_.empty() ? 0 : n}; }
  const CalOptions& options() const { return opts_; }

 private:
  CalOptions opts_;
  Calibrator calib_;
  DacState dac_;
  std::vector<std::unique_ptr<SpinToneLive>> tone_;  // [probe * 3 + type], kLive only
  std::vector<double> tone_x_, tone_y_;              // the live offsets of a frame (not published)
  std::string model_, profile_;
  SpinHarmonicTables* harmonics_ = nullptr;
  const ShadowIntervals* shadows_ = nullptr;
  std::array<const SpinModel*, kNumProbes> models_{};
  std::array<ShadowIntervals, kNumProbes> model_shadows_{};
  bool every_frame_ = false;
  PhaseReference frame_phase_;          // a frame's pulse
  std::vector<PhaseReference> phases_;  // the model's, per sample (grown once per larger frame)
  // The model path: the kernel and the live spin tone sample by sample with the model's period.
  ApplyReport calibrate_with_model(const SpinModel& model, const CalSnapshot& cal, const FrameInfo& info,
                                   const CountsView& in, const SslView& ov, Report* r);
  size_t tone_by_sample(SpinToneLive& live, const CalSnapshot& cal, const FrameInfo& info, const SslView& ov);
  // Returns the frame's spin-harmonic flag bits.
  uint32_t remove_harmonics(const CalSnapshot& cal, const FrameInfo& info, const SslView& ov, Report* r);
};

}  // namespace fgmcal
