// calibrate_frame: one accepted RawFrame -> one SslFrame, exactly as the
// daemon publishes it. Shared by fgmcald's worker and `fgmcal apply` on
// recordings, so live and offline results are bit-identical by construction.
// Thread-safety: `calib` and `out` belong to the calling thread.
#pragma once

#include <cstdint>
#include <string>

#include "fgm.pb.h"
#include "fgmcal/cal_file.h"
#include "fgmcal/calibrator.h"
#include "fgmcal/daemon_counters.h"

namespace fgmcal {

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
  SampleParams params;  // from check_raw_frame
};

// Fills `out` (reusing its capacity: no allocation once it has held a frame
// this large). `model` is the filter model name written to the frame.
ApplyReport calibrate_frame(Calibrator& calib, const CalSnapshot& cal, const FrameInfo& info, const CountsView& in,
                            const std::string& model, themis::fgm::v1::SslFrame* out);

// The daemon's optional despin stage: rewrites `ssl` (SSL) as DSL in `dsl`,
// B_dsl = Rz(phi) B_ssl with phi = 2 pi (t - sun_pulse_time) / spin_period.
// REQUIRES: spin_period > 0.
void despin_frame(const themis::fgm::v1::SslFrame& ssl, double sun_pulse_time, double spin_period,
                  themis::fgm::v1::SslFrame* dsl);

}  // namespace fgmcal
