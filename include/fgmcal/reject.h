// Reject: why a received payload is not a frame to calibrate, the one list
// of reasons for fgmcald's receiver (counted per reason in DaemonCounters)
// and `fgmcal apply` on recordings (counted in its report), so both name a
// rejection the same way. Its own header: the offline path needs the
// reasons, not the daemon's counter table.
// Thread-safety: constants and a pure function.
#pragma once

#include <cstddef>
#include <cstdint>

namespace fgmcal {

enum class Reject : uint8_t {
  kMalformed,       // payload is not a RawFrame
  kTooManyParts,    // more than [topic, payload]
  kUnknownProbe,    // probe not tha..the
  kNoCal,           // no cal file loaded for the probe
  kLengthMismatch,  // b1/b2/b3 differ in length
  kEmpty,           // zero samples
  kBadTime,         // start_time not finite
  kBadRate,         // sample_rate negative/non-finite, or none derivable
  kBadHeader,       // header present but not 16 bytes
  kBadField,        // range > 15, mode/filter > 3, spin_period < 0 or non-finite
  kOversized,       // more samples than a ring slot holds
  // Not a reason: check_raw_frame's "acceptable". Last, so that it is also
  // the number of reasons (kRejectReasons).
  kAccepted
};
inline constexpr size_t kRejectReasons = static_cast<size_t>(Reject::kAccepted);
// The reason's name as /metrics and the reports print it ("bad_rate"); "?" for kAccepted.
const char* reject_name(Reject r);

}  // namespace fgmcal
