// An L1 FGM file's series as RawFrames (proto/fgm.proto), for `fgm-replay
// FILE.cdf`: so that fgmcald, which applies one header per frame and times
// sample i at start_time + i / sample_rate, calibrates each sample as
// `fgmcal apply --in FILE.cdf` does, a new frame starts where
//   - the header in force changes (l1_fgm.h: the mission's rule),
//   - the sample's time is not start_time + i / rate within kGridTolerance
//     (a gap, an overlap, a rate change), or time goes backwards,
//   - the frame holds max_samples samples.
// Each frame carries its header's 16 bytes (whose fields win in the daemon),
// the data type, the probe and a sequence number per data type.
// Thread-safety: pure functions.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "fgmcal/l1_fgm.h"
#include "fgmcal/recording.h"

namespace fgmcal {

// The largest difference between an L1 time and the frame's grid time that
// a frame keeps (0.1 us: below the 1 us of the mission's time tags).
inline constexpr double kGridTolerance = 1e-7;

// The frames of `s` in time order: recv_time = the frame's start time (its
// data time, so that replay at "realtime" keeps the data's pace), topic =
// the probe, payload = a serialized RawFrame.
std::vector<RecordingFrame> l1_to_frames(const L1Series& s, const std::string& probe, size_t max_samples);

}  // namespace fgmcal
