// PhaseReference: where the spin was at a sample's time. Every step that needs
// the spin phase (despin to DSL, spin harmonics, spin fits, the spin period of
// Mfilter) takes one of these, built once when a frame or row is accepted, so
// live and offline use one rule for "has a phase" and one representation of
// "none" (MISSION_PROCESSING.md section 7).
//
// Two sources, one type:
//  - a sun pulse (a frame's or a CSV row's `sun_pulse_time`) with a spin
//    period: valid at any time, the phase grows linearly from the pulse;
//  - the mission's spin model (spin_model.h) evaluated at the sample's time:
//    its phase (with the V03 correction), spin period and last sun pulse,
//    valid at that time only.
// The formulas of the pulse source are the ones each step used before this
// type existed, so outputs did not change when it was introduced.
//
// Thread-safety: a value; copy freely.
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>

#include "fgmcal/cal_math.h"

namespace fgmcal {

struct PhaseReference {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

  // The reference sun pulse (unix s): for a pulse source any pulse of the
  // spin, for the model the last pulse at or before the sample. NaN: none.
  double pulse = kNaN;
  double period = 0.0;      // seconds
  double model_deg = kNaN;  // the model's phase at the sample (degrees, [0, 360)); NaN: a pulse source

  // None: no DSL, GSE, GSM, spin fit or spin harmonics for the sample.
  static PhaseReference none() { return PhaseReference{}; }
  // The one validity rule: a pulse that is set (not 0: a frame's "unset"),
  // finite, and a spin period a probe can have (0.5..60 s). Anything else is none.
  static PhaseReference from_pulse(double sun_pulse_time, double spin_period) {
    if (!(std::isfinite(sun_pulse_time) && sun_pulse_time != 0.0 && valid_spin_period(spin_period))) return none();
    return PhaseReference{sun_pulse_time, spin_period, kNaN};
  }
  // The spin model's answer at one time. A period outside 0.5..60 s is none.
  static PhaseReference from_model(double last_pulse, double spin_period, double phase_deg) {
    if (!(std::isfinite(last_pulse) && std::isfinite(phase_deg) && valid_spin_period(spin_period))) return none();
    return PhaseReference{last_pulse, spin_period, phase_deg};
  }

  // Returns true iff the sample has a phase.
  bool valid() const { return std::isfinite(pulse); }
  bool from_spin_model() const { return !std::isnan(model_deg); }

  // The spin phase in radians (despin: B_dsl = Rz(phi) B_ssl). REQUIRES: valid().
  // Pulse source: (2 pi / T) (t - pulse), not reduced (the despin's sin and cos
  // reduce it); model: degrees * pi / 180, as SPEDAS ssl2dsl.pro converts it.
  double radians(double t) const {
    if (from_spin_model()) return model_deg * std::numbers::pi / 180.0;
    const double w = 2.0 * std::numbers::pi / period;
    return w * (t - pulse);
  }
  // The spin phase in degrees, [0, 360) (spin harmonics). REQUIRES: valid().
  double degrees(double t) const {
    if (from_spin_model()) return model_deg;
    const double u = (t - pulse) / period;
    return 360.0 * (u - std::floor(u));
  }
  // The start of the spin (p, p + T] that holds t: a sample on a pulse ends the
  // earlier spin. Pulse source: p = pulse + k T decided by comparing with the
  // pulses as computed; model: its last pulse (one period earlier for a sample
  // exactly on it). REQUIRES: valid(), t finite.
  double spin_start(double t) const {
    if (from_spin_model()) return t <= pulse ? pulse - period : pulse;
    const double k = std::floor((t - pulse) / period);
    double q = pulse + k * period;
    if (t <= q)
      q = pulse + (k - 1.0) * period;
    else if (t > q + period)
      q = pulse + (k + 1.0) * period;
    return q;
  }
};

// The phase references of a frame's samples: one for them all (the frame's sun
// pulse) or one each (the spin model at each sample's time).
struct FramePhases {
  const PhaseReference* refs = nullptr;
  size_t count = 0;  // 1, or the frame's samples
  const PhaseReference& at(size_t i) const { return count == 1 ? refs[0] : refs[i]; }
  // Returns true iff every sample has a phase.
  bool all_valid() const {
    for (size_t i = 0; i < count; ++i)
      if (!refs[i].valid()) return false;
    return count > 0;
  }
};

}  // namespace fgmcal
