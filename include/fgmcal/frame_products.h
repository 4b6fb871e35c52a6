// The daemon's product stages on a calibrated SSL frame (README "Spin fits
// and GSE/GSM"): despun DSL, GSE and GSM frames, and spin fits as messages.
// Each is computed with the functions `fgmcal apply` uses (coordinates.h,
// spin_fit.h), sample time start_time + i / sample_rate, so the two agree bit
// for bit on the same frames.
// Thread-safety: pure functions over the caller's messages.
#pragma once

#include "fgm.pb.h"
#include "fgmcal/coordinates.h"
#include "fgmcal/phase_reference.h"
#include "fgmcal/spin_fit.h"

namespace fgmcal {

// Rewrites `ssl` (SSL) as DSL in `dsl`, B_dsl = Rz(phi) B_ssl with phi each
// sample's phase reference; the frame's sun_pulse_time and spin_period are
// the first sample's. Allocation: none once `dsl` has held a frame of this
// size. REQUIRES: phases.all_valid(), phases of one or the frame's samples.
void despin_frame(const themis::fgm::v1::SslFrame& ssl, const FramePhases& phases, themis::fgm::v1::SslFrame* dsl);

// The time of sample i of a frame: the wire contract's clock (TimeAxis::at).
double frame_sample_time(const themis::fgm::v1::SslFrame& f, int i);

// `dsl` (a despun frame) in GSE and GSM with the spin axis of `att` at each
// sample; either output may be null. `geo` keeps its piece from frame to
// frame (an exact geometry costs ~0.35 us; a piece is up to 64 s): one per
// probe, invalidated when the attitude is replaced. REQUIRES:
// dsl.coordinates() == DSL.
void geo_frames(const themis::fgm::v1::SslFrame& dsl, const Attitude& att, GeoInterpolator& geo,
                themis::fgm::v1::SslFrame* gse, themis::fgm::v1::SslFrame* gsm);

// Returns true iff every sample of the frame lies within the attitude's span
// (frames outside get no GSE/GSM in the daemon).
bool attitude_covers(const themis::fgm::v1::SslFrame& f, const Attitude& att);

// The message of one spin fit; gse/gsm filled when `att` is set and covers
// the fit's time. REQUIRES: probe names the frame's probe.
void spin_fit_message(const SpinFit& fit, const char* probe, themis::fgm::v1::DataType type, uint64_t cal_version,
                      const std::string& profile, const Attitude* att, bool gse, bool gsm,
                      themis::fgm::v1::SpinFit* out);

}  // namespace fgmcal
