// accept_frame: the one decision whether a received payload is a frame to
// calibrate (fgmcald's receiver and `fgmcal apply` on recordings alike, so
// live and offline use the same code from the payload on); check_raw_frame:
// validation of a decoded RawFrame and derivation of its acquisition state
// (the header's fields win over the frame's when present), also fuzzed.
// Thread-safety: pure functions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <variant>

#include "fgm.pb.h"
#include "fgmcal/cal_math.h"
#include "fgmcal/daemon_counters.h"

namespace fgmcal {

// Returns Reject::kCount iff `raw` is acceptable, filling `p`; otherwise the
// reason, with a one-line description in `*detail` (only then is anything
// allocated). Does not check the probe name or the cal file.
Reject check_raw_frame(const themis::fgm::v1::RawFrame& raw, size_t max_samples, SampleParams* p, std::string* detail);

struct AcceptedFrame {
  uint8_t probe = 0;  // index into kProbeNames
  SampleParams params;
};
struct Rejection {
  Reject reason = Reject::kMalformed;
  std::string detail;  // one line, naming the frame (probe, sequence) where it has them
};
using Acceptance = std::variant<AcceptedFrame, Rejection>;

// Parses `payload` into `*raw` and returns the accepted frame, or why not:
// not a RawFrame, unknown probe, any check_raw_frame reason, or no cal file
// (bit p of `probes_with_cal` clear for probe p). Allocates only on rejection
// (and whatever protobuf's parse needs beyond the capacity `raw` already has).
Acceptance accept_frame(const void* payload, size_t size, size_t max_samples, uint32_t probes_with_cal,
                        themis::fgm::v1::RawFrame* raw);

}  // namespace fgmcal
