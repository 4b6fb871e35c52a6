// Spin fits: the mission's ground algorithm (SPEDAS spinfit.pro called by
// thm_spinfit; MISSION_PROCESSING.md section 4), one vector per spin, on
// calibrated SSL after every step of the profile.
//
// A SpinFitter takes one probe's and data type's samples in time order and
// reports each spin once it is complete. The same code runs offline (`fgmcal
// apply --spin-fits`) and in the daemon, so the two agree bit for bit on the
// same samples.
//
// Spins: the sun pulses are those of each sample's own phase reference
// (phase_reference.h: a frame's or row's pulse + k T, or the spin model's); a sample belongs to the spin (p, p + T] (a
// sample on a pulse ends the earlier spin). The spin that holds the first sample started before it and is not reported
// (the mission uses the pulses within the data's span). A spin is complete when a sample of a later spin arrives or a
// sample lands on its closing pulse. Spins without samples between two that have some are reported empty (npoints 0),
// for gaps up to kMaxGapSeconds; a longer gap reports none (the mission's spin model would have real pulses there,
// extrapolating ours over hours means nothing). Samples without a phase reference, or earlier than the spin being
// collected (time going back), belong to no spin and are counted.
//
// Thread-safety: one SpinFitter belongs to one thread. Allocation: none after
// construction.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "fgmcal/phase_reference.h"

namespace fgmcal {

struct SpinFit {
  double time = 0.0;                    // (p_i + p_i+1) / 2
  double bx = 0.0, by = 0.0, bz = 0.0;  // DSL: B, C of the fit, the mean of SSL z
  double a = 0.0;                       // the offset of SSL x in the spinning frame
  double sigma = 0.0;                   // the standard deviation of the last clipping pass
  uint32_t npoints = 0;                 // samples kept by the clipping
  double spin_start = 0.0, spin_period = 0.0;
};

inline constexpr uint32_t kSpinFitMinPoints = 5;  // spinfit.pro min_points
inline constexpr float kSpinFitAlpha = 1.4f;      // clipping k_j = alpha + beta j, single precision
inline constexpr float kSpinFitBeta = 0.4f;
inline constexpr double kMaxGapSeconds = 3600.0;

// The fit of one spin's samples (x, z: SSL; t: times), spin (p, p + T],
// tagged `tag`. Exposed for the tests; SpinFitter calls it. Writes NaN for
// a, bx, by, bz, sigma where npoints is 0, and for a, bx, by where npoints <= 5.
// REQUIRES: t, x, z of size n; T > 0.
SpinFit fit_spin(const double* t, const double* x, const double* z, size_t n, double p, double period, double tag);
// fit_spin's working arrays: the indices kept, the sin and cos of each
// sample's phase.
struct SpinFitScratch {
  explicit SpinFitScratch(size_t n = 0) {
    keep.reserve(n);
    cos.reserve(n);
    sin.reserve(n);
  }
  std::vector<size_t> keep;
  std::vector<double> cos, sin;
};
// The same with the caller's scratch (no allocation where its capacity >= n).
// REQUIRES: t non-decreasing (the ends bound the phases: spin_sincos_fast's
// range is checked there).
SpinFit fit_spin(const double* t, const double* x, const double* z, size_t n, double p, double period, double tag,
                 SpinFitScratch& scratch);

class SpinFitter {
 public:
  // REQUIRES: max_samples_per_spin > 0 (a spin with more is reported with
  // npoints 0 and counted in overflows()).
  explicit SpinFitter(size_t max_samples_per_spin = 16384);

  // Feeds one sample. Calls emit(const SpinFit&) for every spin it completes.
  // A sample whose reference is not valid(), or whose spin period is outside
  // 0.5..60 s, belongs to no spin (counted in no_phase()).
  template <typename Emit>
  void push(double t, double x, double z, const PhaseReference& phase, Emit&& emit);

  // A source restart: the spin in progress is dropped, the next one is the
  // first again.
  void reset();

  uint64_t no_phase() const { return no_phase_; }
  uint64_t backwards() const { return backwards_; }
  uint64_t overflows() const { return overflows_; }

 private:
  enum class Step { kAdd, kNewSpin, kDrop };
  // Classifies t against the spin in progress; sets *p to t's spin start.
  Step classify(double t, const PhaseReference& phase, double* p);
  void begin(double p, double period);
  void add(double t, double x, double z);
  SpinFit finish(double next_pulse);
  // The empty spins from `from` up to `to` (spin starts), period T.
  template <typename Emit>
  void emit_gap(double from, double to, double period, Emit& emit);

  std::vector<double> t_, x_, z_;
  SpinFitScratch scratch_;
  size_t n_ = 0;
  bool overflow_ = false;
  bool collecting_ = false;  // a spin is in progress
  bool report_ = false;      // ... and it will be reported (not the first one)
  bool have_end_ = false;    // the last spin ended exactly at end_ (closed on its pulse)
  double p_ = 0.0, period_ = 0.0, end_ = 0.0;
  uint64_t no_phase_ = 0, backwards_ = 0, overflows_ = 0;
};

template <typename Emit>
void SpinFitter::emit_gap(double from, double to, double period, Emit& emit) {
  if (to - from > kMaxGapSeconds) return;
  for (double p = from; p < to - period / 2.0; p += period) {
    const double next = (p + period < to - period / 2.0) ? p + period : to;
    SpinFit f;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    f.time = (p + next) / 2.0;
    f.bx = f.by = f.bz = f.a = f.sigma = nan;
    f.spin_start = p;
    f.spin_period = period;
    emit(static_cast<const SpinFit&>(f));
  }
}

template <typename Emit>
void SpinFitter::push(double t, double x, double z, const PhaseReference& phase, Emit&& emit) {
  double p = 0.0;
  switch (classify(t, phase, &p)) {
    case Step::kDrop:
      return;
    case Step::kNewSpin:
      if (collecting_) {
        // The closing pulse is the new spin's start unless a gap lies between.
        const bool next_is_p = p < p_ + 1.5 * period_;
        const double close = next_is_p ? p : p_ + period_;
        if (report_) emit(static_cast<const SpinFit&>(finish(close)));
        if (!next_is_p) emit_gap(close, p, period_, emit);
      } else if (have_end_) {
        if (p > end_ + period_ / 2.0) emit_gap(end_, p, period_, emit);
      }
      // Only the very first spin is partial: any later one starts at a pulse inside the data.
      report_ = collecting_ || have_end_;
      have_end_ = false;
      begin(p, phase.period);
      break;
    case Step::kAdd:
      break;
  }
  add(t, x, z);
  if (t >= p_ + period_) {  // on the closing pulse: complete now, no later sample can join it
    end_ = p_ + period_;
    if (report_) emit(static_cast<const SpinFit&>(finish(end_)));
    collecting_ = false;
    have_end_ = true;
  }
}

}  // namespace fgmcal
