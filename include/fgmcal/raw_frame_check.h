// check_raw_frame: validation of a decoded RawFrame and derivation of its
// acquisition state (the header's fields win over the frame's when present).
// Shared by the daemon's receiver and the fuzz target.
// Thread-safety: pure function.
#pragma once

#include <cstddef>
#include <string>

#include "fgm.pb.h"
#include "fgmcal/cal_math.h"
#include "fgmcal/daemon_counters.h"

namespace fgmcal {

// Returns Reject::kCount iff `raw` is acceptable, filling `p`; otherwise the
// reason, with a one-line description in `*detail` (only then is anything
// allocated). Does not check the probe name or the cal file.
Reject check_raw_frame(const themis::fgm::v1::RawFrame& raw, size_t max_samples, SampleParams* p, std::string* detail);

}  // namespace fgmcal
