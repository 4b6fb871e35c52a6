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
#include <string_view>
#include <variant>

#include "fgm.pb.h"
#include "fgmcal/cal_math.h"
#include "fgmcal/reject.h"

namespace fgmcal {

// A RawFrame's fields as decoded, its counts left where they are: b1, b2,
// b3 as little-endian int32 at any alignment (so they are read with memcpy,
// never through an int32_t*), in the received payload or in a parsed
// RawFrame. Valid while that storage lives.
struct RawFrameView {
  std::string_view probe, header;
  int32_t datatype = 0;
  uint64_t sequence = 0;
  double start_time = 0, sample_rate = 0, spin_period = 0, sun_pulse_time = 0;
  uint32_t range = 0, mode = 0, filter = 0;
  const unsigned char* counts[3] = {nullptr, nullptr, nullptr};
  size_t n[3] = {0, 0, 0};  // values in counts[c]

  // Copies component c (0..2) into out[0 .. n[c]).
  void copy_counts(int c, int32_t* out) const;
};

// The view of a parsed RawFrame (its repeated fields' storage).
RawFrameView view_of(const themis::fgm::v1::RawFrame& raw);

// Reads `payload` in place when it is laid out as protobuf encoders write a
// RawFrame (each packed count field once, wire types as declared, a probe
// that is one of the five names), filling `v` with exactly what protobuf's
// parser would give. Returns false for anything else, which is not "bad":
// the caller then runs the full parser, which decides.
bool decode_raw_frame_in_place(const void* payload, size_t size, RawFrameView* v);

// Returns Reject::kAccepted iff `raw` is acceptable, filling `p`; otherwise the
// reason, with a one-line description in `*detail` (only then is anything
// allocated). Does not check the probe name or the cal file.
Reject check_raw_frame(const RawFrameView& raw, size_t max_samples, SampleParams* p, std::string* detail);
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

// Decodes `payload` into `*view` (in place when it can, else by parsing it
// into `*scratch`) and returns the accepted frame, or why not: not a
// RawFrame, unknown probe, any check_raw_frame reason, or no cal file (bit p
// of `probes_with_cal` clear for probe p). The view points into `payload` or
// `*scratch`. Allocates only on rejection (and whatever protobuf's parse
// needs beyond the capacity `scratch` already has, on the slow path).
Acceptance accept_frame(const void* payload, size_t size, size_t max_samples, uint32_t probes_with_cal,
                        themis::fgm::v1::RawFrame* scratch, RawFrameView* view);

}  // namespace fgmcal
