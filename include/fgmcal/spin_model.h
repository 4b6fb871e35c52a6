// SpinModel: the mission's spin model (MISSION_PROCESSING.md section 7), the
// phase, spin period, last sun pulse and eclipse state of a THEMIS probe at any
// time, built from the segments of the L1 state CDF exactly as SPEDAS builds
// it (spedas/bleeding_edge idl/projects/themis/spin/ at 5156bfd):
//  - thm_spinmodel::init (thm_spinmodel__define.pro): one segment per record,
//    b = 360 / spinper, added in time order by addseg; the V03 phase
//    correction from th?_spin_correction (none: zero); level 2 adds the FGM
//    pseudo-DSL offsets to the initial delta phi of every segment whose
//    midpoint lies in an offset's interval (adjust_delta_phi).
//  - addseg (thm_spinmodel__addseg.pro): contiguous within 1e-6 s, the spin
//    count carried; a gap of more than half a spin bridged by a fill segment
//    of a whole number of spins; a gap under half a spin handled by taking a
//    spin from the previous segment (or the next) and bridging that. IDL
//    passes seven arguments to segment_interp_t in those two cases, so the
//    bridge's (and in the second case the next segment's) initial delta phi is
//    the segment flags of the segment interpolated; reproduced, as SPEDAS
//    gives it. Segments more than half a spin out of order: an error.
//  - findseg_t, segment_interp_t, interp_t, adjust_spinphase: the segment of a
//    time (VALUE_LOCATE of the start times, clamped), the quadratic inside,
//    extrapolation at the first segment's start rate before it and at the
//    end rate after the end, eclipse delta phi for segflags & 3 == 3 and
//    idpu_spinper > 1; the V03 correction subtracted from the phase only.
// Everything is in double, in the order of operations of the IDL source.
//
// Thread-safety: immutable after build(); at() may be called from any thread.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "fgmcal/phase_reference.h"
#include "fgmcal/status.h"

namespace fgmcal {

// One model's records as the state CDF holds them, one per segment.
struct SpinSegmentRecords {
  std::vector<double> t1, t2, spinper, c, phaserr, maxgap, initial_delta_phi, idpu_spinper;
  std::vector<int64_t> nspins, npts, segflags;
  size_t size() const { return t1.size(); }
};

// The V03 phase correction (degrees) at its own times. `single_precision`:
// the values were CDF_FLOAT, so IDL's INTERPOL takes their differences in
// single precision, as here.
struct SpinPhaseCorrection {
  std::vector<double> time, value;
  bool single_precision = false;
};

// Everything of a state CDF (or several, merged) the model reads.
struct SpinModelInput {
  SpinSegmentRecords standard;
  SpinSegmentRecords eclipse;      // th?_spin_ecl_*; empty when the file has none
  SpinPhaseCorrection correction;  // empty: no correction (SPEDAS's zero dummy)
  // th?_spin_ecl_fgm_corr_offset / _tend: [start, end] and the offset (degrees).
  std::vector<double> fgm_corr_start, fgm_corr_end, fgm_corr_offset;
};

struct SpinModelOptions {
  // 0: standard model; 1: the eclipse-corrected model (waveforms); 2: 1 plus
  // the FGM offsets (spin fits). Falls back as spinmodel_post_process does.
  int eclipse_level = 0;
  bool phase_correction = true;  // use_spinphase_correction (SPEDAS default on)
};

// The model's answer at one time (interp_t's outputs).
struct SpinModelAt {
  double phase = 0.0;        // degrees, [0, 360), after the V03 correction when on
  double spin_period = 0.0;  // seconds
  double last_pulse = 0.0;   // unix s: the sun pulse at or before t (uncorrected, as SPEDAS's t_last)
  double spin_count = 0.0;   // spins since the model's first segment
  int64_t segflags = 0;      // the segment's flags (bit 0 eclipse, bit 1 corrected, bit 2 FGM offset)
  double eclipse_delta_phi = 0.0;
};

class SpinModel {
 public:
  // One segment of the model as addseg leaves it.
  struct Segment {
    double t1 = 0, t2 = 0;
    int64_t c1 = 0, c2 = 0;
    double b = 120.0, c = 0.0;
    int64_t npts = 0;
    double maxgap = 0, phaserr = 0, initial_delta_phi = 0, idpu_spinper = 0;
    int64_t segflags = 0;
  };

  // Builds the model. Errors (naming `source` and the variable): no segments,
  // a zero first spin period, a non-positive or non-finite spin period,
  // segments out of order, records of unequal counts.
  static Result<SpinModel> build(const SpinModelInput& in, const SpinModelOptions& opts, const std::string& source);

  // The model at t (any finite t: outside the model it extrapolates as SPEDAS).
  SpinModelAt at(double t) const;
  // The phase reference of a sample at t: PhaseReference::from_model of at(t).
  PhaseReference phase(double t) const {
    const SpinModelAt a = at(t);
    return PhaseReference::from_model(a.last_pulse, a.spin_period, a.phase);
  }
  // The model's span: the first segment's start, the last one's end.
  double start_time() const { return segs_.front().t1; }
  double end_time() const { return segs_.back().t2; }
  // Returns true iff t is farther than an hour outside the span (SPEDAS's
  // adjust_spinphase warns: "failed to overlap for time greater than 1 hour").
  bool far_outside(double t) const { return start_time() - t > 3600.0 || t - end_time() > 3600.0; }
  // The eclipses (runs of segments with segflags bit 0) as [start, end]
  // (thm_spinmodel::get_info shadow_start, shadow_end).
  std::vector<std::pair<double, double>> shadows() const;
  const std::vector<Segment>& segments() const { return segs_; }
  // Which records built the model: 0 standard, 1 eclipse (after fallbacks).
  int model_used() const { return model_used_; }

 private:
  SpinModel() = default;
  Status add(Segment s, const std::string& source);
  size_t find(double t) const;
  double correction(double t) const;

  std::vector<Segment> segs_;
  SpinPhaseCorrection corr_;
  bool use_correction_ = true;
  int model_used_ = 0;
};

}  // namespace fgmcal
